// Per-frame speed of the Laplacian deformation (paper section 5) on a scan of >= 50k triangles
// with 50 constraints, next to the published figures (ANCHORS.md), in one run.
//
//   meshcap_deform_bench [scan.obj] [--frames N] [--triangles N] [--anchors N] [--json OUT]
// Without a scan it uses blend_samples/cesium_walk/scan.obj when present, else a synthetic
// human-sized cylinder. The scan is midpoint-subdivided until it has >= 50k triangles; with
// --triangles N until it has >= N, then decimated (OpenMesh, quadric error) to N, so scaling
// runs get the sizes they ask for.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "deform/constraint_selection.h"
#include "deform/laplacian_deformer.h"
#include "mesh/decimate.h"
#include "mesh/geometry.h"
#include "mesh/mesh_io.h"
#include "mesh/primitives.h"
#include "pipeline/contour_fit.h"
#include "deform/cholmod_factor.h"

#include "bench_util.h"

namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Collapses edges by quadric error until `target` triangles remain (a scan of the wanted size).
void Decimate(int target, Eigen::MatrixXd* V, Eigen::MatrixXi* F) {
  const meshcap::Decimation d = meshcap::Decimate(*V, *F, 0, target);
  Eigen::MatrixXd kept(d.vertices.size(), 3);
  for (size_t k = 0; k < d.vertices.size(); ++k) kept.row(k) = V->row(d.vertices[k]);
  *V = std::move(kept);
  *F = d.F;
}

}  // namespace

int Run(int argc, char** argv);

int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "meshcap_deform_bench: %s\n", e.what());
    return 1;
  }
}

// The contour fit's displacement solve on this mesh: rim observations where the vertex normal
// is nearly perpendicular to one of 8 horizontal views (about the sample's count per vertex),
// solved by the pipeline's conjugate gradients and by the direct factorisation of the coupled
// 3n x 3n system it replaced. Returns {direct ms, CG ms per round, CG iterations, max relative
// difference}.
struct ContourSolveFigures {
  double direct_ms = 0, cg_ms = 0, difference = 0, energy_gap = 0;
  int iterations = 0, observations = 0;
};
ContourSolveFigures BenchContourSolve(const Eigen::MatrixXd& V_in, const Eigen::MatrixXi& F_in,
                                      const std::vector<int>& held_vertices) {
  using namespace meshcap;
  std::vector<int> representatives;
  const std::vector<int> weld = WeldVertices(V_in, 1e-6, &representatives);
  const int n = static_cast<int>(representatives.size());
  Eigen::MatrixXd V(n, 3);
  for (int r = 0; r < n; ++r) V.row(r) = V_in.row(representatives[r]);
  Eigen::MatrixXi F = F_in;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) F(f, c) = weld[F_in(f, c)];
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(n, 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::RowVector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const Eigen::RowVector3d normal = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) N.row(F(f, k)) += normal;
  }
  std::vector<RimDisplacementSolver::Observation> rims;
  for (int view = 0; view < 8; ++view) {
    const double angle = 2 * M_PI * view / 8;
    const Eigen::Vector3d ray(std::cos(angle), std::sin(angle), 0);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d normal = N.row(i).transpose().normalized();
      if (!(std::abs(normal.dot(ray)) < 0.3)) continue;
      const Eigen::Vector3d outline = (normal - normal.dot(ray) * ray).normalized();
      rims.push_back({i, outline, 0.004 * std::sin(0.01 * i + view)});
    }
  }
  Eigen::VectorXd held = Eigen::VectorXd::Zero(n);
  for (int v : held_vertices) held[weld[v]] = 0.5;
  const Eigen::SparseMatrix<double> L = CotangentLaplacian(V, F);
  const Eigen::SparseMatrix<double> LtL = L.transpose() * L;

  ContourSolveFigures out;
  out.observations = static_cast<int>(rims.size());
  RimDisplacementSolver solver(LtL);
  solver.Solve(rims, held, 1.0);  // the first call also analyses the preconditioner
  const auto a = Clock::now();
  const int rounds = 3;
  Eigen::MatrixXd u;
  for (int round = 0; round < rounds; ++round) u = solver.Solve(rims, held, 1.0);
  out.cg_ms = 1e3 * Seconds(a, Clock::now()) / rounds;
  out.iterations = solver.last_iterations();

  const auto b = Clock::now();
  Eigen::SparseMatrix<double> A;
  Eigen::VectorXd rhs;
  solver.CoupledSystem(rims, held, 1.0, &A, &rhs);
  CholmodFactor factor;
  factor.Compute(A);
  Eigen::MatrixXd x;
  factor.Solve(rhs, &x);
  out.direct_ms = 1e3 * Seconds(b, Clock::now());
  const Eigen::MatrixXd expected = x.reshaped(3, n).transpose();
  out.difference = (u - expected).cwiseAbs().maxCoeff() / expected.cwiseAbs().maxCoeff();
  // Optimality gap: E(u) = u^T A u - 2 b^T u is what both minimise; E(u*) = -b^T u*.
  const Eigen::VectorXd u_flat = u.transpose().reshaped();
  const double optimum = -rhs.dot(x.col(0));
  out.energy_gap = (u_flat.dot(A * u_flat) - 2 * rhs.dot(u_flat) - optimum) / std::abs(optimum);
  return out;
}

int Run(int argc, char** argv) {
  using namespace meshcap;
  std::string scan_path;
  int frames = 200;
  int triangles = 0;  // 0: subdivide to >= 50k, no decimation
  int anchors = 50;
  std::string json_path;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--frames" && i + 1 < argc) frames = std::max(1, std::atoi(argv[++i]));
    else if (arg == "--triangles" && i + 1 < argc) triangles = std::max(100, std::atoi(argv[++i]));
    else if (arg == "--anchors" && i + 1 < argc) anchors = std::max(3, std::atoi(argv[++i]));
    else if (arg == "--json" && i + 1 < argc) json_path = argv[++i];
    else if (arg.rfind("--", 0) == 0) throw std::invalid_argument("unknown option " + arg);
    else scan_path = arg;
  }
  const std::filesystem::path sample =
      std::filesystem::path(MESHCAP_SOURCE_DIR) / "blend_samples/cesium_walk/scan.obj";
  if (scan_path.empty() && std::filesystem::exists(sample)) scan_path = sample.string();

  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  std::string name;
  if (!scan_path.empty()) {
    const TriangleMesh mesh = ReadTriangleMesh(scan_path);
    V = mesh.V;
    F = mesh.F;
    name = std::filesystem::path(scan_path).filename().string();
  } else {
    const TriangleMesh mesh = MakeCylinder(0.15, 1.7, 48, 80);
    V = mesh.V;
    F = mesh.F;
    name = "cylinder";
  }
  int levels = 0;
  while (F.rows() < (triangles > 0 ? triangles : 50000)) {
    Eigen::MatrixXd V2;
    Eigen::MatrixXi F2;
    MidpointSubdivide(V, F, &V2, &F2);
    V = std::move(V2);
    F = std::move(F2);
    ++levels;
  }
  const long long subdivided_triangles = F.rows();
  const auto decimate_start = Clock::now();
  if (triangles > 0 && F.rows() > triangles * 1.01) Decimate(triangles, &V, &F);
  const double decimate_seconds = Seconds(decimate_start, Clock::now());

  // About `anchors` constraints: bisect T_DIST over a few hundred of the scan's own vertices as
  // stand-in tracks (their closest-vertex search is brute force, #tracks x #V).
  const int stride = std::max<int>(1, static_cast<int>(V.rows() / 600));
  Eigen::MatrixXd candidates((V.rows() + stride - 1) / stride, 3);
  for (Eigen::Index i = 0; i < candidates.rows(); ++i) candidates.row(i) = V.row(i * stride);
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(candidates.rows());
  double lo = 0.01, hi = 1.0;
  ConstraintSelection selection;
  for (int it = 0; it < 30; ++it) {
    const double mid = 0.5 * (lo + hi);
    selection = SelectConstraints(candidates, ones, V, {.t_dist = mid, .seed = 1});
    if (static_cast<int>(selection.tracks.size()) == anchors) break;
    (static_cast<int>(selection.tracks.size()) > anchors ? lo : hi) = mid;
  }
  const std::vector<int>& targets = selection.target_vertices;
  const int h = static_cast<int>(targets.size());
  Eigen::MatrixXd reference(h, 3);
  for (int k = 0; k < h; ++k) reference.row(k) = V.row(targets[k]);

  std::printf("mesh %s x%d subdivision%s: %lld vertices, %lld triangles, %d constraints\n",
              name.c_str(), levels,
              subdivided_triangles != F.rows()
                  ? (" (" + std::to_string(subdivided_triangles) + " triangles), decimated").c_str()
                  : "",
              (long long)V.rows(), (long long)F.rows(), h);

  LaplacianDeformer deformer;
  const auto t0 = Clock::now();
  deformer.Precompute(V, F, targets);
  const auto t1 = Clock::now();
  std::printf("precompute: %.3f s (%d solver vertices after welding, Laplacian factor "
              "non-zeros %.2fM)\n",
              Seconds(t0, t1), deformer.solver_vertex_count(), deformer.factor_nonzeros() / 1e6);
  std::printf("solve threads %d, back-substitution on both threads %.0f%%\n",
              deformer.solve_threads(), 100.0 * deformer.parallel_back_substitution());

  // Frames: a rotating, translating and bending set of points, with varying confidences.
  const Eigen::Vector3d centre = V.colwise().mean().transpose();
  auto frame_positions = [&](int f) {
    const double s = f / double(frames);
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(0.6 * s, Eigen::Vector3d(0.2, 0.1, 1).normalized()).toRotationMatrix();
    Eigen::MatrixXd P(h, 3);
    for (int k = 0; k < h; ++k) {
      Eigen::Vector3d p = reference.row(k).transpose() - centre;
      p.x() += 0.05 * std::sin(6.0 * p.z() + s);  // non-rigid wobble
      P.row(k) = (R * p + centre + Eigen::Vector3d(0.3 * s, 0, 0)).transpose();
    }
    return P;
  };
  std::vector<Eigen::MatrixXd> positions;
  std::vector<Eigen::VectorXd> confidences, uniform;
  for (int f = 0; f < frames; ++f) {
    positions.push_back(frame_positions(f));
    Eigen::VectorXd c(h);
    for (int k = 0; k < h; ++k) c[k] = 40.0 + 30.0 * std::sin(0.7 * k + 0.1 * f);  // [1/m]
    confidences.push_back(c);
    uniform.push_back(Eigen::VectorXd::Constant(h, 60.0));
  }
  double checksum = 0;
  double cpu_per_frame = 0;  // of the last run [s]
  auto run = [&](LaplacianDeformer& deformer, const std::vector<Eigen::VectorXd>& conf) {
    deformer.Solve(positions[0], conf[0]);  // warm-up
    const auto a = Clock::now();
    const std::clock_t cpu0 = std::clock();
    DeformTimings sum;
    for (int f = 0; f < frames; ++f) {
      checksum += deformer.Solve(positions[f], conf[f])(0, 0);
      const DeformTimings& t = deformer.last_timings();
      sum.rotations += t.rotations;
      sum.interpolation += t.interpolation;
      sum.back_substitution += t.back_substitution;
      sum.update += t.update;
      sum.rigid += t.rigid;
    }
    const double per_frame = Seconds(a, Clock::now()) / frames;
    const double cpu = double(std::clock() - cpu0) / CLOCKS_PER_SEC / frames;
    cpu_per_frame = cpu;
    std::printf("  wall %.2f ms/frame, process CPU %.2f ms/frame\n", 1e3 * per_frame, 1e3 * cpu);
    std::printf("  stages [ms]: rotations %.2f, quaternion field + rotated d %.2f, "
                "back-substitution %.2f, small system + N^2 S r %.2f, rigid rounds + volume "
                "%.2f\n",
                1e3 * sum.rotations / frames, 1e3 * sum.interpolation / frames,
                1e3 * sum.back_substitution / frames, 1e3 * sum.update / frames,
                1e3 * sum.rigid / frames);
    return per_frame;
  };
  std::printf("varying confidences, %d thread%s:\n", deformer.solve_threads(),
              deformer.solve_threads() > 1 ? "s" : "");
  const int threads = deformer.solve_threads();
  const double varying = run(deformer, confidences);
  const double varying_cpu = cpu_per_frame;
  std::printf("equal confidences:\n");
  const double equal = run(deformer, uniform);
  // The same frames on one thread (the machine is shared: tells a busy second core apart).
  double single = varying;
  if (threads > 1) {
    DeformOptions one_thread;
    one_thread.threads = 1;
    LaplacianDeformer single_deformer(one_thread);
    single_deformer.Precompute(V, F, targets);
    std::printf("varying confidences, 1 thread:\n");
    single = run(single_deformer, confidences);
  }
  // The opt-in refinements (3 as-rigid-as-possible rounds and the volume scale), same frames.
  LaplacianDeformer rigid_deformer({.rigid_iterations = 3, .preserve_volume = true});
  rigid_deformer.Precompute(V, F, targets);
  std::printf("varying confidences, 3 rigid rounds + volume scale:\n");
  const double rigid = run(rigid_deformer, confidences);
  const double blender_ms = 225.0;  // Blender 3.4 Laplacian Deform, 112k triangles, 50 anchors
  const double paper_fps = 5.0;     // paper, 20k-50k triangles
  std::printf("\n%-46s %10s %10s\n", "per-frame solve", "ms/frame", "fps");
  std::printf("%-46s %10.2f %10.1f\n", "meshcap, varying confidences", varying * 1e3,
              1.0 / varying);
  std::printf("%-46s %10.2f %10.1f\n", "meshcap, equal confidences", equal * 1e3,
              1.0 / equal);
  std::printf("%-46s %10.2f %10.1f\n", "meshcap, varying confidences, 1 thread", single * 1e3,
              1.0 / single);
  std::printf("%-46s %10.2f %10.1f\n", "meshcap, + 3 rigid rounds + volume scale", rigid * 1e3,
              1.0 / rigid);
  std::printf("%-46s %10.2f %10.1f\n", "paper (20k-50k triangles, Pentium IV)", 1e3 / paper_fps,
              paper_fps);
  std::printf("%-46s %10.2f %10.1f\n", "Blender Laplacian Deform (112k tri, ANCHORS)", blender_ms,
              1e3 / blender_ms);
  std::printf("\nratios: %.1fx the paper's fps, %.1fx faster than Blender per frame "
              "(Blender scaled to this mesh by triangle count: %.1fx); target 200 fps: %s\n",
              (1.0 / varying) / paper_fps, blender_ms / (varying * 1e3),
              blender_ms * (F.rows() / 112000.0) / (varying * 1e3),
              1.0 / varying >= 200 ? "met" : "NOT met");
  const ContourSolveFigures contour = BenchContourSolve(V, F, targets);
  std::printf("\ncontour fit displacement solve, %d rim observations (8 views), per round:\n"
              "  conjugate gradients %.1f ms (%d iterations), direct 3n factorisation %.1f ms: "
              "%.1fx faster; energy above the minimum by %.1e of it, max difference %.1e of the "
              "largest displacement\n",
              contour.observations, contour.cg_ms, contour.iterations, contour.direct_ms,
              contour.direct_ms / contour.cg_ms, contour.energy_gap, contour.difference);
  const double peak_mib = meshcap::bench::PeakRssMiB();
  std::printf("peak memory (maxrss) %.0f MiB\n", peak_mib);
  std::printf("(checksum %.6f)\n", checksum);
  if (!json_path.empty()) {
    const nlohmann::json out = {
        {"mesh", name}, {"vertices", V.rows()}, {"triangles", F.rows()},
        {"subdivision_levels", levels}, {"decimate_s", decimate_seconds}, {"constraints", h},
        {"frames", frames}, {"precompute_s", Seconds(t0, t1)},
        {"ms_per_frame", 1e3 * varying}, {"fps", 1.0 / varying},
        {"cpu_ms_per_frame", 1e3 * varying_cpu},
        {"ms_per_frame_equal_confidence", 1e3 * equal},
        {"ms_per_frame_one_thread", 1e3 * single},
        {"ms_per_frame_rigid3_volume", 1e3 * rigid}, {"solve_threads", threads},
        {"target_fps", 200.0},
        {"paper_fps", paper_fps}, {"peak_rss_mib", peak_mib},
        {"contour_observations", contour.observations}, {"contour_cg_ms", contour.cg_ms},
        {"contour_cg_iterations", contour.iterations}, {"contour_direct_ms", contour.direct_ms},
        {"contour_difference", contour.difference}, {"contour_energy_gap", contour.energy_gap}};
    std::ofstream file(json_path);
    if (!file) throw std::invalid_argument(json_path + ": cannot write");
    file << out.dump(2) << "\n";
  }
  return 0;
}

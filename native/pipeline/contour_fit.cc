#include "pipeline/contour_fit.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <utility>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "camera/rasterize.h"
#include "mesh/decimate.h"
#include "mesh/geometry.h"
#include "mesh/radius_grid.h"
#include "mesh/triangle_mesh.h"
#include "silhouette/visual_hull.h"
#include "util/error.h"

namespace meshcap {

bool ContourFitOptions::Check(std::string* error) const {
  auto fail = [&](const char* message) {
    if (error) *error = message;
    return false;
  };
  if (iterations < 1 || iterations > 20) return fail("contour iterations must be in 1..20");
  if (!(search > 0) || !std::isfinite(search)) return fail("contour search must be > 0 pixels");
  if (!(rim_cosine > 0 && rim_cosine < 1)) return fail("contour rim_cosine must be in (0, 1)");
  if (!(weight > 0) || !std::isfinite(weight)) return fail("contour weight must be > 0");
  if (!(track_weight > 0) || !std::isfinite(track_weight))
    return fail("contour track_weight must be > 0");
  if (proxy_vertices != 0 && proxy_vertices < 100)
    return fail("contour proxy_vertices must be 0 (off) or at least 100");
  return true;
}

namespace {

// Keeps the system definite on mesh parts with no target at all; far below any real weight.
constexpr double kRegularisation = 1e-8;
constexpr double kStep = 0.5;        // [px] of the boundary search
constexpr double kOutlineReach = 2.0;  // [px] farthest a rim vertex may be from the outline
constexpr double kMaxStep = 2.0;     // [px] largest move asked of a rim vertex per round
constexpr double kMaskBlur = 0.7;    // [px] sigma: a sub-pixel boundary from a binary mask

Eigen::MatrixXd VertexNormals(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(V.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::RowVector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const Eigen::RowVector3d n = (b - a).cross(c - a);  // area-weighted
    for (int k = 0; k < 3; ++k) N.row(F(f, k)) += n;
  }
  for (Eigen::Index i = 0; i < N.rows(); ++i) {
    const double length = N.row(i).norm();
    if (length > 0) N.row(i) /= length;
  }
  return N;
}

// Bilinear sample of a CV_32F image; outside the image reads 0 (no subject).
double Sample(const cv::Mat& image, const Eigen::Vector2d& p) {
  const double x = p.x(), y = p.y();
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const double fx = x - x0, fy = y - y0;
  auto at = [&](int u, int v) -> double {
    if (u < 0 || v < 0 || u >= image.cols || v >= image.rows) return 0.0;
    return image.at<float>(v, u);
  };
  return (1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x0 + 1, y0)) +
         fy * ((1 - fx) * at(x0, y0 + 1) + fx * at(x0 + 1, y0 + 1));
}

// 0..1, the 0.5 level a sub-pixel boundary.
cv::Mat SoftMask(const cv::Mat& mask) {
  cv::Mat soft;
  cv::Mat(mask != 0).convertTo(soft, CV_32F, 1.0 / 255);
  cv::GaussianBlur(soft, soft, cv::Size(0, 0), kMaskBlur);
  return soft;
}

// Signed offset [px] along m from p to the silhouette's 0.5 level, nearest first in the
// direction the value at p says (inside: outwards, outside: inwards); false if not within reach.
bool BoundaryOffset(const cv::Mat& silhouette, const Eigen::Vector2d& p, const Eigen::Vector2d& m,
                    double reach, double* offset) {
  const double f0 = Sample(silhouette, p) - 0.5;
  const double direction = f0 > 0 ? 1.0 : -1.0;
  double s_prev = 0, f_prev = f0;
  for (double s = kStep; s <= reach + 1e-9; s += kStep) {
    const double f = Sample(silhouette, p + direction * s * m) - 0.5;
    if ((f > 0) != (f0 > 0)) {
      const double crossing = s_prev + (s - s_prev) * f_prev / (f_prev - f);
      *offset = direction * crossing;
      return true;
    }
    s_prev = s;
    f_prev = f;
  }
  return false;
}

}  // namespace

ContourFitter::ContourFitter(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                             const std::vector<int>& held, const ContourFitOptions& options,
                             double weld_distance)
    : options_(options) {
  std::string error;
  if (!options_.Check(&error)) ThrowInvalid("contour fit: ", error);
  ValidateMesh(V, F, "contour fit: scan");
  weld_ = WeldVertices(V, weld_distance, &representatives_);
  Eigen::MatrixXd V_welded(representatives_.size(), 3);
  for (size_t r = 0; r < representatives_.size(); ++r) V_welded.row(r) = V.row(representatives_[r]);
  F_welded_.resize(F.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) F_welded_(f, c) = weld_[F(f, c)];
  std::vector<int> held_welded;
  for (int h : held) {
    if (h < 0 || h >= V.rows()) ThrowInvalid("contour fit: held vertex ", h, " outside the scan");
    held_welded.push_back(weld_[h]);
  }
  const int n = static_cast<int>(representatives_.size());
  const Eigen::SparseMatrix<double> L = CotangentLaplacian(V_welded, F_welded_);
  std::vector<int> fit_of(n, -1);  // welded id -> fit mesh id
  if (options_.proxy_vertices > 0 && n > options_.proxy_vertices) {
    // Decimated without regard to the held vertices: the same proxy for every constraint set
    // (the pipeline's passes, Blender's re-solves of edited frames).
    const Decimation proxy = Decimate(V_welded, F_welded_, options_.proxy_vertices, 0);
    fit_ids_ = proxy.vertices;
    F_fit_ = proxy.F;
    for (size_t k = 0; k < fit_ids_.size(); ++k) fit_of[fit_ids_[k]] = static_cast<int>(k);
    Eigen::MatrixXd V_fit(fit_ids_.size(), 3);
    for (size_t k = 0; k < fit_ids_.size(); ++k) V_fit.row(k) = V_welded.row(fit_ids_[k]);
    // A held vertex the proxy does not have holds its nearest proxy vertex, and moves with it.
    std::vector<int> boundary = fit_ids_;
    const double reach = (V_welded.colwise().maxCoeff() - V_welded.colwise().minCoeff()).norm();
    const RadiusGrid nearest(V_fit, 2 * reach + 1e-9, reach / 64 + 1e-12);
    for (int h : held_welded) {
      if (fit_of[h] >= 0) {
        held_.push_back(fit_of[h]);
        continue;
      }
      double d2 = 0;
      const int k = nearest.Nearest(V_welded.row(h).transpose(), &d2);
      held_.push_back(k);
      if (fit_of[h] == -2) continue;  // held twice: already following
      fit_of[h] = -2;
      boundary.push_back(h);
      follows_.push_back(k);
    }
    // A part the proxy has no vertex on (only a vertex whose cotangent weights are all 0 can be
    // one) stays put.
    int components = 0;
    const Eigen::VectorXi component = MatrixComponents(L, &components);
    std::vector<char> anchored(components, 0);
    for (int v : boundary) anchored[component[v]] = 1;
    for (int i = 0; i < n; ++i)
      if (!anchored[component[i]] && fit_of[i] == -1) {
        boundary.push_back(i);
        ++still_;
      }
    // The whole scan's displacement: harmonic (L u = 0) between those vertices.
    transfer_.Precompute(L, boundary, /*dense_basis=*/false);
    proxy_ = true;
    const Eigen::SparseMatrix<double> L_fit = CotangentLaplacian(V_fit, F_fit_);
    solver_ = RimDisplacementSolver(L_fit.transpose() * L_fit);
  } else {
    fit_ids_.resize(n);
    std::iota(fit_ids_.begin(), fit_ids_.end(), 0);
    F_fit_ = F_welded_;
    solver_ = RimDisplacementSolver(L.transpose() * L);
    held_ = held_welded;
  }
}

Eigen::MatrixXd ContourFitter::ToFullMesh(const Eigen::MatrixXd& u_fit) {
  if (!proxy_) return u_fit;
  Eigen::MatrixXd values =
      Eigen::MatrixXd::Zero(u_fit.rows() + static_cast<Eigen::Index>(follows_.size()) + still_, 3);
  values.topRows(u_fit.rows()) = u_fit;
  for (size_t j = 0; j < follows_.size(); ++j) values.row(u_fit.rows() + j) = u_fit.row(follows_[j]);
  return transfer_.Interpolate(values);
}

RimDisplacementSolver::RimDisplacementSolver(const Eigen::SparseMatrix<double>& LtL) {
  if (LtL.rows() != LtL.cols()) ThrowInvalid("RimDisplacementSolver: L^T L is not square");
  // Every diagonal entry stored, also a vertex in no triangle (its row is empty): the
  // preconditioner's diagonal is set there.
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(LtL.nonZeros() + LtL.rows());
  for (Eigen::Index col = 0; col < LtL.outerSize(); ++col)
    for (Eigen::SparseMatrix<double>::InnerIterator it(LtL, col); it; ++it)
      entries.emplace_back(it.row(), col, it.value());
  for (Eigen::Index i = 0; i < LtL.rows(); ++i) entries.emplace_back(i, i, 0.0);
  LtL_.resize(LtL.rows(), LtL.cols());
  LtL_.setFromTriplets(entries.begin(), entries.end());
  LtL_.makeCompressed();
  smoothness_values_.assign(LtL_.valuePtr(), LtL_.valuePtr() + LtL_.nonZeros());
  diagonal_entries_.assign(LtL_.rows(), -1);
  for (Eigen::Index col = 0; col < LtL_.outerSize(); ++col)
    for (Eigen::SparseMatrix<double>::InnerIterator it(LtL_, col); it; ++it)
      if (it.row() == col) diagonal_entries_[col] = static_cast<int>(&it.value() - LtL_.valuePtr());
  preconditioner_ = LtL_;
}

Eigen::MatrixXd RimDisplacementSolver::Solve(const std::vector<Observation>& observations,
                                             const Eigen::VectorXd& held_weight, double weight) {
  const Eigen::Index n = LtL_.rows();
  if (held_weight.size() != n)
    ThrowInvalid("RimDisplacementSolver: ", held_weight.size(), " held weights for ", n,
                 " vertices");
  const double w2 = weight * weight;
  const Eigen::VectorXd diagonal = held_weight.array().square() + kRegularisation;
  std::vector<int> block_of(n, -1);
  std::vector<Eigen::Matrix3d> blocks;  // M_i of the observed vertices
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(n, 3);
  for (const Observation& o : observations) {
    if (o.vertex < 0 || o.vertex >= n)
      ThrowInvalid("RimDisplacementSolver: vertex ", o.vertex, " outside the system");
    int& k = block_of[o.vertex];
    if (k < 0) {
      k = static_cast<int>(blocks.size());
      blocks.push_back(Eigen::Matrix3d::Zero());
    }
    blocks[k] += w2 * o.direction * o.direction.transpose();
    b.row(o.vertex) += w2 * o.distance * o.direction.transpose();
  }
  double* values = preconditioner_.valuePtr();
  std::copy(smoothness_values_.begin(), smoothness_values_.end(), values);
  for (Eigen::Index i = 0; i < n; ++i)
    values[diagonal_entries_[i]] +=
        diagonal[i] + (block_of[i] < 0 ? 0.0 : 0.25 * blocks[block_of[i]].trace());
  factor_.Refactor(preconditioner_);

  auto apply = [&](const Eigen::MatrixXd& x) {
    Eigen::MatrixXd y = LtL_ * x;
    for (Eigen::Index i = 0; i < n; ++i) {
      y.row(i) += diagonal[i] * x.row(i);
      if (block_of[i] >= 0) y.row(i) += x.row(i) * blocks[block_of[i]];  // M_i symmetric
    }
    return y;
  };
  auto dot = [](const Eigen::MatrixXd& a, const Eigen::MatrixXd& c) {
    return (a.array() * c.array()).sum();
  };
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(n, 3), r = b, z, p, q;
  const double stop = kRelativeResidual * b.norm();
  factor_.Solve(r, &z);
  p = z;
  double rz = dot(r, z);
  int iteration = 0;
  for (; iteration < kMaxIterations && r.norm() > stop; ++iteration) {
    q = apply(p);
    const double alpha = rz / dot(p, q);
    x += alpha * p;
    r -= alpha * q;
    factor_.Solve(r, &z);
    const double rz_next = dot(r, z);
    p = z + (rz_next / rz) * p;
    rz = rz_next;
  }
  last_iterations_ = iteration;
  return x;
}

void RimDisplacementSolver::CoupledSystem(const std::vector<Observation>& observations,
                                          const Eigen::VectorXd& held_weight, double weight,
                                          Eigen::SparseMatrix<double>* A,
                                          Eigen::VectorXd* b) const {
  const Eigen::Index n = LtL_.rows();
  const double w2 = weight * weight;
  std::vector<Eigen::Triplet<double>> entries;
  for (Eigen::Index col = 0; col < LtL_.outerSize(); ++col)
    for (Eigen::SparseMatrix<double>::InnerIterator it(LtL_, col); it; ++it)
      for (int k = 0; k < 3; ++k) entries.emplace_back(3 * it.row() + k, 3 * col + k, it.value());
  for (Eigen::Index i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k)
      entries.emplace_back(3 * i + k, 3 * i + k, held_weight[i] * held_weight[i] + kRegularisation);
  *b = Eigen::VectorXd::Zero(3 * n);
  for (const Observation& o : observations) {
    if (o.vertex < 0 || o.vertex >= n)
      ThrowInvalid("RimDisplacementSolver: vertex ", o.vertex, " outside the system");
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c)
        entries.emplace_back(3 * o.vertex + r, 3 * o.vertex + c,
                             w2 * o.direction[r] * o.direction[c]);
      (*b)[3 * o.vertex + r] += w2 * o.distance * o.direction[r];
    }
  }
  A->resize(3 * n, 3 * n);
  A->setFromTriplets(entries.begin(), entries.end());
}

Eigen::MatrixXd ContourFitter::Fit(const Eigen::MatrixXd& V_t, const std::vector<Camera>& cameras,
                                   const std::vector<cv::Mat>& silhouettes,
                                   const std::vector<bool>& pinned) {
  if (!pinned.empty() && pinned.size() != held_.size())
    ThrowInvalid("contour fit: ", pinned.size(), " pinned flags for ", held_.size(),
                 " held vertices");
  if (V_t.rows() != static_cast<Eigen::Index>(weld_.size()) || V_t.cols() != 3)
    ThrowInvalid("contour fit: expected ", weld_.size(), " x 3 vertices");
  CheckSilhouettes("contour fit", cameras, silhouettes, true);
  std::vector<cv::Mat> soft(cameras.size());
  for (size_t c = 0; c < cameras.size(); ++c)
    if (!silhouettes[c].empty()) soft[c] = SoftMask(silhouettes[c]);  // else it abstains

  Eigen::MatrixXd V(representatives_.size(), 3);  // welded
  for (size_t r = 0; r < representatives_.size(); ++r) V.row(r) = V_t.row(representatives_[r]);
  // Rims and the solve are on the fit mesh (the proxy's vertices, or all); the outline is the
  // whole mesh's.
  const Eigen::Index n = static_cast<Eigen::Index>(fit_ids_.size());
  Eigen::VectorXd held_weight = Eigen::VectorXd::Zero(n);  // > 0 = held, never a rim target
  // Pinned: 100 against the rims' 1 leaves it about 1e-4 of the outline's pull.
  constexpr double kPinnedWeight = 100;
  for (size_t i = 0; i < held_.size(); ++i)
    held_weight[held_[i]] = std::max(held_weight[held_[i]], !pinned.empty() && pinned[i]
                                                                ? kPinnedWeight
                                                                : options_.track_weight);

  last_rim_points_ = 0;
  last_mean_offset_ = 0;
  for (int round = 0; round < options_.iterations; ++round) {
    Eigen::MatrixXd V_fit(n, 3);
    for (Eigen::Index k = 0; k < n; ++k) V_fit.row(k) = V.row(fit_ids_[k]);
    const Eigen::MatrixXd normals = VertexNormals(V_fit, F_fit_);
    std::vector<RimDisplacementSolver::Observation> rims;
    double offset_sum = 0;
    for (size_t c = 0; c < cameras.size(); ++c) {
      if (soft[c].empty()) continue;
      const Camera& camera = cameras[c];
      const cv::Mat model = SoftMask(RasterizeSilhouette(camera, V, F_welded_));
      const Eigen::Vector3d centre = camera.Center();
      for (Eigen::Index i = 0; i < n; ++i) {
        if (held_weight[i] > 0) continue;
        const Eigen::Vector3d v = V_fit.row(i).transpose(), normal = normals.row(i).transpose();
        if (normal.squaredNorm() == 0) continue;
        const Eigen::Vector3d ray = (v - centre).normalized();
        if (std::abs(normal.dot(ray)) > options_.rim_cosine) continue;
        Eigen::Vector2d p, p_out;
        if (!camera.Project(v, &p) || !camera.InImage(p)) continue;
        // The outward direction in the image: the projection of a short step along the normal.
        const double step = 1e-3 * std::max(1.0, (v - centre).norm());
        if (!camera.Project(v + step * normal, &p_out)) continue;
        Eigen::Vector2d m = p_out - p;
        if (m.norm() < 1e-9) continue;
        m.normalize();
        // The mesh's own outline near the vertex (not hidden behind another part of it), and
        // the silhouette's: the vertex moves by their difference. Measuring both the same way
        // cancels the rasterisation's bias and the vertex's distance from the outline.
        double outline, boundary;
        if (!BoundaryOffset(model, p, m, kOutlineReach, &outline)) continue;
        if (!BoundaryOffset(soft[c], p, m, options_.search, &boundary)) continue;
        // One round moves at most kMaxStep: far, conflicting pulls (a limb whose outline
        // meets another part's) settle over the rounds instead of crumpling the surface.
        const double offset = std::clamp(boundary - outline, -kMaxStep, kMaxStep);
        // The image's outline normal in 3D at the vertex (one pixel's step at its depth): the
        // observation fixes the vertex's motion along it only, not along the ray or the outline.
        const Eigen::Vector3d direction = camera.RayDirection(p + m);
        const double along = camera.R.row(2).dot(direction);
        if (!(along > 1e-9)) continue;
        const Eigen::Vector3d pixel_step =
            centre + direction * (camera.PointInCamera(v).z() / along) - v;
        const double pixel_size = pixel_step.norm();
        if (!(pixel_size > 0)) continue;
        rims.push_back({static_cast<int>(i), pixel_step / pixel_size, offset * pixel_size});
        offset_sum += std::abs(offset);
      }
    }
    if (round == 0) {
      last_rim_points_ = static_cast<int>(rims.size());
      last_mean_offset_ = rims.empty() ? 0 : offset_sum / rims.size();
    }
    if (rims.empty()) break;
    V += ToFullMesh(solver_.Solve(rims, held_weight, options_.weight));
  }
  Eigen::MatrixXd out(V_t.rows(), 3);
  for (Eigen::Index i = 0; i < V_t.rows(); ++i) out.row(i) = V.row(weld_[i]);
  return out;
}

}  // namespace meshcap

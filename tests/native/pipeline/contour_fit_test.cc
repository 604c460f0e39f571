// The contour fit: outlines pulled onto silhouettes, outwards and inwards, to sub-pixel
// accuracy; held vertices stay; on the sample a displaced hand is brought back.
#include "pipeline/contour_fit.h"

#include <gtest/gtest.h>

#include <cstdio>

#include <cmath>
#include <numeric>

#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>
#include <opencv2/imgcodecs.hpp>

#include "camera/rasterize.h"
#include "deform/constraint_selection.h"
#include "io/calibration.h"
#include "io/npy.h"
#include "mesh/geometry.h"
#include "mesh/mesh_io.h"
#include "mesh/primitives.h"
#include "pipeline/sample_truth.h"
#include "test_cameras.h"
#include "test_support.h"

namespace meshcap {
namespace {

using testing::Render;
using testing::RingOfNine;

double MeanRadius(const Eigen::MatrixXd& V) { return V.rowwise().norm().mean(); }

// A sphere fitted to the silhouettes of a larger and of a smaller one: the outline moves out
// and in, and the radius comes within a few millimetres (a pixel is 6 mm here), where the
// starting error was 15 mm.
TEST(ContourFit, GrowsAndShrinksASphereOntoItsSilhouettes) {
  const TriangleMesh sphere = MakeIcosphere(0.3, 3);
  const std::vector<Camera> cameras = RingOfNine();
  for (double truth : {0.315, 0.285}) {
    const std::vector<cv::Mat> masks = Render(cameras, sphere.V * (truth / 0.3), sphere.F);
    ContourFitter fitter(sphere.V, sphere.F, {}, ContourFitOptions{.iterations = 6});
    const Eigen::MatrixXd fitted = fitter.Fit(sphere.V, cameras, masks);
    EXPECT_GT(fitter.last_rim_points(), 100);
    EXPECT_NEAR(fitter.last_mean_offset(), 0.015 * 500 / 3, 1.0);  // ~2.5 px off at first
    EXPECT_NEAR(MeanRadius(fitted), truth, 0.003) << "true radius " << truth;
    // Still a sphere: no vertex far from the mean radius.
    const Eigen::ArrayXd radius = fitted.rowwise().norm().array();
    EXPECT_LT((radius - radius.mean()).abs().maxCoeff(), 0.012);
  }
}

// A dense sphere fitted on a 1,500-vertex proxy: the same shape as the fit of the whole mesh
// to a quarter of a pixel (6 mm here; 1.5 mm mean radius difference), and the held vertices stay
// (with the proxy vertex nearest each). The proxy does not depend on what is held.
TEST(ContourFit, AProxyFitsADenseMeshAsTheWholeMeshFitDoes) {
  const TriangleMesh sphere = MakeIcosphere(0.3, 5);  // 10,242 vertices
  const std::vector<Camera> cameras = RingOfNine();
  const std::vector<cv::Mat> masks = Render(cameras, sphere.V * (0.315 / 0.3), sphere.F);
  const std::vector<int> held = {3, 4000, 9000};
  ContourFitter whole(sphere.V, sphere.F, held,
                      ContourFitOptions{.iterations = 6, .track_weight = 10, .proxy_vertices = 0});
  ContourFitter proxy(sphere.V, sphere.F, held,
                      ContourFitOptions{.iterations = 6, .track_weight = 10, .proxy_vertices = 1500});
  EXPECT_EQ(whole.fit_vertex_count(), 10242);
  EXPECT_LE(proxy.fit_vertex_count(), 1500);
  EXPECT_GE(proxy.fit_vertex_count(), 1400);
  const Eigen::MatrixXd a = whole.Fit(sphere.V, cameras, masks);
  const Eigen::MatrixXd b = proxy.Fit(sphere.V, cameras, masks);
  EXPECT_NEAR(MeanRadius(b), 0.315, 0.003);
  EXPECT_NEAR(MeanRadius(a), 0.315, 0.003);
  // The shape: per vertex, the radius. (The vertices also slide along the surface, which the
  // fit leaves free: 3 mm apart on average.)
  const Eigen::ArrayXd ra = a.rowwise().norm().array(), rb = b.rowwise().norm().array();
  EXPECT_LT((ra - rb).abs().mean(), 0.0015);
  const Eigen::ArrayXd radius = b.rowwise().norm().array();
  EXPECT_LT((radius - radius.mean()).abs().maxCoeff(), 0.015);  // no spikes between proxy vertices
  for (int h : held) EXPECT_LT((b.row(h) - sphere.V.row(h)).norm(), 0.002) << h;
  // One more held vertex (a handle added in Blender): the same proxy, and the fit changes
  // near that vertex only.
  std::vector<int> more = held;
  more.push_back(5000);
  ContourFitter added(sphere.V, sphere.F, more,
                      ContourFitOptions{.iterations = 6, .track_weight = 10, .proxy_vertices = 1500});
  EXPECT_EQ(added.fit_vertex_count(), proxy.fit_vertex_count());
  const Eigen::MatrixXd c = added.Fit(sphere.V, cameras, masks);
  EXPECT_LT((c.row(5000) - sphere.V.row(5000)).norm(), 0.002);
  double far_moved = 0;
  int far = 0;
  for (int i = 0; i < c.rows(); ++i)
    if ((sphere.V.row(i) - sphere.V.row(5000)).norm() > 0.2) {
      far_moved += (c.row(i) - b.row(i)).norm();
      ++far;
    }
  EXPECT_GT(far, 3000);
  EXPECT_LT(far_moved / far, 1e-3);  // a sixth of a pixel (measured 0.3 mm)

  const TriangleMesh small = MakeIcosphere(0.3, 2);  // 162 vertices, all held
  std::vector<int> all(small.V.rows());
  std::iota(all.begin(), all.end(), 0);
  ContourFitter everything(small.V, small.F, all, ContourFitOptions{.proxy_vertices = 100});
  EXPECT_LE(everything.fit_vertex_count(), 100);  // decimated whatever is held
  EXPECT_EQ(everything.Fit(small.V, cameras, masks), small.V);  // every proxy vertex held
}

// Held vertices (the track constraints) stay where the feature solve put them, and a sphere
// already on its silhouettes hardly moves.
TEST(ContourFit, HeldVerticesStayAndAFittedMeshStaysPut) {
  const TriangleMesh sphere = MakeIcosphere(0.3, 3);
  const std::vector<Camera> cameras = RingOfNine();
  const std::vector<cv::Mat> exact = Render(cameras, sphere.V, sphere.F);
  ContourFitter still(sphere.V, sphere.F, {}, ContourFitOptions{});
  const Eigen::MatrixXd unchanged = still.Fit(sphere.V, cameras, exact);
  EXPECT_LT(still.last_mean_offset(), 0.5);
  EXPECT_LT((unchanged - sphere.V).rowwise().norm().mean(), 0.002);

  const std::vector<cv::Mat> larger = Render(cameras, sphere.V * 1.05, sphere.F);
  const std::vector<int> held = {0, 5, 17};
  ContourFitter fitter(sphere.V, sphere.F, held, ContourFitOptions{.track_weight = 10});
  const Eigen::MatrixXd fitted = fitter.Fit(sphere.V, cameras, larger);
  for (int h : held) EXPECT_LT((fitted.row(h) - sphere.V.row(h)).norm(), 0.002) << h;
  EXPECT_GT(MeanRadius(fitted), 0.3 + 0.01);
  // A lower weight (2) lets the silhouettes move them too, but less than the free vertices.
  ContourFitter soft(sphere.V, sphere.F, held, ContourFitOptions{.track_weight = 2});
  const Eigen::MatrixXd softer = soft.Fit(sphere.V, cameras, larger);
  const double grown = MeanRadius(softer) - 0.3;
  std::printf("held vertices at weight 2: moved %.1f-%.1f mm, the sphere grew %.1f mm\n",
              1e3 * (softer.row(0) - sphere.V.row(0)).norm(),
              1e3 * (softer.row(17) - sphere.V.row(17)).norm(), 1e3 * grown);
  EXPECT_GT(grown, 0.01);
  for (int h : held) {
    EXPECT_GT((softer.row(h) - sphere.V.row(h)).norm(), 0.002) << h;
    EXPECT_LT((softer.row(h) - sphere.V.row(h)).norm(), 0.9 * grown) << h;
  }
  // The default (0.5) holds them less still.
  ContourFitter loose(sphere.V, sphere.F, held, ContourFitOptions{});
  const Eigen::MatrixXd loosest = loose.Fit(sphere.V, cameras, larger);
  for (int h : held)
    EXPECT_GT((loosest.row(h) - sphere.V.row(h)).norm(),
              (softer.row(h) - sphere.V.row(h)).norm() + 1e-4) << h;
}

// The sample's exact masks at frame 12, a hand shifted 3 cm sideways (within the search
// reach): the fit brings it most of the way back and leaves the rest of the body in place.
TEST(ContourFit, BringsADisplacedHandBackOnTheSample) {
  const testing::DisplacedHand c = testing::MakeDisplacedHand(0.03);
  ASSERT_GT(c.hand.size(), 20u);
  // Track constraints held where they are, none on the hand (as when no trajectory reached it).
  const double y_max = c.truth.col(1).maxCoeff();
  std::vector<int> tracks;
  for (int v : c.Constraints())
    if (c.truth(v, 1) < y_max - 0.3) tracks.push_back(v);
  ContourFitter fitter(c.reference, c.F, tracks, ContourFitOptions{.iterations = 8});
  const Eigen::MatrixXd fitted = fitter.Fit(c.wrong, c.calibration.cameras, c.masks);
  const double before = testing::MeanDistance(c.wrong, c.truth, c.hand),
               after = testing::MeanDistance(fitted, c.truth, c.hand);
  EXPECT_NEAR(before, 0.03, 1e-9);
  EXPECT_LT(after, 0.5 * before) << "mean hand error " << after << " m";
  EXPECT_LT(testing::MeanDistance(fitted, c.truth, c.rest), 0.005);
}

// The conjugate-gradient solve (which never forms the coupled 3n x 3n system) against a
// direct factorisation of that system, with observations in one to three directions at a third of a sphere's vertices.
TEST(ContourFit, DisplacementSolveMatchesTheDirectSolveOfTheCoupledSystem) {
  const TriangleMesh sphere = MakeIcosphere(0.3, 3);  // 642 vertices
  const Eigen::SparseMatrix<double> L = CotangentLaplacian(sphere.V, sphere.F);
  const Eigen::SparseMatrix<double> LtL = L.transpose() * L;
  const int n = static_cast<int>(sphere.V.rows());
  std::vector<RimDisplacementSolver::Observation> observations;
  for (int i = 0; i < n; i += 3)
    for (int k = 0; k <= i % 3 + (i / 3) % 3; ++k) {
      Eigen::Vector3d direction(std::sin(1.3 * i + k), std::cos(0.7 * i - 2 * k), 0.3 * k - 0.4);
      observations.push_back({i, direction.normalized(), 0.01 * std::sin(0.37 * i + k)});
    }
  Eigen::VectorXd held = Eigen::VectorXd::Zero(n);
  for (int i = 1; i < n; i += 17) held[i] = 0.5;
  const double weight = 1.5;

  RimDisplacementSolver solver(LtL);
  const Eigen::MatrixXd u = solver.Solve(observations, held, weight);
  EXPECT_GT(solver.last_iterations(), 0);
  EXPECT_LT(solver.last_iterations(), RimDisplacementSolver::kMaxIterations);  // converged

  Eigen::SparseMatrix<double> A;
  Eigen::VectorXd b;
  solver.CoupledSystem(observations, held, weight, &A, &b);
  // The assembled system is the energy of the header, written out: at any u,
  // u^T A u - 2 b^T u + w^2 sum d^2 = |L u|^2 + sum h^2 |u_i|^2 + w^2 sum (n . u - d)^2.
  const Eigen::MatrixXd any = Eigen::MatrixXd::Random(n, 3) * 0.01;
  double energy = (L * any).squaredNorm(), constant = 0;
  for (int i = 0; i < n; ++i) energy += (held[i] * held[i] + 1e-8) * any.row(i).squaredNorm();
  for (const auto& o : observations) {
    energy += weight * weight * std::pow(any.row(o.vertex).dot(o.direction) - o.distance, 2);
    constant += weight * weight * o.distance * o.distance;
  }
  const Eigen::VectorXd any_flat = any.transpose().reshaped();
  EXPECT_NEAR(any_flat.dot(A * any_flat) - 2 * b.dot(any_flat) + constant, energy,
              1e-9 * energy);
  const Eigen::VectorXd direct = Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>(A).solve(b);
  const Eigen::MatrixXd expected = direct.reshaped(3, n).transpose();
  const double scale = expected.cwiseAbs().maxCoeff();
  ASSERT_GT(scale, 1e-3);
  // Both minimise E(u) = u^T A u - 2 b^T u, whose minimum is -b^T u*. The iterations stop once
  // the energy is all but minimal; what is left is in the directions the observations leave
  // free.
  const Eigen::VectorXd flat = u.transpose().reshaped();
  const double minimum = -b.dot(direct);
  const double gap = (flat.dot(A * flat) - 2 * b.dot(flat) - minimum) / std::abs(minimum);
  EXPECT_GE(gap, -1e-12);
  EXPECT_LT(gap, 1e-5);
  EXPECT_LT((u - expected).cwiseAbs().maxCoeff(), 0.02 * scale);

  // A second call with other observations solves the new system (its preconditioner refactored).
  observations.resize(observations.size() / 2);
  const Eigen::MatrixXd half = solver.Solve(observations, held, weight);
  EXPECT_GT((half - u).cwiseAbs().maxCoeff(), 0.1 * scale);
  solver.CoupledSystem(observations, held, weight, &A, &b);
  const Eigen::VectorXd half_direct =
      Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>(A).solve(b);
  const Eigen::VectorXd half_flat = half.transpose().reshaped();
  const double half_minimum = -b.dot(half_direct);
  EXPECT_LT((half_flat.dot(A * half_flat) - 2 * b.dot(half_flat) - half_minimum) /
                std::abs(half_minimum),
            1e-5);
  observations.push_back({n, Eigen::Vector3d::UnitX(), 0.0});
  EXPECT_THROW(solver.Solve(observations, held, weight), std::invalid_argument);
  EXPECT_THROW(solver.Solve({}, Eigen::VectorXd::Zero(n - 1), weight), std::invalid_argument);

  // A vertex in no triangle (an empty row of L^T L) is solved too: observed, it moves by d
  // along n, as nothing else holds it.
  Eigen::SparseMatrix<double> wider = LtL;
  wider.conservativeResize(n + 1, n + 1);
  RimDisplacementSolver stray(wider);
  const Eigen::Vector3d up = Eigen::Vector3d(1, 2, 2) / 3;
  const Eigen::MatrixXd moved =
      stray.Solve({{n, up, 0.004}}, Eigen::VectorXd::Zero(n + 1), weight);
  EXPECT_LT((moved.row(n).transpose() - 0.004 * up).norm(), 1e-6);
  EXPECT_LT(moved.topRows(n).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(ContourFit, RejectsBadOptionsAndInputs) {
  std::string error;
  EXPECT_FALSE((ContourFitOptions{.iterations = 0}).Check(&error));
  EXPECT_NE(error.find("iterations"), std::string::npos);
  EXPECT_FALSE((ContourFitOptions{.search = 0}).Check(&error));
  EXPECT_FALSE((ContourFitOptions{.rim_cosine = 1.5}).Check(&error));
  EXPECT_FALSE((ContourFitOptions{.weight = 0}).Check(&error));
  EXPECT_TRUE(ContourFitOptions{}.Check(&error));

  const TriangleMesh sphere = MakeIcosphere(0.3, 1);
  EXPECT_THROW(ContourFitter(sphere.V, sphere.F, {9999}, ContourFitOptions{}),
               std::invalid_argument);
  ContourFitter fitter(sphere.V, sphere.F, {}, ContourFitOptions{});
  const std::vector<Camera> cameras = RingOfNine();
  std::vector<cv::Mat> masks = Render(cameras, sphere.V, sphere.F);
  masks[2] = cv::Mat::zeros(100, 100, CV_8U);
  try {
    fitter.Fit(sphere.V, cameras, masks);
    FAIL() << "a silhouette of the wrong size was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cam2"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace meshcap

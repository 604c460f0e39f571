// The silhouette fit on the sample (blend_samples/cesium_walk) with its exact masks: a hand
// displaced out of the body's silhouettes is pulled back towards where it really is.
#include "pipeline/silhouette_fit.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "deform/constraint_selection.h"
#include "io/calibration.h"
#include "io/npy.h"
#include "mesh/mesh_io.h"
#include "mesh/primitives.h"
#include "pipeline/sample_truth.h"
#include "test_support.h"

namespace meshcap {
namespace {

TEST(SilhouetteFit, PullsADisplacedHandBackIntoTheSilhouettes) {
  // The feature solve got everything right but one hand, shifted 8 cm sideways (as when no
  // trajectory reached it).
  const testing::DisplacedHand c = testing::MakeDisplacedHand(0.08);
  ASSERT_GT(c.hand.size(), 20u);
  const VisualHull hull = CarveVisualHull(c.calibration.cameras, c.masks);
  SilhouetteFitter fitter(c.reference, c.F, c.Constraints(),
                          {.enabled = true, .iterations = 6, .weight = 1.0}, DeformOptions{});
  const Eigen::MatrixXd fitted = fitter.Fit(c.wrong, hull);
  EXPECT_GT(fitter.last_outside(), 3);
  const double before = testing::MeanDistance(c.wrong, c.truth, c.hand),
               after = testing::MeanDistance(fitted, c.truth, c.hand);
  EXPECT_NEAR(before, 0.08, 1e-9);
  // The hull only says where the body is not: the part of the hand shifted into space the arm
  // occupied is inside it and is carried back only by its neighbours (measured: 8 -> 4.8 cm).
  EXPECT_LT(after, 0.65 * before) << "mean hand error " << after << " m";
  // The rest of the body, already inside the hull, stays within a centimetre on average.
  EXPECT_LT(testing::MeanDistance(fitted, c.truth, c.rest), 0.01);
}

// Two separate spheres; the only track is on A, and the hull cuts A's top off while holding all
// of B: A's top is pulled down, and B (no track, nothing outside) stays exactly where it is.
TEST(SilhouetteFit, APartWithNoTrackAndNothingOutsideStaysPut) {
  const TriangleMesh sphere = MakeIcosphere(0.3, 2);
  const int n = static_cast<int>(sphere.V.rows()), f = static_cast<int>(sphere.F.rows());
  Eigen::MatrixXd V(2 * n, 3);
  Eigen::MatrixXi F(2 * f, 3);
  V << sphere.V, sphere.V.rowwise() + Eigen::RowVector3d(2, 0, 0);
  F << sphere.F, sphere.F.array() + n;
  VisualHull hull;
  hull.voxel_size = 0.02;
  hull.origin = Eigen::Vector3d(-0.5, -0.5, -0.5);
  hull.dims = Eigen::Vector3i(151, 51, 51);
  hull.occupancy.assign(size_t(hull.dims.prod()), 0);
  std::vector<Eigen::Vector3d> surface;
  for (int k = 0; k < hull.dims.z(); ++k)
    for (int j = 0; j < hull.dims.y(); ++j)
      for (int i = 0; i < hull.dims.x(); ++i) {
        const Eigen::Vector3d c = hull.origin + hull.voxel_size * Eigen::Vector3d(i, j, k);
        const bool keep = c.x() > 1 || c.z() < 0.15;  // A's top carved away
        hull.occupancy[i + hull.dims.x() * (j + hull.dims.y() * k)] = keep;
        if (keep && c.x() < 1 && c.z() > 0.13) surface.push_back(c);
      }
  hull.V.resize(static_cast<int>(surface.size()), 3);
  for (size_t i = 0; i < surface.size(); ++i) hull.V.row(static_cast<int>(i)) = surface[i];

  SilhouetteFitter fitter(V, F, {0}, SilhouetteFitOptions{.enabled = true}, DeformOptions{});
  const Eigen::MatrixXd fitted = fitter.Fit(V, hull);
  EXPECT_GT(fitter.last_outside(), 0);
  EXPECT_LT(fitted.topRows(n).col(2).maxCoeff(), V.topRows(n).col(2).maxCoeff() - 0.05);
  EXPECT_LT((fitted.bottomRows(n) - V.bottomRows(n)).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(SilhouetteFit, RejectsBadOptions) {
  std::string error;
  EXPECT_FALSE((SilhouetteFitOptions{.spacing = 0}).Check(&error));
  EXPECT_NE(error.find("spacing"), std::string::npos);
  EXPECT_FALSE((SilhouetteFitOptions{.iterations = 0}).Check(&error));
  EXPECT_FALSE((SilhouetteFitOptions{.weight = -1}).Check(&error));
  EXPECT_TRUE(SilhouetteFitOptions{}.Check(&error));
}

}  // namespace
}  // namespace meshcap

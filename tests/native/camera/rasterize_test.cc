#include "camera/rasterize.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "io/calibration.h"
#include "io/npy.h"
#include "mesh/mesh_io.h"
#include "pipeline/sample_truth.h"
#include "test_support.h"

namespace meshcap {
namespace {

// A camera at the origin looking down +Z (world = camera frame), f = 100 px, 201 x 201 pixels.
Camera FrontCamera() {
  Camera camera;
  camera.width = camera.height = 201;
  camera.K << 100, 0, 100, 0, 100, 100, 0, 0, 1;
  return camera;
}

TEST(RasterizeSilhouette, SquareCoversTheExpectedPixels) {
  // A 1 m square at 2 m distance spans 50 px: x, y in [75, 125] around the principal point.
  Eigen::MatrixXd V(4, 3);
  V << -0.5, -0.5, 2, 0.5, -0.5, 2, 0.5, 0.5, 2, -0.5, 0.5, 2;
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 0, 2, 3;
  const cv::Mat mask = RasterizeSilhouette(FrontCamera(), V, F);
  const int area = cv::countNonZero(mask);
  EXPECT_NEAR(area, 51 * 51, 2 * 51);  // edge pixels may go either way
  EXPECT_EQ(mask.at<uint8_t>(100, 100), 255);
  EXPECT_EQ(mask.at<uint8_t>(76, 76), 255);
  EXPECT_EQ(mask.at<uint8_t>(73, 100), 0);
  EXPECT_EQ(mask.at<uint8_t>(100, 127), 0);
}

// Exactly the pixels whose centres are inside: a square from 75.3 to 124.6 px covers the
// centres 76..124 (49 x 49), not the pixels its outline only touches.
TEST(RasterizeSilhouette, CoversExactlyThePixelCentresInside) {
  const double lo = (75.3 - 100) / 50, hi = (124.6 - 100) / 50;  // at 2 m, f = 100
  Eigen::MatrixXd V(4, 3);
  V << lo, lo, 2, hi, lo, 2, hi, hi, 2, lo, hi, 2;
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 0, 2, 3;
  const cv::Mat mask = RasterizeSilhouette(FrontCamera(), V, F);
  EXPECT_EQ(cv::countNonZero(mask), 49 * 49);
  EXPECT_EQ(mask.at<uint8_t>(76, 76), 255);
  EXPECT_EQ(mask.at<uint8_t>(124, 124), 255);
  EXPECT_EQ(mask.at<uint8_t>(75, 100), 0);
  EXPECT_EQ(mask.at<uint8_t>(100, 125), 0);
  // Clockwise faces (seen from the back) cover the same pixels.
  F << 0, 2, 1, 0, 3, 2;
  EXPECT_EQ(cv::countNonZero(RasterizeSilhouette(FrontCamera(), V, F) != mask), 0);
}

// The sample's ground-truth mesh against the renderer's own masks (Cycles, coverage > 0.5):
// every camera within 0.3% of the area (measured: at most 14 of ~10,000 pixels differ; the
// old fillConvexPoly raster had ~480 extra).
TEST(RasterizeSilhouette, MatchesTheRenderedMasksOfTheSample) {
  const auto dir = testing::SampleCapture();
  const MeshReadResult scan = ReadMesh(dir / "scan.obj");
  const NpyArray truth = ReadNpy(dir / "ground_truth" / "vertices.npy");
  const std::vector<float> data = truth.ToFloat();
  const Eigen::MatrixXd V = testing::TruthAt(truth, data, 12);
  const std::vector<Camera> cameras = ReadCalibrationJson(dir / "calibration.json").cameras;
  const std::vector<cv::Mat> masks = testing::TruthMasks(dir, cameras, 12);
  for (size_t c = 0; c < cameras.size(); ++c) {
    const cv::Mat mask = masks[c] > 127;
    const cv::Mat model = RasterizeSilhouette(cameras[c], V, scan.mesh.F);
    EXPECT_LT(cv::countNonZero(mask != model), 0.003 * cv::countNonZero(mask)) << cameras[c].name;
  }
}

TEST(RasterizeSilhouette, TrianglesBehindTheCameraAreSkipped) {
  Eigen::MatrixXd V(3, 3);
  V << -1, -1, -2, 1, -1, -2, 0, 1, -2;
  Eigen::MatrixXi F(1, 3);
  F << 0, 1, 2;
  EXPECT_EQ(cv::countNonZero(RasterizeSilhouette(FrontCamera(), V, F)), 0);
}

TEST(SilhouetteOverlap, IsOneForEqualMasksAndDropsWithMismatch) {
  cv::Mat silhouette = cv::Mat::zeros(10, 10, CV_8U);
  silhouette(cv::Rect(0, 0, 10, 5)).setTo(255);  // 50 pixels
  EXPECT_DOUBLE_EQ(SilhouetteOverlap(silhouette, silhouette), 1.0);
  cv::Mat model = silhouette.clone();
  model(cv::Rect(0, 5, 10, 1)).setTo(255);  // 10 extra pixels
  model(cv::Rect(0, 0, 5, 1)).setTo(0);     // 5 missing pixels
  EXPECT_DOUBLE_EQ(SilhouetteOverlap(model, silhouette), 1.0 - 15.0 / 50.0);
  EXPECT_DOUBLE_EQ(SilhouetteOverlap(cv::Mat::zeros(10, 10, CV_8U), silhouette), 0.0);
}

}  // namespace
}  // namespace meshcap

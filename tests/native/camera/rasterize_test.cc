#include "camera/rasterize.h"

#include <gtest/gtest.h>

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

#include <gtest/gtest.h>

#include "test_cameras.h"

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core.hpp>

#include "track/visibility.h"

namespace meshcap {
namespace {

// A camera at `centre` looking at the origin (world Z up), 200 x 200.
Camera LookAtOrigin(const Eigen::Vector3d& centre) {
  Camera camera;
  camera.width = camera.height = 200;
  camera.K << 300, 0, 99.5, 0, 300, 99.5, 0, 0, 1;
  testing::LookAt(centre, Eigen::Vector3d::Zero(), &camera);
  return camera;
}

// The exact silhouette of a sphere of radius r at the origin: pixels whose ray passes within r.
cv::Mat SphereMask(const Camera& camera, double r) {
  cv::Mat mask(camera.height, camera.width, CV_8U);
  const Eigen::Vector3d c = camera.Center();
  for (int v = 0; v < mask.rows; ++v)
    for (int u = 0; u < mask.cols; ++u) {
      const Eigen::Vector3d d = camera.RayDirection({double(u), double(v)});
      mask.at<uint8_t>(v, u) = (c - c.dot(d) * d).norm() <= r ? 255 : 0;
    }
  return mask;
}

// Four cameras around a sphere of radius 0.3 m: the hull is the sphere's outer envelope, and
// along each camera's axis its surface is the sphere's.
TEST(HullInFront, APointOnTheVisibleSurfaceIsClearAndOneBehindItIsHidden) {
  std::vector<Camera> cameras;
  std::vector<cv::Mat> masks;
  for (int i = 0; i < 4; ++i) {
    const double angle = i * M_PI / 2;
    cameras.push_back(LookAtOrigin({3 * std::cos(angle), 3 * std::sin(angle), 0.0}));
    masks.push_back(SphereMask(cameras.back(), 0.3));
  }
  const Camera& front = cameras[0];  // at (3, 0, 0)
  const double slack = 0.04, reach = 2.0, step = 0.005;
  // On the sphere, facing the camera: nothing in front.
  EXPECT_FALSE(HullInFront({0.3, 0, 0}, front, cameras, masks, slack, reach, step));
  // 3 cm deep (within the slack): still clear; 10 cm deep, the centre, the far side: hidden.
  EXPECT_FALSE(HullInFront({0.27, 0, 0}, front, cameras, masks, slack, reach, step));
  EXPECT_TRUE(HullInFront({0.2, 0, 0}, front, cameras, masks, slack, reach, step));
  EXPECT_TRUE(HullInFront({0, 0, 0}, front, cameras, masks, slack, reach, step));
  EXPECT_TRUE(HullInFront({-0.3, 0, 0}, front, cameras, masks, slack, reach, step));
  // The far side is visible from the opposite camera, and a side point from the side camera.
  EXPECT_FALSE(HullInFront({-0.3, 0, 0}, cameras[2], cameras, masks, slack, reach, step));
  EXPECT_FALSE(HullInFront({0, 0.3, 0}, cameras[1], cameras, masks, slack, reach, step));
  // A reach shorter than the way to the hull sees nothing.
  EXPECT_FALSE(HullInFront({-0.3, 0, 0}, front, cameras, masks, slack, 0.03, step));
  // A camera without a mask does not constrain: with only the two cameras on the x axis, the
  // whole axis is in the hull (within their views).
  std::vector<cv::Mat> axis_only(4);
  axis_only[0] = masks[0];
  axis_only[2] = masks[2];
  EXPECT_TRUE(HullInFront({0.3, 0, 0}, front, cameras, axis_only, slack, reach, step));
  EXPECT_FALSE(HullInFront({0.3, 0, 0}, front, cameras, masks, slack, reach, step));
}

}  // namespace
}  // namespace meshcap

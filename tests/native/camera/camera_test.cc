#include "camera/camera.h"

#include <gtest/gtest.h>

#include <limits>

#include <cmath>

#include <Eigen/Geometry>

namespace meshcap {
namespace {

Camera LookingDownY() {
  // A camera at (0, -3, 1) looking along +Y (world), image y pointing down (-Z world).
  Camera camera;
  camera.name = "cam";
  camera.width = 640;
  camera.height = 480;
  camera.K << 500, 0, 319.5, 0, 510, 239.5, 0, 0, 1;
  camera.R << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  camera.t = -camera.R * Eigen::Vector3d(0, -3, 1);
  return camera;
}

TEST(Camera, CenterIsMinusRTransposeT) {
  const Camera camera = LookingDownY();
  EXPECT_TRUE(camera.Center().isApprox(Eigen::Vector3d(0, -3, 1), 1e-12));
}

TEST(Camera, PointOnTheOpticalAxisProjectsToThePrincipalPoint) {
  const Camera camera = LookingDownY();
  Eigen::Vector2d pixel;
  ASSERT_TRUE(camera.Project({0, 2, 1}, &pixel));
  EXPECT_NEAR(pixel.x(), 319.5, 1e-9);
  EXPECT_NEAR(pixel.y(), 239.5, 1e-9);
  // 1 m up at 5 m distance is 0.2 * fy pixels towards the top of the image.
  ASSERT_TRUE(camera.Project({0, 2, 2}, &pixel));
  EXPECT_NEAR(pixel.y(), 239.5 - 0.2 * 510, 1e-9);
}

TEST(Camera, PointsBehindTheCameraDoNotProject) {
  const Camera camera = LookingDownY();
  Eigen::Vector2d pixel(7, 7);
  EXPECT_FALSE(camera.Project({0, -4, 1}, &pixel));
  EXPECT_EQ(pixel, Eigen::Vector2d(7, 7));
}

TEST(Camera, UndistortInvertsDistort) {
  Camera camera = LookingDownY();
  camera.dist << -0.28, 0.09, 0.001, -0.0005, -0.01;
  for (double x = -0.6; x <= 0.6; x += 0.2) {
    for (double y = -0.45; y <= 0.45; y += 0.15) {
      const Eigen::Vector2d n(x, y);
      EXPECT_LT((camera.Undistort(camera.Distort(n)) - n).norm(), 1e-9) << x << " " << y;
    }
  }
}

TEST(Camera, RayThroughAProjectedPixelPassesThroughThePoint) {
  Camera camera = LookingDownY();
  camera.dist << 0.1, -0.05, 0.002, 0.001, 0.0;
  const Eigen::Vector3d point(0.7, 1.5, 1.9);
  Eigen::Vector2d pixel;
  ASSERT_TRUE(camera.Project(point, &pixel));
  const Eigen::Vector3d direction = camera.RayDirection(pixel);
  const Eigen::Vector3d to_point = point - camera.Center();
  EXPECT_NEAR(direction.norm(), 1.0, 1e-12);
  EXPECT_LT((to_point - to_point.dot(direction) * direction).norm(), 1e-8);
}

// Scaled: a point lands where its pixel's area lands in the resized image, x' = (x + 0.5) s - 0.5
// (the top-left pixel's corner stays at -0.5), with the distortion kept.
TEST(Camera, ScaledMapsPixelAreasAndKeepsTheDistortion) {
  Camera camera = LookingDownY();
  camera.dist << 0.1, -0.05, 0.002, 0.001, 0.0;
  const Eigen::Vector3d point(0.7, 1.5, 1.9);
  Eigen::Vector2d pixel, scaled_pixel;
  ASSERT_TRUE(camera.Project(point, &pixel));
  for (double scale : {1.0 / 3, 2.5}) {
    const Camera scaled = camera.Scaled(scale, 7, 9);
    EXPECT_EQ(scaled.width, 7);
    EXPECT_EQ(scaled.height, 9);
    ASSERT_TRUE(scaled.Project(point, &scaled_pixel));
    EXPECT_NEAR(scaled_pixel.x(), (pixel.x() + 0.5) * scale - 0.5, 1e-9);
    EXPECT_NEAR(scaled_pixel.y(), (pixel.y() + 0.5) * scale - 0.5, 1e-9);
  }
}

// A sphere of 0.1 m, 2 m away: on the axis its image reaches f tan(asin(r / d)) from the
// centre's image (25.53 px at f = 510), the bound is that with 5 % margin; off the axis (up to
// 50 degrees, where the image stretches by about 1 / cos^2) every point of its outline projects
// within the bound of its centre's image, and the bound is within 10 % of the farthest.
TEST(Camera, SphereImageRadiusBoundsTheImageOfASphere) {
  const Camera camera = LookingDownY();
  const double radius = 0.1;
  EXPECT_NEAR(camera.SphereImageRadius({0, 0, 2}, radius),
              510 * 1.05 * std::tan(std::asin(radius / 2.0)), 1e-9);
  for (const double degrees : {0.0, 20.0, 35.0, 50.0}) {
    const double theta = degrees * M_PI / 180;
    const Eigen::Vector3d centre_in_camera(2 * std::sin(theta), 0, 2 * std::cos(theta));
    const Eigen::Vector3d centre = camera.R.transpose() * (centre_in_camera - camera.t);
    Eigen::Vector2d middle;
    ASSERT_TRUE(camera.Project(centre, &middle));
    double farthest = 0;
    for (int i = 0; i < 200; ++i)
      for (int j = 0; j <= 100; ++j) {
        const double a = 2 * M_PI * i / 200, b = M_PI * j / 100;
        const Eigen::Vector3d p =
            centre + radius * Eigen::Vector3d(std::sin(b) * std::cos(a), std::sin(b) * std::sin(a),
                                              std::cos(b));
        Eigen::Vector2d pixel;
        ASSERT_TRUE(camera.Project(p, &pixel));
        farthest = std::max(farthest, (pixel - middle).norm());
      }
    const double bound = camera.SphereImageRadius(centre_in_camera, radius);
    EXPECT_GE(bound, farthest) << degrees << " degrees";
    EXPECT_LT(bound, 1.1 * farthest) << degrees << " degrees";
    if (degrees == 50.0) EXPECT_GT(farthest, 1.9 * 510 * radius / 2);  // stretched off the axis
  }
  EXPECT_EQ(camera.SphereImageRadius({2, 0, 0.05}, radius),
            std::numeric_limits<double>::infinity());
}

TEST(Camera, ClampToImageGivesTheNearestPixelAndTheDistanceOff) {
  const Camera camera = LookingDownY();  // 640 x 480
  const Camera::ClampedPixel inside = camera.ClampToImage({12.4, 300.6});
  EXPECT_EQ(inside.x, 12);
  EXPECT_EQ(inside.y, 301);
  EXPECT_EQ(inside.off_image, 0.0);
  const Camera::ClampedPixel left = camera.ClampToImage({-3.0, 4.2});
  EXPECT_EQ(left.x, 0);
  EXPECT_EQ(left.y, 4);
  EXPECT_DOUBLE_EQ(left.off_image, 3.0);
  const Camera::ClampedPixel corner = camera.ClampToImage({645.0, 490.0});  // past (639, 479)
  EXPECT_EQ(corner.x, 639);
  EXPECT_EQ(corner.y, 479);
  EXPECT_DOUBLE_EQ(corner.off_image, std::hypot(6.0, 11.0));
}

}  // namespace
}  // namespace meshcap

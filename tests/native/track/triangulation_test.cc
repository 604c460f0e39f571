#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "track/triangulation.h"

namespace meshcap {
namespace {

TEST(IntersectRays, TwoSkewRaysGiveTheMidpointAndOneOverTheirDistance) {
  // Ray 1: the x axis. Ray 2: parallel to y through (2, -3, 0.02). Closest points (2, 0, 0) and
  // (2, 0, 0.02): distance 0.02 m, pseudo-intersection (2, 0, 0.01), cv = 50 1/m.
  const RayIntersection x = IntersectRays({{0, 0, 0}, {2, -3, 0.02}}, {{1, 0, 0}, {0, 2, 0}});
  ASSERT_TRUE(x.valid);
  EXPECT_NEAR(x.point.x(), 2.0, 1e-12);
  EXPECT_NEAR(x.point.y(), 0.0, 1e-12);
  EXPECT_NEAR(x.point.z(), 0.01, 1e-12);
  EXPECT_NEAR(x.ray_distance, 0.02, 1e-14);
  EXPECT_DOUBLE_EQ(x.confidence, 1.0 / x.ray_distance);
  EXPECT_NEAR(x.confidence, 50.0, 1e-9);
}

TEST(IntersectRays, TheTwoRayDistanceIsTheCommonPerpendicular) {
  // Oblique rays: the pseudo-intersection is equidistant from both, at half the distance.
  const Eigen::Vector3d o1(0.3, -1, 2), d1 = Eigen::Vector3d(1, 2, -0.5).normalized();
  const Eigen::Vector3d o2(-1, 0.5, 0), d2 = Eigen::Vector3d(0.2, -1, 1.5).normalized();
  const RayIntersection x = IntersectRays({o1, o2}, {d1, d2});
  const Eigen::Vector3d n = d1.cross(d2).normalized();
  const double expected = std::abs((o2 - o1).dot(n));
  EXPECT_NEAR(x.ray_distance, expected, 1e-12);
  auto distance_to = [&](const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
    const Eigen::Vector3d v = x.point - o;
    return (v - v.dot(d) * d).norm();
  };
  EXPECT_NEAR(distance_to(o1, d1), expected / 2, 1e-12);
  EXPECT_NEAR(distance_to(o2, d2), expected / 2, 1e-12);
  EXPECT_DOUBLE_EQ(x.confidence, 1.0 / expected);
}

TEST(IntersectRays, RaysThroughOnePointFindItAndCapTheConfidence) {
  const Eigen::Vector3d target(0.1, 0.2, 1.0);
  std::vector<Eigen::Vector3d> origins = {{3, 0, 1}, {0, 3, 1.5}, {-3, 0.2, 2}, {0.5, -3, 0.8}};
  std::vector<Eigen::Vector3d> directions;
  for (const auto& o : origins) directions.push_back(target - o);  // not normalised on purpose
  const RayIntersection x = IntersectRays(origins, directions);
  ASSERT_TRUE(x.valid);
  EXPECT_LT((x.point - target).norm(), 1e-12);
  EXPECT_EQ(x.confidence, kMaxConfidence);
}

TEST(IntersectRays, ParallelRaysAndPointsBehindACameraAreInvalid) {
  EXPECT_FALSE(IntersectRays({{0, 0, 0}, {0, 1, 0}}, {{1, 0, 0}, {1, 0, 0}}).valid);
  // The lines meet at (0, 0, 0), behind the second origin along its direction.
  EXPECT_FALSE(IntersectRays({{-1, 0, 0}, {0, -1, 0}}, {{1, 0, 0}, {0, -1, 0}}).valid);
  EXPECT_FALSE(IntersectRays({{0, 0, 0}}, {{1, 0, 0}}).valid);
}

TEST(IntersectPixels, RecoversAPointSeenByTwoDistortedCameras) {
  Camera a, b;
  a.K << 900, 0, 320, 0, 880, 250, 0, 0, 1;
  a.dist << -0.25, 0.08, 0.002, -0.001, 0.01;
  b = a;
  a.t = Eigen::Vector3d(0, 0, 3);
  const double angle = 0.8;
  b.R << std::cos(angle), 0, -std::sin(angle), 0, 1, 0, std::sin(angle), 0, std::cos(angle);
  b.t = Eigen::Vector3d(0.1, 0, 3.2);
  const Eigen::Vector3d X(0.4, -0.3, 0.2);
  Eigen::Vector2d pa, pb;
  ASSERT_TRUE(a.Project(X, &pa));
  ASSERT_TRUE(b.Project(X, &pb));
  const RayIntersection x = IntersectPixels(a, pa, b, pb);
  ASSERT_TRUE(x.valid);
  EXPECT_LT((x.point - X).norm(), 1e-7);
  // One pixel off in camera b: the rays miss by a few millimetres, cv drops accordingly.
  const RayIntersection off = IntersectPixels(a, pa, b, pb + Eigen::Vector2d(0, 1));
  EXPECT_GT(off.ray_distance, 1e-3);
  EXPECT_LT(off.ray_distance, 1e-2);
  EXPECT_DOUBLE_EQ(off.confidence, 1.0 / off.ray_distance);
}

}  // namespace
}  // namespace meshcap

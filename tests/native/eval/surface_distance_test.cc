#include "eval/surface_distance.h"

#include <gtest/gtest.h>

#include <random>

namespace meshcap {
namespace {

TEST(ClosestPointOnTriangle, CoversFaceEdgeAndVertexRegions) {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  EXPECT_TRUE(ClosestPointOnTriangle({0.2, 0.2, 3}, a, b, c).isApprox(Eigen::Vector3d(0.2, 0.2, 0)));
  EXPECT_TRUE(ClosestPointOnTriangle({0.5, -2, 1}, a, b, c).isApprox(Eigen::Vector3d(0.5, 0, 0)));
  EXPECT_TRUE(ClosestPointOnTriangle({2, 2, 0}, a, b, c).isApprox(Eigen::Vector3d(0.5, 0.5, 0)));
  EXPECT_TRUE(ClosestPointOnTriangle({-1, -1, -1}, a, b, c).isApprox(a));
  EXPECT_TRUE(ClosestPointOnTriangle({3, -0.5, 0}, a, b, c).isApprox(b));
}

// A brute-force reference on a random triangle soup checks the grid's early exit.
TEST(SurfaceDistance, MatchesBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::MatrixXd V(300, 3);
  for (int i = 0; i < V.rows(); ++i) V.row(i) << u(rng), u(rng), 0.3 * u(rng);
  Eigen::MatrixXi F(100, 3);
  for (int f = 0; f < F.rows(); ++f) F.row(f) << 3 * f, 3 * f + 1, 3 * f + 2;
  const SurfaceDistance distance(V, F, 0.1);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p(2 * u(rng), 2 * u(rng), 2 * u(rng));
    double brute = 1e300;
    for (int f = 0; f < F.rows(); ++f)
      brute = std::min(brute, (ClosestPointOnTriangle(p, V.row(F(f, 0)), V.row(F(f, 1)),
                                                      V.row(F(f, 2))) - p).norm());
    EXPECT_NEAR(distance(p), brute, 1e-12) << i;
  }
}

}  // namespace
}  // namespace meshcap

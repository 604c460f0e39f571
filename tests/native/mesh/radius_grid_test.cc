// The radius grid's nearest-neighbour search against brute force, for cells of the radius and
// smaller ones searched ring by ring.
#include "mesh/radius_grid.h"

#include <gtest/gtest.h>

#include <random>

namespace meshcap {
namespace {

// Nearest point strictly within `radius` (ties to the lower index), or -1.
int BruteForce(const Eigen::MatrixXd& points, const Eigen::Vector3d& p, double radius,
               double* d2) {
  int best = -1;
  *d2 = radius * radius;
  for (int i = 0; i < points.rows(); ++i) {
    const double d = (points.row(i).transpose() - p).squaredNorm();
    if (d < *d2) *d2 = d, best = i;
  }
  return best;
}

TEST(RadiusGrid, FindsTheBruteForceNearestPointForEveryCellSize) {
  std::mt19937 random(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Eigen::MatrixXd points(3000, 3);
  for (int i = 0; i < points.rows(); ++i)  // a thin shell, like a hull's surface
    points.row(i) = Eigen::Vector3d(uniform(random), uniform(random), uniform(random))
                        .normalized()
                        .transpose() *
                    (0.8 + 0.01 * uniform(random));
  const double radius = 0.15;
  for (const double cell : {0.0, radius / 3, radius / 8, 0.4}) {  // 0.4 > radius: clamped
    const RadiusGrid grid(points, radius, cell);
    int found = 0, missing = 0;
    for (int q = 0; q < 2000; ++q) {
      const Eigen::Vector3d p(uniform(random), uniform(random), uniform(random));
      double expected2 = 0, d2 = 0;
      const int expected = BruteForce(points, p, radius, &expected2);
      const int nearest = grid.Nearest(p, &d2);
      ASSERT_EQ(nearest, expected) << "cell " << cell << " query " << p.transpose();
      if (expected >= 0) EXPECT_EQ(d2, expected2);
      (expected >= 0 ? found : missing)++;
    }
    EXPECT_GT(found, 200);  // both outcomes are exercised
    EXPECT_GT(missing, 200);
  }
}

TEST(RadiusGrid, TiesGoToTheLowerIndex) {
  Eigen::MatrixXd points(4, 3);
  points << 0.5, 0, 0,  //
      0, 0.5, 0,        // the same distance from the origin as row 0
      0.5, 0, 0,        // a duplicate of row 0
      2, 2, 2;
  for (const double cell : {0.0, 0.1}) {
    const RadiusGrid grid(points, 1.0, cell);
    double d2 = 0;
    EXPECT_EQ(grid.Nearest(Eigen::Vector3d::Zero(), &d2), 0);
    EXPECT_DOUBLE_EQ(d2, 0.25);
    EXPECT_EQ(grid.Nearest(Eigen::Vector3d(0.5, 0, 0.01), &d2), 0);
    EXPECT_EQ(grid.Nearest(Eigen::Vector3d(-3, 0, 0), &d2), -1);
  }
}

}  // namespace
}  // namespace meshcap

// Decimation keeps a subset of the vertices where they were, the kept ones among them, and a
// closed mesh closed.
#include "mesh/decimate.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <stdexcept>
#include <utility>

#include <Eigen/Geometry>

#include "mesh/primitives.h"

namespace meshcap {
namespace {

TEST(Decimate, KeepsASubsetOfTheVerticesAndTheSphereClosed) {
  const TriangleMesh sphere = MakeIcosphere(0.5, 4);  // 2,562 vertices
  const std::vector<int> keep = {0, 100, 2000, 2561};
  const Decimation d = Decimate(sphere.V, sphere.F, 400, 0, keep);
  const int n = static_cast<int>(d.vertices.size());
  EXPECT_LE(n, 400);
  EXPECT_GE(n, 390);
  EXPECT_TRUE(std::is_sorted(d.vertices.begin(), d.vertices.end()));
  EXPECT_EQ(std::adjacent_find(d.vertices.begin(), d.vertices.end()), d.vertices.end());
  for (int k : keep)
    EXPECT_TRUE(std::binary_search(d.vertices.begin(), d.vertices.end(), k)) << k;
  // Closed genus 0: every edge in two faces, F = 2V - 4.
  EXPECT_EQ(d.F.rows(), 2 * n - 4);
  std::map<std::pair<int, int>, int> edges;
  for (Eigen::Index f = 0; f < d.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int a = d.F(f, c), b = d.F(f, (c + 1) % 3);
      ASSERT_GE(std::min(a, b), 0);
      ASSERT_LT(std::max(a, b), n);
      edges[{std::min(a, b), std::max(a, b)}]++;
    }
  for (const auto& [edge, count] : edges) EXPECT_EQ(count, 2);
  // Outward normals kept: every face of the coarse sphere faces away from the centre.
  for (Eigen::Index f = 0; f < d.F.rows(); ++f) {
    const Eigen::Vector3d a = sphere.V.row(d.vertices[d.F(f, 0)]),
                          b = sphere.V.row(d.vertices[d.F(f, 1)]),
                          c = sphere.V.row(d.vertices[d.F(f, 2)]);
    EXPECT_GT((b - a).cross(c - a).dot(a + b + c), 0) << "face " << f;
  }
  // A face count as the target, as the benchmarks ask.
  EXPECT_LE(Decimate(sphere.V, sphere.F, 0, 1000).F.rows(), 1000);
  EXPECT_THROW(Decimate(sphere.V, sphere.F, 0, 0), std::invalid_argument);
  EXPECT_THROW(Decimate(sphere.V, sphere.F, 100, 0, {2562}), std::invalid_argument);
}

// A fin (a third face on an edge, which a manifold cannot hold) and a second component: the fin
// is left out with its apex kept, the second component is decimated too and keeps vertices.
TEST(Decimate, LeavesOutAFinAndDecimatesEveryComponent) {
  const TriangleMesh a = MakeIcosphere(0.5, 3), b = MakeIcosphere(0.2, 3);  // 642 each
  const int n = static_cast<int>(a.V.rows());
  Eigen::MatrixXd V(2 * n + 1, 3);
  V << a.V, b.V.rowwise() + Eigen::RowVector3d(2, 0, 0), Eigen::RowVector3d(0, 0, 2);
  Eigen::MatrixXi F(a.F.rows() + b.F.rows() + 1, 3);
  F << a.F, b.F.array() + n, Eigen::RowVector3i(a.F(0, 0), a.F(0, 1), 2 * n);
  const Decimation d = Decimate(V, F, 300, 0);
  EXPECT_LE(d.vertices.size(), 300u);
  EXPECT_EQ(d.vertices.back(), 2 * n);  // the fin's apex, in no face it could keep
  int first = 0, second = 0;
  for (int v : d.vertices) {
    if (v < n) ++first;
    else if (v < 2 * n) ++second;
  }
  EXPECT_GT(first, 50);
  EXPECT_GT(second, 50);
  for (Eigen::Index f = 0; f < d.F.rows(); ++f)  // no face mixes the components
    EXPECT_EQ(d.vertices[d.F(f, 0)] < n, d.vertices[d.F(f, 1)] < n) << f;
}

}  // namespace
}  // namespace meshcap

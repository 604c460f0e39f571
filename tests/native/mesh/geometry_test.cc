#include "mesh/geometry.h"

#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/Dense>

#include "mesh/primitives.h"
#include "mesh/triangle_mesh.h"

namespace meshcap {
namespace {

// Two triangles sharing edge 1-2: a unit right triangle (0,1,2) and an equilateral-ish mirror.
void TwoTriangles(Eigen::MatrixXd* V, Eigen::MatrixXi* F) {
  V->resize(4, 3);
  *V << 0, 0, 0,  //
      1, 0, 0,    //
      0, 1, 0,    //
      1, 1, 0;
  F->resize(2, 3);
  *F << 0, 1, 2,  //
      1, 3, 2;
}

TEST(CotangentLaplacian, MatchesHandComputedEntriesOnTwoTriangles) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  TwoTriangles(&V, &F);
  const Eigen::MatrixXd L = Eigen::MatrixXd(CotangentLaplacian(V, F));
  // Unit square split along 1-2: right angles at 0 and 3 (cot 0), 45 degrees elsewhere (cot 1).
  // Edge 0-1 is opposite vertex 2 (45 deg) in one triangle: w = 1/2. Edge 1-2 is opposite the
  // right angles: w = 0. Edge 0-3 does not exist.
  Eigen::Matrix4d expected;
  expected << 1.0, -0.5, -0.5, 0.0,  //
      -0.5, 1.0, 0.0, -0.5,          //
      -0.5, 0.0, 1.0, -0.5,          //
      0.0, -0.5, -0.5, 1.0;
  EXPECT_LT((L - expected).cwiseAbs().maxCoeff(), 1e-15) << L;
}

TEST(CotangentLaplacian, MatchesHandComputedEntriesOnRegularTetrahedron) {
  Eigen::MatrixXd V(4, 3);
  V << 1, 1, 1, 1, -1, -1, -1, 1, -1, -1, -1, 1;
  Eigen::MatrixXi F(4, 3);
  F << 0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2;
  const Eigen::MatrixXd L = Eigen::MatrixXd(CotangentLaplacian(V, F));
  // Every edge is opposite two 60-degree angles: w = (cot 60 + cot 60) / 2 = 1 / sqrt(3).
  const double w = 1.0 / std::sqrt(3.0);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(L(i, j), i == j ? 3 * w : -w, 1e-15);
}

TEST(CotangentLaplacian, IsSymmetricWithConstantsInTheNullSpace) {
  const TriangleMesh sphere = MakeIcosphere(0.7, 3);
  const Eigen::SparseMatrix<double> L = CotangentLaplacian(sphere.V, sphere.F);
  const Eigen::SparseMatrix<double> Lt = L.transpose();
  EXPECT_LT((Eigen::MatrixXd(L) - Eigen::MatrixXd(Lt)).cwiseAbs().maxCoeff(), 1e-14);
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(L.rows());
  EXPECT_LT((L * ones).cwiseAbs().maxCoeff(), 1e-12);
  // Positive semi-definite: the Dirichlet energy of a random field is >= 0.
  const Eigen::VectorXd x = Eigen::VectorXd::Random(L.rows());
  EXPECT_GT(x.dot(L * x), 0.0);
}

TEST(CotangentLaplacian, StaysFiniteAndSemiDefiniteOnDegenerateTriangles) {
  Eigen::MatrixXd V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0, 1, 1e-12, 0;  // (0,1,2) collinear, (1,4,..) sliver
  Eigen::MatrixXi F(4, 3);
  F << 0, 1, 2, 0, 1, 3, 1, 4, 3, 2, 2, 3;  // the last repeats an index
  const Eigen::SparseMatrix<double> L = CotangentLaplacian(V, F);
  const Eigen::MatrixXd dense(L);
  ASSERT_TRUE(dense.allFinite());
  EXPECT_LT(dense.cwiseAbs().maxCoeff(), 1e5);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(dense);
  EXPECT_GT(eig.eigenvalues().minCoeff(), -1e-9 * eig.eigenvalues().maxCoeff());
}

TEST(MassMatrix, SumsToTheSurfaceArea) {
  const TriangleMesh cube = MakeCube(2.0);
  EXPECT_NEAR(Eigen::MatrixXd(MassMatrix(cube.V, cube.F)).sum(), 24.0, 1e-12);
}

TEST(SignedVolume, IsOneForAUnitCube) {
  const TriangleMesh cube = MakeCube(1.0);
  EXPECT_NEAR(SignedVolume(cube.V, cube.F), 1.0, 1e-15);
  // Flipped faces give the negative volume; translation does not matter for a closed mesh.
  Eigen::MatrixXi flipped = cube.F;
  flipped.col(1).swap(flipped.col(2));
  EXPECT_NEAR(SignedVolume(cube.V, flipped), -1.0, 1e-15);
  Eigen::MatrixXd moved = cube.V.rowwise() + Eigen::RowVector3d(3, -2, 5);
  EXPECT_NEAR(SignedVolume(moved, cube.F), 1.0, 1e-12);
}

TEST(SignedVolume, ApproachesTheBallVolumeOnAnIcosphere) {
  const double r = 0.9;
  const double ball = 4.0 / 3.0 * M_PI * r * r * r;
  // The inscribed polyhedron is smaller; the gap shrinks ~4x per level (O(h^2)).
  const double v4 = SignedVolume(MakeIcosphere(r, 4).V, MakeIcosphere(r, 4).F);
  const double v5 = SignedVolume(MakeIcosphere(r, 5).V, MakeIcosphere(r, 5).F);
  EXPECT_LT(v4, ball);
  EXPECT_NEAR(v4 / ball, 1.0, 4e-3);
  EXPECT_NEAR(v5 / ball, 1.0, 1e-3);
  EXPECT_NEAR((ball - v4) / (ball - v5), 4.0, 0.2);
}

TEST(TriangleQuality, IsZeroForEquilateralAndHandValueForRightTriangle) {
  Eigen::MatrixXd V(6, 3);
  V << 0, 0, 0, 2, 0, 0, 1, std::sqrt(3.0), 0,  // equilateral, side 2
      0, 0, 1, 1, 0, 1, 0, 1, 1;                // isosceles right triangle, legs 1
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 3, 4, 5;
  const Eigen::VectorXd q = TriangleQuality(V, F);
  EXPECT_NEAR(q[0], 0.0, 1e-15);
  // (1 + 1 + 2) / (4 sqrt(3) * 1/2) - 1 = 2/sqrt(3) - 1.
  EXPECT_NEAR(q[1], 2.0 / std::sqrt(3.0) - 1.0, 1e-15);
  EXPECT_NEAR(MeanTriangleQuality(V, F), (2.0 / std::sqrt(3.0) - 1.0) / 2.0, 1e-15);
}

TEST(TriangleQuality, EqualsTheFrobeniusConditionNumberOfTheJacobian) {
  // J maps the unit equilateral triangle (edges w1, w2) to the triangle (edges e1, e2).
  Eigen::MatrixXd V(3, 3);
  V << 0.1, 0.2, 0, 1.3, 0.1, 0, 0.4, 0.9, 0;
  const Eigen::MatrixXi F = (Eigen::MatrixXi(1, 3) << 0, 1, 2).finished();
  Eigen::Matrix2d W, E;
  W << 1, 0.5, 0, std::sqrt(3.0) / 2;
  E << V(1, 0) - V(0, 0), V(2, 0) - V(0, 0), V(1, 1) - V(0, 1), V(2, 1) - V(0, 1);
  const Eigen::Matrix2d J = E * W.inverse();
  const double kappa = J.norm() * J.inverse().norm() / 2.0;
  EXPECT_NEAR(TriangleQuality(V, F)[0], kappa - 1.0, 1e-13);
}

TEST(TriangleQuality, ASliverCountedDegenerateIsSkippedLikeAZeroAreaOne) {
  // Apex 1e-6 above the base: area 5e-7 against a sum of squared edges of 1.5, a ratio of
  // 3.3e-7, below kDegenerateAreaRatio; its kappa - 1 would be about 4.3e5.
  Eigen::MatrixXd V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 0.5, 1e-6, 0, 0, 1, 0, 0.5, 0.5, 0;
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 0, 1, 3;
  ASSERT_TRUE(IsDegenerateTriangle(V, F, 0));
  EXPECT_TRUE(std::isinf(TriangleQuality(V, F)[0]));
  EXPECT_NEAR(MeanTriangleQuality(V, F), 2.0 / std::sqrt(3.0) - 1.0, 1e-15);
  // A thin triangle that is not degenerate keeps its (large, finite) value.
  V.row(2) << 0.5, 1e-3, 0;
  ASSERT_FALSE(IsDegenerateTriangle(V, F, 0));
  EXPECT_NEAR(TriangleQuality(V, F)[0], 1.500002 / (4 * std::sqrt(3.0) * 5e-4) - 1.0, 1e-9);
}

TEST(TriangleQuality, AFrameThatCollapsesATriangleScoresItAtTheCap) {
  Eigen::MatrixXd scan(4, 3);
  scan << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0.5, 0.5, 1;
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 0, 1, 3;
  Eigen::MatrixXd frame = scan;
  frame.row(2) << 0.5, 0, 0;  // the first triangle collapses onto its base
  const double second = TriangleQuality(frame, F)[1];
  ASSERT_TRUE(std::isfinite(second));
  EXPECT_NEAR(DegenerateTriangleQuality(), 1.0 / (4 * std::sqrt(3.0) * kDegenerateAreaRatio) - 1,
              1e-9);
  EXPECT_NEAR(MeanTriangleQuality(frame, F, scan), 0.5 * (DegenerateTriangleQuality() + second),
              1e-9);
  EXPECT_NEAR(MeanTriangleQuality(frame, F), second, 1e-12);  // alone, it would vanish
  // Degenerate in the scan: left out of the frame's mean too.
  EXPECT_NEAR(MeanTriangleQuality(scan, F, frame), TriangleQuality(scan, F)[1], 1e-12);
}

TEST(TriangleQuality, IsInfiniteForZeroAreaAndTheMeanSkipsIt) {
  Eigen::MatrixXd V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0;
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 0, 1, 3;
  EXPECT_TRUE(std::isinf(TriangleQuality(V, F)[0]));
  EXPECT_NEAR(MeanTriangleQuality(V, F), 2.0 / std::sqrt(3.0) - 1.0, 1e-15);
}

TEST(AnalyzeMesh, CountsDegenerateNonManifoldIsolatedAndComponents) {
  // Component A: three triangles sharing edge 0-1 (non-manifold) plus a degenerate one.
  // Component B: one triangle far away. Vertex 9 is used by nothing.
  Eigen::MatrixXd V(10, 3);
  V << 0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1,  // 0..4
      2, 0, 0,                                              // 5: collinear with 0, 1
      10, 0, 0, 11, 0, 0, 10, 1, 0,                         // 6..8
      5, 5, 5;                                              // 9 isolated
  Eigen::MatrixXi F(5, 3);
  F << 0, 1, 2, 1, 0, 3, 0, 1, 4,  // edge 0-1 used 3 times
      0, 1, 5,                    // zero area: edge 0-1 used 4 times
      6, 7, 8;
  const MeshReport report = AnalyzeMesh(V, F);
  EXPECT_EQ(report.vertices, 10);
  EXPECT_EQ(report.triangles, 5);
  EXPECT_EQ(report.degenerate_triangles, 1);
  EXPECT_EQ(report.non_manifold_edges, 1);
  EXPECT_EQ(report.isolated_vertices, 1);
  EXPECT_EQ(report.components, 2);
  EXPECT_FALSE(report.closed());
  EXPECT_TRUE(AnalyzeMesh(MakeCube().V, MakeCube().F).closed());
  // The Laplacian of such a mesh is finite.
  EXPECT_TRUE(Eigen::MatrixXd(CotangentLaplacian(V, F)).allFinite());
  EXPECT_TRUE(std::isfinite(MeanTriangleQuality(V, F)));
  EXPECT_TRUE(std::isfinite(SignedVolume(V, F)));
}

TEST(AnalyzeMesh, RejectsIndicesOutOfRange) {
  Eigen::MatrixXd V = Eigen::MatrixXd::Zero(3, 3);
  Eigen::MatrixXi F(1, 3);
  F << 0, 1, 3;
  EXPECT_THROW(AnalyzeMesh(V, F), std::invalid_argument);
}

TEST(EdgeGraphDistances, FollowTheMeshEdges) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  TwoTriangles(&V, &F);
  const Eigen::MatrixXd D = EdgeGraphDistances(V, F, {0}, {0, 1, 3});
  EXPECT_DOUBLE_EQ(D(0, 0), 0.0);
  EXPECT_DOUBLE_EQ(D(0, 1), 1.0);
  EXPECT_DOUBLE_EQ(D(0, 2), 2.0);  // no 0-3 edge: around via 1 or 2
}

TEST(MidpointSubdivide, QuadruplesTrianglesAndKeepsTheOriginalVertices) {
  const TriangleMesh cube = MakeCube();
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  MidpointSubdivide(cube.V, cube.F, &V, &F);
  EXPECT_EQ(F.rows(), 48);
  EXPECT_EQ(V.rows(), 8 + 18);  // one midpoint per edge (12 cube edges + 6 face diagonals)
  EXPECT_EQ(V.topRows(8), cube.V);
  EXPECT_NEAR(SignedVolume(V, F), 1.0, 1e-15);
  EXPECT_TRUE(AnalyzeMesh(V, F).closed());
}

}  // namespace
}  // namespace meshcap

#include "deform/point_rotations.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "deform/harmonic_interpolation.h"
#include "mesh/geometry.h"
#include "mesh/primitives.h"
#include "util/error.h"

namespace meshcap {
namespace {

TEST(MinimumSpanningTree, FindsTheCheapestTreeAndAForestWhenDisconnected) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd W(5, 5);
  W << kInf, 1, 4, 9, kInf,  //
      1, kInf, 2, 5, kInf,   //
      4, 2, kInf, 3, kInf,   //
      9, 5, 3, kInf, kInf,   //
      kInf, kInf, kInf, kInf, kInf;
  const auto tree = MinimumSpanningTree(W);
  ASSERT_EQ(tree.size(), 3u);  // node 4 is its own tree
  double total = 0;
  for (const auto& [a, b] : tree) total += W(a, b);
  EXPECT_DOUBLE_EQ(total, 6.0);  // 0-1, 1-2, 2-3
}

TEST(BestRotation, RecoversARotationFromTwoOrMoreEdges) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, -2, 0.5).normalized()));
  Eigen::Matrix3Xd from(3, 2);
  from << 0.1, -0.2, 0.3, 0.05, -0.1, 0.2;
  const Eigen::Matrix3Xd to = q.toRotationMatrix() * from;
  EXPECT_NEAR(std::abs(BestRotation(from, to).dot(q)), 1.0, 1e-12);
}

TEST(BestRotation, IsTheMinimalRotationForOneEdge) {
  Eigen::Matrix3Xd from(3, 1), to(3, 1);
  from << 1, 0, 0;
  to << 0, 2, 0;
  const Eigen::Quaterniond q = BestRotation(from, to);
  // 90 degrees about +z, nothing about other axes.
  EXPECT_NEAR(q.angularDistance(Eigen::Quaterniond::Identity()), M_PI / 2, 1e-12);
  EXPECT_LT((q * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  EXPECT_TRUE(BestRotation(Eigen::Matrix3Xd(3, 0), Eigen::Matrix3Xd(3, 0))
                  .isApprox(Eigen::Quaterniond::Identity()));
}

// Two edges along a limb (x), one of them 2 cm off the line: planarity about 0.1.
Eigen::Matrix3Xd LimbEdges() {
  Eigen::Matrix3Xd from(3, 2);
  from << 0.20, -0.25, 0.0, 0.02, 0.0, 0.0;
  return from;
}

TEST(DampedTwistRotation, KeepsTheSwingAndDropsTheTwistOfNearlyCollinearEdges) {
  const Eigen::Matrix3Xd from = LimbEdges();
  const Eigen::Quaterniond swing(Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitZ()));
  const Eigen::Quaterniond twist(Eigen::AngleAxisd(2.5, Eigen::Vector3d::UnitX()));
  const Eigen::Matrix3Xd to = (swing * twist).toRotationMatrix() * from;
  // Kabsch sees the whole 2.5 rad twist; below the floor only the swing is left.
  EXPECT_NEAR(std::abs(BestRotation(from, to).dot(swing * twist)), 1.0, 1e-9);
  const Eigen::Quaterniond damped = DampedTwistRotation(from, to, 0.3);
  // The edges' own 3 degrees off the limb axis are all that is left of the twist.
  EXPECT_LT(damped.angularDistance(swing), 0.1);
  // Floor 0 is Kabsch itself.
  EXPECT_NEAR(std::abs(DampedTwistRotation(from, to, 0.0).dot(BestRotation(from, to))), 1.0, 1e-12);
}

TEST(DampedTwistRotation, IsKabschForPlanarEdgesAndBlendsBetween) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, -2, 0.5).normalized()));
  Eigen::Matrix3Xd square(3, 2);  // planarity 1
  square << 0.1, 0.0, 0.0, 0.1, 0.0, 0.0;
  EXPECT_NEAR(std::abs(DampedTwistRotation(square, q.toRotationMatrix() * square, 0.3).dot(q)),
              1.0, 1e-12);
  // Planarity 0.5 with floor 0.3: 2/7 of the twist about the limb.
  Eigen::Matrix3Xd from(3, 2);
  from << 0.2, 0.0, 0.0, 0.1, 0.0, 0.0;
  const Eigen::Quaterniond twist(Eigen::AngleAxisd(1.4, Eigen::Vector3d::UnitX()));
  const Eigen::Quaterniond damped =
      DampedTwistRotation(from, twist.toRotationMatrix() * from, 0.3);
  EXPECT_NEAR(damped.angularDistance(Eigen::Quaterniond::Identity()), 1.4 * 2.0 / 7.0, 1e-9);
  EXPECT_LT((damped * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitX()).norm(), 1e-9);
}

TEST(RotationNeighbourhoods, WidenLeavesToTheirNeighboursNeighbours) {
  // A path 0-1-2 bent at 1: the leaf 0 sees only the edge to 1 directly.
  Eigen::MatrixXd P(3, 3);
  P << 0, 0, 0, 1, 0, 0, 1, 1, 0;
  const std::vector<std::pair<int, int>> tree = {{0, 1}, {1, 2}};
  const auto one = RotationNeighbourhoods(tree, P, 1);
  EXPECT_EQ(one[0], (std::vector<int>{1}));
  const auto two = RotationNeighbourhoods(tree, P, 2);
  EXPECT_EQ(two[0], (std::vector<int>{1, 2}));
  EXPECT_EQ(two[1].size(), 2u);  // 1 already spans a plane with its direct edges
}

TEST(HarmonicInterpolator, HitsTheBoundaryValuesAndStaysWithinTheirRange) {
  const TriangleMesh sphere = MakeIcosphere(1.0, 3);
  const Eigen::SparseMatrix<double> L = CotangentLaplacian(sphere.V, sphere.F);
  const std::vector<int> boundary = {0, 3, 11, 50, 200, 400};
  HarmonicInterpolator harmonic;
  harmonic.Precompute(L, boundary);
  Eigen::MatrixXd values(6, 2);
  values << 1, -2, 5, 0.5, -3, 0.25, 2, 1, 0, 4, 4, -1;
  const Eigen::MatrixXd field = harmonic.Interpolate(values);
  for (size_t k = 0; k < boundary.size(); ++k)
    EXPECT_EQ(field.row(boundary[k]), values.row(k));  // exactly
  for (int c = 0; c < 2; ++c) {
    EXPECT_GE(field.col(c).minCoeff(), values.col(c).minCoeff() - 1e-12);
    EXPECT_LE(field.col(c).maxCoeff(), values.col(c).maxCoeff() + 1e-12);
  }
  // Harmonic: L x = 0 away from the boundary; and constants are reproduced.
  Eigen::VectorXd residual = L * field.col(0);
  for (int b : boundary) residual[b] = 0;
  EXPECT_LT(residual.cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((harmonic.basis().rowwise().sum().array() - 1.0).abs().maxCoeff(), 1e-12);
  // A free vertex strictly inside the range (not a copy of a boundary value).
  EXPECT_GT(field(100, 0), values.col(0).minCoeff());
  EXPECT_LT(field(100, 0), values.col(0).maxCoeff());
}

// Without the dense basis (the contour fit's proxy: thousands of boundary vertices) the same
// fields by back-substitution, the boundary rows exact.
TEST(HarmonicInterpolator, BackSubstitutionGivesTheDenseBasisFields) {
  const TriangleMesh sphere = MakeIcosphere(1.0, 3);
  const Eigen::SparseMatrix<double> L = CotangentLaplacian(sphere.V, sphere.F);
  std::vector<int> boundary;
  for (int v = 0; v < sphere.V.rows(); v += 7) boundary.push_back(v);
  HarmonicInterpolator dense, factored;
  dense.Precompute(L, boundary);
  factored.Precompute(L, boundary, /*dense_basis=*/false);
  EXPECT_EQ(factored.basis().size(), 0);
  const Eigen::MatrixXd values = Eigen::MatrixXd::Random(boundary.size(), 3);
  const Eigen::MatrixXd a = dense.Interpolate(values), b = factored.Interpolate(values);
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-10);
  for (size_t k = 0; k < boundary.size(); ++k) EXPECT_EQ(b.row(boundary[k]), values.row(k));
  // Every vertex a boundary one: nothing to solve.
  std::vector<int> all(sphere.V.rows());
  for (int v = 0; v < sphere.V.rows(); ++v) all[v] = v;
  factored.Precompute(L, all, false);
  const Eigen::MatrixXd same = Eigen::MatrixXd::Random(all.size(), 3);
  EXPECT_EQ(factored.Interpolate(same), same);
}

TEST(HarmonicInterpolator, RejectsRepeatedBoundaryAndUnanchoredComponents) {
  const TriangleMesh sphere = MakeIcosphere(1.0, 1);
  const Eigen::SparseMatrix<double> L = CotangentLaplacian(sphere.V, sphere.F);
  HarmonicInterpolator harmonic;
  EXPECT_THROW(harmonic.Precompute(L, {1, 1}), std::invalid_argument);
  // Two copies of the sphere, boundary on one only.
  Eigen::MatrixXd V(2 * sphere.V.rows(), 3);
  V << sphere.V, sphere.V.array() + 3.0;
  Eigen::MatrixXi F(2 * sphere.F.rows(), 3);
  F << sphere.F, sphere.F.array() + int(sphere.V.rows());
  EXPECT_THROW(harmonic.Precompute(CotangentLaplacian(V, F), {0}), Error);
}

}  // namespace
}  // namespace meshcap

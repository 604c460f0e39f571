#include "deform/laplacian_deformer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>

#include "deform/constraint_selection.h"
#include "deform/deform_metrics.h"
#include "mesh/geometry.h"
#include "mesh/primitives.h"

namespace meshcap {
namespace {

// A human-sized body: a closed cylinder 1.7 m tall, 15 cm radius.
TriangleMesh Body() { return MakeCylinder(0.15, 1.7, 24, 34); }

std::vector<int> SpreadTargets(const Eigen::MatrixXd& V, double spacing) {
  const Eigen::VectorXd confidence = Eigen::VectorXd::Ones(V.rows());
  return SelectConstraints(V, confidence, V, {.t_dist = spacing, .seed = 7}).target_vertices;
}

Eigen::MatrixXd Rows(const Eigen::MatrixXd& V, const std::vector<int>& ids) {
  Eigen::MatrixXd out(ids.size(), V.cols());
  for (size_t k = 0; k < ids.size(); ++k) out.row(k) = V.row(ids[k]);
  return out;
}

Eigen::MatrixXd RigidlyMoved(const Eigen::MatrixXd& P, const Eigen::Matrix3d& R,
                             const Eigen::RowVector3d& t) {
  return (P * R.transpose()).rowwise() + t;
}

// Bends the body about the x axis above z = 0.85 (a knee-like non-rigid motion).
Eigen::MatrixXd Bent(const Eigen::MatrixXd& P, double angle) {
  Eigen::MatrixXd out = P;
  for (int i = 0; i < P.rows(); ++i) {
    const double z = P(i, 2);
    if (z <= 0.85) continue;
    const double a = angle * std::min(1.0, (z - 0.85) / 0.2);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
    const Eigen::Vector3d pivot(0, 0, 0.85);
    out.row(i) = (R * (P.row(i).transpose() - pivot) + pivot).transpose();
  }
  return out;
}

TEST(LaplacianDeformer, IdentityMotionReproducesTheScan) {
  const TriangleMesh body = Body();
  const std::vector<int> targets = SpreadTargets(body.V, 0.2);
  ASSERT_GE(targets.size(), 15u);
  LaplacianDeformer deformer;
  deformer.Precompute(body.V, body.F, targets);
  const Eigen::VectorXd confidence = Eigen::VectorXd::Ones(targets.size());
  const Eigen::MatrixXd V = deformer.Solve(Rows(body.V, targets), confidence);
  EXPECT_LT((V - body.V).cwiseAbs().maxCoeff(), 1e-9);
  // Also through the weight update path (unequal confidences).
  const Eigen::VectorXd uneven = Eigen::VectorXd::LinSpaced(targets.size(), 0.2, 3.0);
  const Eigen::MatrixXd V2 = deformer.Solve(Rows(body.V, targets), uneven);
  EXPECT_LT((V2 - body.V).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(LaplacianDeformer, RigidMotionOfThePointsMovesTheWholeMeshRigidly) {
  const TriangleMesh body = Body();
  const std::vector<int> targets = SpreadTargets(body.V, 0.2);
  LaplacianDeformer deformer;
  deformer.Precompute(body.V, body.F, targets);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(40.0 * M_PI / 180.0, Eigen::Vector3d(0.3, -0.5, 0.8).normalized())
          .toRotationMatrix();
  const Eigen::RowVector3d t(0.4, -1.2, 0.25);
  const Eigen::VectorXd confidence = Eigen::VectorXd::LinSpaced(targets.size(), 0.5, 2.0);
  const Eigen::MatrixXd V =
      deformer.Solve(RigidlyMoved(Rows(body.V, targets), R, t), confidence);
  const Eigen::MatrixXd expected = RigidlyMoved(body.V, R, t);
  EXPECT_LT((V - expected).rowwise().norm().maxCoeff(), 1e-3);
  EXPECT_LT((V - expected).rowwise().norm().maxCoeff(), 1e-8);  // in fact exact
  // Every point got the same rotation, and so did every vertex.
  const Eigen::Quaterniond q(R);
  for (int h = 0; h < deformer.target_count(); ++h)
    EXPECT_NEAR(std::abs(deformer.last_point_rotations().row(h).dot(
                    Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()))),
                1.0, 1e-9);
  EXPECT_NEAR(VolumeChange(body.V, V, body.F), 0.0, 1e-9);
}

TEST(LaplacianDeformer, MissingPointsAreIgnored) {
  const TriangleMesh body = Body();
  const std::vector<int> targets = SpreadTargets(body.V, 0.2);
  LaplacianDeformer deformer;
  deformer.Precompute(body.V, body.F, targets);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::RowVector3d t(0.1, 0.2, 0.0);
  Eigen::MatrixXd P = RigidlyMoved(Rows(body.V, targets), R, t);
  Eigen::VectorXd confidence = Eigen::VectorXd::Ones(targets.size());
  P.row(2).setConstant(std::nan(""));  // unknown position
  P.row(5) += Eigen::RowVector3d(1, 1, 1);
  confidence[5] = 0;  // unknown: its (wrong) position must not matter
  const Eigen::MatrixXd V = deformer.Solve(P, confidence);
  EXPECT_LT((V - RigidlyMoved(body.V, R, t)).rowwise().norm().maxCoeff(), 1e-8);
}

TEST(LaplacianDeformer, ConfidenceScalesTheWeightLikeTheConstant) {
  // Confidence k with scale 1 gives weight c k: the same as weight c k with confidence 1, on a
  // non-rigid motion.
  const TriangleMesh body = Body();
  const std::vector<int> targets = SpreadTargets(body.V, 0.2);
  const Eigen::MatrixXd P = Bent(Rows(body.V, targets), 0.8);
  const double k = 3.0;
  LaplacianDeformer updated({.weight = 2.0, .confidence_scale = 1.0});
  updated.Precompute(body.V, body.F, targets);
  LaplacianDeformer fresh({.weight = 2.0 * k, .confidence_scale = 1.0});
  fresh.Precompute(body.V, body.F, targets);
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(targets.size());
  const Eigen::MatrixXd a = updated.Solve(P, k * ones);
  const Eigen::MatrixXd b = fresh.Solve(P, ones);
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-7);
  // And the deformation really is non-rigid and follows the bend.
  EXPECT_GT((a - body.V).cwiseAbs().maxCoeff(), 0.2);
  EXPECT_LT((a - Bent(body.V, 0.8)).rowwise().norm().mean(), 0.02);
}

TEST(LaplacianDeformer, SolveWeightedIsSolveWithItsWeightsAndPinsEditedPoints) {
  // Points 2 cm off their target vertices (reference offsets), bent; then one point moved 5 cm
  // with a large weight and pinned: its target vertex lands on it (no offset added).
  const TriangleMesh body = Body();
  const std::vector<int> targets = SpreadTargets(body.V, 0.2);
  const Eigen::MatrixXd reference =
      Rows(body.V, targets).rowwise() + Eigen::RowVector3d(0.02, 0.0, 0.0);
  LaplacianDeformer deformer;
  deformer.Precompute(body.V, body.F, targets, reference);
  Eigen::MatrixXd P = Bent(reference, 0.6);
  const Eigen::VectorXd confidence = Eigen::VectorXd::LinSpaced(targets.size(), 50.0, 300.0);
  const Eigen::VectorXd weights = deformer.Weights(P, confidence);
  EXPECT_NEAR(weights.mean(), 10.0, 1e-9);  // c times confidence over its mean
  EXPECT_EQ((deformer.Solve(P, confidence) - deformer.SolveWeighted(P, weights)).norm(), 0.0);

  const int edited = static_cast<int>(targets.size()) / 2;
  P.row(edited) += Eigen::RowVector3d(0.0, 0.05, 0.0);
  Eigen::VectorXd edit_weights = weights;
  edit_weights[edited] = 1000.0;
  std::vector<char> pinned(targets.size(), 0);
  pinned[edited] = 1;
  const Eigen::MatrixXd V = deformer.SolveWeighted(P, edit_weights, pinned);
  EXPECT_LT((V.row(targets[edited]) - P.row(edited)).norm(), 1e-3);
  // Unpinned, the vertex keeps its 2 cm offset from the point.
  const Eigen::MatrixXd U = deformer.SolveWeighted(P, edit_weights);
  EXPECT_NEAR((U.row(targets[edited]) - P.row(edited)).norm(), 0.02, 0.005);
  EXPECT_THROW(deformer.SolveWeighted(P, edit_weights, std::vector<char>(2, 0)),
               std::invalid_argument);
}

// Eq. 3 solved directly, against the deformer on `threads` threads.
void ExpectDirectSolveOfEquationThree(int level, int threads) {
  // With no rotation (translation only) d' = d, so v solves (L^T L + A^T A) v = L^T d + A^T A p.
  const TriangleMesh body = MakeIcosphere(0.5, level);
  const std::vector<int> targets = {0, 5, 17, 40, 77, 120};
  Eigen::MatrixXd P = Rows(body.V, targets).rowwise() + Eigen::RowVector3d(0.1, 0, 0);
  P(3, 2) += 0.05;  // one point moves more: a translation-only but non-rigid target set
  const Eigen::VectorXd confidence = (Eigen::VectorXd(6) << 1, 2, 0.5, 1, 3, 1).finished();
  LaplacianDeformer deformer(
      {.weight = 5.0, .confidence_scale = 1.0, .rotation_hops = 1, .threads = threads});
  deformer.Precompute(body.V, body.F, targets);
  ASSERT_EQ(deformer.solve_threads(), threads);
  if (threads == 2 && level >= 4) EXPECT_GT(deformer.parallel_back_substitution(), 0.5);
  const Eigen::MatrixXd V = deformer.Solve(P, confidence);
  // Rotations are not exactly identity here (the points do not move rigidly), so compare with
  // the rotated differential coordinates the deformer used.
  const Eigen::SparseMatrix<double> L = CotangentLaplacian(body.V, body.F);
  Eigen::MatrixXd d = L * body.V;
  for (int i = 0; i < d.rows(); ++i) {
    const Eigen::Vector4d q = deformer.last_rotations().row(i).transpose();
    const Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
    d.row(i) = (quat * Eigen::Vector3d(d.row(i).transpose())).transpose();
  }
  Eigen::SparseMatrix<double> M = L * L;
  Eigen::MatrixXd rhs = L * d;
  for (size_t h = 0; h < targets.size(); ++h) {
    const double w2 = std::pow(5.0 * confidence[h], 2);
    M.coeffRef(targets[h], targets[h]) += w2;
    rhs.row(targets[h]) += w2 * P.row(h);
  }
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(M);
  const Eigen::MatrixXd expected = solver.solve(rhs);
  // The reduced solve stores N^2 S in float: agreement to ~1e-8 m.
  EXPECT_LT((V - expected).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_GT((V - body.V).cwiseAbs().maxCoeff(), 0.05);
}

TEST(LaplacianDeformer, MatchesADirectSolveOfEquationThree) { ExpectDirectSolveOfEquationThree(2, 1); }

TEST(LaplacianDeformer, MatchesADirectSolveOfEquationThreeOnTwoThreads) {
  ExpectDirectSolveOfEquationThree(2, 2);
  ExpectDirectSolveOfEquationThree(4, 2);  // 2,562 vertices: the tree-split back-substitution
  ExpectDirectSolveOfEquationThree(4, 1);
}

TEST(LaplacianDeformer, OneAndTwoThreadsAgreeOnSeveralComponentsAndSolvePositions) {
  // A bent body plus a far sphere without targets (bridged): both paths, same numbers.
  const TriangleMesh body = Body();
  const TriangleMesh sphere = MakeIcosphere(0.2, 3);
  Eigen::MatrixXd V(body.V.rows() + sphere.V.rows(), 3);
  V << body.V, sphere.V.rowwise() + Eigen::RowVector3d(1.0, 0, 0.5);
  Eigen::MatrixXi F(body.F.rows() + sphere.F.rows(), 3);
  F << body.F, sphere.F.array() + int(body.V.rows());
  const std::vector<int> targets = SpreadTargets(body.V, 0.15);
  const Eigen::MatrixXd P = Rows(Bent(body.V, 0.7), targets);
  Eigen::VectorXd confidence(targets.size());
  for (int k = 0; k < confidence.size(); ++k) confidence[k] = 1.0 + 0.5 * std::sin(k);
  EXPECT_THROW(LaplacianDeformer({.threads = 3}), std::invalid_argument);
  LaplacianDeformer one({.threads = 1}), two({.threads = 2});
  one.Precompute(V, F, targets);
  two.Precompute(V, F, targets);
  ASSERT_EQ(two.solve_threads(), 2);
  ASSERT_EQ(two.bridges(), 1);
  const Eigen::MatrixXd a = one.Solve(P, confidence), b = two.Solve(P, confidence);
  EXPECT_GT((a - V).cwiseAbs().maxCoeff(), 0.05);
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-9);
  const Eigen::VectorXd w = Eigen::VectorXd::Constant(targets.size(), 3.0);
  EXPECT_LT((one.SolvePositions(a, P, w) - two.SolvePositions(a, P, w)).cwiseAbs().maxCoeff(),
            1e-9);
  EXPECT_LT((one.SolveWeighted(P, w) - two.SolveWeighted(P, w)).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(LaplacianDeformer, DefectiveMeshesGiveFiniteResultsAndMoveRigidly) {
  // Body + a far, unconstrained sphere + an isolated vertex + a degenerate triangle + a
  // non-manifold fin.
  const TriangleMesh body = Body();
  const TriangleMesh ball = MakeIcosphere(0.05, 1);
  const int nb = static_cast<int>(body.V.rows()), ns = static_cast<int>(ball.V.rows());
  Eigen::MatrixXd V(nb + ns + 3, 3);
  V << body.V, (ball.V.rowwise() + Eigen::RowVector3d(0.5, 0, 1.0)), 2, 2, 2,  // isolated
      body.V.row(0) + Eigen::RowVector3d(0, 0, -0.1),                            // fin tip
      0.5 * (body.V.row(0) + body.V.row(1));                                     // on edge 0-1
  Eigen::MatrixXi F(body.F.rows() + ball.F.rows() + 2, 3);
  const int fin = nb + ns + 1, mid = nb + ns + 2;
  int edge_b = -1;  // find a face with edge 0-1 to make the fin share it
  for (int f = 0; f < body.F.rows() && edge_b < 0; ++f)
    for (int c = 0; c < 3; ++c)
      if (body.F(f, c) == 0 && body.F(f, (c + 1) % 3) == 1) edge_b = f;
  ASSERT_GE(edge_b, 0);
  F << body.F, (ball.F.array() + nb).matrix(), 0, 1, fin,  // third face on edge 0-1
      0, mid, 1;                                           // zero area, fourth on edge 0-1
  const MeshReport report = AnalyzeMesh(V, F);
  EXPECT_EQ(report.components, 2);
  EXPECT_EQ(report.isolated_vertices, 1);
  EXPECT_EQ(report.non_manifold_edges, 1);
  EXPECT_EQ(report.degenerate_triangles, 1);

  const std::vector<int> targets = SpreadTargets(body.V, 0.2);
  LaplacianDeformer deformer;
  deformer.Precompute(V, F, targets);
  // The ball, the isolated vertex and the vertex only the zero-area face uses.
  EXPECT_EQ(deformer.bridges(), 3);
  const Eigen::VectorXd confidence = Eigen::VectorXd::Ones(targets.size());
  const Eigen::MatrixXd same = deformer.Solve(Rows(V, targets), confidence);
  ASSERT_TRUE(same.allFinite());
  EXPECT_LT((same - V).cwiseAbs().maxCoeff(), 1e-8);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 0).normalized())
                                .toRotationMatrix();
  const Eigen::RowVector3d t(-0.3, 0.2, 0.1);
  const Eigen::MatrixXd moved = deformer.Solve(RigidlyMoved(Rows(V, targets), R, t), confidence);
  ASSERT_TRUE(moved.allFinite());
  EXPECT_LT((moved - RigidlyMoved(V, R, t)).rowwise().norm().maxCoeff(), 1e-6);
  const DeformMetrics metrics = ComputeDeformMetrics(V, moved, F);
  EXPECT_TRUE(std::isfinite(metrics.triangle_quality));
  EXPECT_TRUE(std::isfinite(metrics.volume_change));  // the fin makes it open: not invariant
}

TEST(LaplacianDeformer, WeldsSeamDuplicatesAndKeepsTheInputVertexOrder) {
  // Cut the body along the seam s = 0: faces of the last column use copies of the seam vertices
  // appended at the end, as glTF/OBJ exports do at UV seams.
  const TriangleMesh body = Body();
  const int segments = 24, rings = 34, nb = static_cast<int>(body.V.rows());
  Eigen::MatrixXd V(nb + rings + 1, 3);
  V << body.V, Eigen::MatrixXd::Zero(rings + 1, 3);
  for (int r = 0; r <= rings; ++r) V.row(nb + r) = body.V.row(r * segments);
  Eigen::MatrixXi F = body.F;
  for (int f = 0; f < 2 * segments * rings; ++f) {
    if ((f / 2) % segments != segments - 1) continue;  // only the last column of quads
    for (int c = 0; c < 3; ++c)
      if (F(f, c) % segments == 0 && F(f, c) < segments * (rings + 1))
        F(f, c) = nb + F(f, c) / segments;
  }
  ASSERT_GE(AnalyzeMesh(V, F).boundary_edges, 2 * rings);  // the seam is open
  const std::vector<int> targets = SpreadTargets(body.V, 0.2);
  const Eigen::MatrixXd P = Bent(Rows(body.V, targets), 0.8);
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(targets.size());
  LaplacianDeformer whole;
  whole.Precompute(body.V, body.F, targets);
  const Eigen::MatrixXd expected = whole.Solve(P, ones);
  LaplacianDeformer cut;
  cut.Precompute(V, F, targets);
  EXPECT_EQ(cut.vertex_count(), V.rows());
  EXPECT_EQ(cut.solver_vertex_count(), nb);
  const Eigen::MatrixXd out = cut.Solve(P, ones);
  ASSERT_EQ(out.rows(), V.rows());
  EXPECT_LT((out.topRows(nb) - expected).cwiseAbs().maxCoeff(), 1e-9);
  for (int r = 0; r <= rings; ++r) EXPECT_EQ(out.row(nb + r), out.row(r * segments));
  // Without welding the cut changes the result (the seam opens).
  LaplacianDeformer open({.weld_distance = 0});
  open.Precompute(V, F, targets);
  EXPECT_GT((open.Solve(P, ones).topRows(nb) - expected).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(LaplacianDeformer, SolvePositionsKeepsTheRestShapeAndMeetsHeavyPoints) {
  const TriangleMesh body = Body();
  const std::vector<int> targets = SpreadTargets(body.V, 0.3);
  LaplacianDeformer deformer;
  deformer.Precompute(body.V, body.F, targets);
  // The rest shape bent; points on it: the answer is the rest shape itself.
  const Eigen::MatrixXd bent = Bent(body.V, 0.6);
  const Eigen::VectorXd weights = Eigen::VectorXd::Constant(targets.size(), 10.0);
  const Eigen::MatrixXd same = deformer.SolvePositions(bent, Rows(bent, targets), weights);
  EXPECT_LT((same - bent).cwiseAbs().maxCoeff(), 1e-9);
  // One point lifted 5 cm with a heavy weight: it gets there, the far end does not move.
  Eigen::MatrixXd points = Rows(bent, targets);
  points(0, 2) += 0.05;
  Eigen::VectorXd heavy = weights;
  heavy[0] = 1e4;
  const Eigen::MatrixXd moved = deformer.SolvePositions(bent, points, heavy);
  EXPECT_NEAR(moved(targets[0], 2) - bent(targets[0], 2), 0.05, 1e-4);
  int far = 0;
  for (int i = 0; i < body.V.rows(); ++i)
    if ((body.V.row(i) - body.V.row(targets[0])).norm() > 0.8) {
      EXPECT_LT((moved.row(i) - bent.row(i)).norm(), 0.01) << "vertex " << i;
      ++far;
    }
  EXPECT_GT(far, 10);
  // Weight 0 skips a point exactly: the same as not moving it.
  Eigen::VectorXd skipped = weights;
  skipped[0] = 0;
  EXPECT_LT((deformer.SolvePositions(bent, points, skipped) - bent).cwiseAbs().maxCoeff(), 1e-9);
}

// The body bent by 90 degrees at its middle with a few points on each half: the harmonic
// rotations blend the two halves' rotations across the bend, and the solve shrinks the mesh there.
struct BendCase {
  TriangleMesh body = Body();
  std::vector<int> targets = SpreadTargets(body.V, 0.35);
  Eigen::MatrixXd truth = Bent(body.V, M_PI / 2);
  Eigen::MatrixXd Solve(const DeformOptions& options) const {
    LaplacianDeformer deformer(options);
    deformer.Precompute(body.V, body.F, targets);
    return deformer.Solve(Rows(truth, targets), Eigen::VectorXd::Ones(targets.size()));
  }
  double Error(const Eigen::MatrixXd& V) const { return (V - truth).rowwise().norm().mean(); }
  double Volume(const Eigen::MatrixXd& V) const { return VolumeChange(body.V, V, body.F); }
};

TEST(LaplacianDeformer, RigidRoundsAndVolumeScaleUndoTheShrinkingAtABend) {
  const BendCase bend;
  const Eigen::MatrixXd paper = bend.Solve({});
  const Eigen::MatrixXd rigid = bend.Solve({.rigid_iterations = 5});
  const Eigen::MatrixXd volume = bend.Solve({.preserve_volume = true});
  const Eigen::MatrixXd both = bend.Solve({.rigid_iterations = 5, .preserve_volume = true});
  // The bend itself loses 0.45% (its 20 cm ramp folds the inner side).
  EXPECT_NEAR(bend.Volume(bend.truth), -0.0045, 5e-4);
  std::printf("bend: error paper %.2f / rigid %.2f / volume %.2f / both %.2f mm; volume change "
              "%.2f / %.2f / %.2e / %.2e %%\n", 1e3 * bend.Error(paper), 1e3 * bend.Error(rigid),
              1e3 * bend.Error(volume), 1e3 * bend.Error(both), 100 * bend.Volume(paper),
              100 * bend.Volume(rigid), 100 * bend.Volume(volume), 100 * bend.Volume(both));
  // Measured: error 42.4 / 37.2 / 43.9 / 38.2 mm, volume change -5.0 / -4.1 / 0 / 0 %.
  EXPECT_LT(bend.Volume(paper), -0.04);
  EXPECT_GT(bend.Volume(rigid), bend.Volume(paper) + 0.008);
  EXPECT_NEAR(bend.Volume(volume), 0.0, 1e-9);
  EXPECT_NEAR(bend.Volume(both), 0.0, 1e-9);
  EXPECT_LT(bend.Error(rigid), bend.Error(paper) - 0.003);
  EXPECT_LT(bend.Error(both), bend.Error(volume) - 0.003);
}

TEST(LaplacianDeformer, RestoreVolumeKeepsARefinementsDisplacementAndTheScansVolume) {
  const BendCase bend;
  LaplacianDeformer deformer({.preserve_volume = true});
  deformer.Precompute(bend.body.V, bend.body.F, bend.targets);
  const Eigen::MatrixXd solved =
      deformer.Solve(Rows(bend.truth, bend.targets), Eigen::VectorXd::Ones(bend.targets.size()));
  // An unchanged solve is returned as it is.
  EXPECT_LT((deformer.RestoreVolume(solved) - solved).cwiseAbs().maxCoeff(), 1e-12);
  // A refinement that thins the upper half by 1 cm towards the axis (as a fit to thin
  // silhouettes would): the volume comes back, and the displacement stays.
  Eigen::MatrixXd thinned = solved;
  for (int i = 0; i < solved.rows(); ++i)
    if (bend.body.V(i, 2) > 0.85) {
      Eigen::Vector3d radial = solved.row(i).transpose() - Eigen::Vector3d(0, 0, solved(i, 2));
      radial.z() = 0;
      if (radial.norm() > 1e-6) thinned.row(i) -= 0.01 * radial.normalized().transpose();
    }
  const double lost = bend.Volume(thinned);
  const Eigen::MatrixXd restored = deformer.RestoreVolume(thinned);
  std::printf("restore: volume change thinned %.2f %%, restored %.2e %%\n", 100 * lost,
              100 * bend.Volume(restored));
  EXPECT_LT(lost, -0.02);
  EXPECT_NEAR(bend.Volume(restored), 0.0, 1e-9);
  // The re-scaled part is the solve's coordinates alone: restored - thinned = (s - s0) a, so a
  // refinement that thins twice as much moves every vertex along the same vector.
  const Eigen::MatrixXd moved = restored - thinned;
  EXPECT_GT(moved.rowwise().norm().maxCoeff(), 1e-3);
  EXPECT_LT(moved.rowwise().norm().maxCoeff(), 0.05);
  const Eigen::MatrixXd thinner = solved + 2 * (thinned - solved);
  const Eigen::MatrixXd moved_more = deformer.RestoreVolume(thinner) - thinner;
  const double ratio = moved_more.norm() / moved.norm();
  EXPECT_GT(ratio, 1.5);
  EXPECT_LT((moved_more - ratio * moved).cwiseAbs().maxCoeff(), 1e-9);
  // Without the volume scale the refinement is returned unchanged; a wrong size is refused.
  LaplacianDeformer paper;
  paper.Precompute(bend.body.V, bend.body.F, bend.targets);
  paper.Solve(Rows(bend.truth, bend.targets), Eigen::VectorXd::Ones(bend.targets.size()));
  EXPECT_EQ((paper.RestoreVolume(thinned) - thinned).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_THROW(deformer.RestoreVolume(thinned.topRows(5)), std::invalid_argument);
}

TEST(LaplacianDeformer, RigidRoundsAndVolumeScaleKeepIdentityAndRigidMotionsExact) {
  const TriangleMesh body = Body();
  const std::vector<int> targets = SpreadTargets(body.V, 0.2);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  const Eigen::RowVector3d t(0.4, -1.2, 0.25);
  const Eigen::VectorXd confidence = Eigen::VectorXd::LinSpaced(targets.size(), 0.5, 2.0);
  LaplacianDeformer deformer({.rigid_iterations = 3, .preserve_volume = true});
  deformer.Precompute(body.V, body.F, targets);
  EXPECT_LT((deformer.Solve(Rows(body.V, targets), confidence) - body.V).cwiseAbs().maxCoeff(),
            1e-9);
  const Eigen::MatrixXd V = deformer.Solve(RigidlyMoved(Rows(body.V, targets), R, t), confidence);
  EXPECT_LT((V - RigidlyMoved(body.V, R, t)).rowwise().norm().maxCoeff(), 1e-8);
  // An open scan (its top cap cut off): its volume is taken about its centroid, so a rigid
  // motion still needs no scale (about the origin the moved open mesh's "volume" changes).
  std::vector<Eigen::Vector3i> kept;
  for (int f = 0; f < body.F.rows(); ++f) {
    bool top = true;
    for (int k = 0; k < 3; ++k) top = top && body.V(body.F(f, k), 2) > 1.7 - 1e-9;
    if (!top) kept.push_back(body.F.row(f).transpose());
  }
  ASSERT_LT(kept.size(), size_t(body.F.rows()));
  Eigen::MatrixXi open(kept.size(), 3);
  for (size_t f = 0; f < kept.size(); ++f) open.row(f) = kept[f].transpose();
  const Eigen::MatrixXd moved = RigidlyMoved(body.V, R, t);
  EXPECT_GT(std::abs(SignedVolume(moved, open) - SignedVolume(body.V, open)), 1e-3);
  LaplacianDeformer open_deformer({.preserve_volume = true}), paper;
  open_deformer.Precompute(body.V, open, targets);
  paper.Precompute(body.V, open, targets);
  const Eigen::MatrixXd scaled = open_deformer.Solve(Rows(moved, targets), confidence);
  EXPECT_LT((scaled - paper.Solve(Rows(moved, targets), confidence)).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((scaled - moved).rowwise().norm().maxCoeff(), 1e-7);
}

TEST(LaplacianDeformer, RejectsBadInput) {
  const TriangleMesh body = Body();
  LaplacianDeformer deformer;
  EXPECT_THROW(deformer.Solve(Eigen::MatrixXd(1, 3), Eigen::VectorXd(1)), Error);
  EXPECT_THROW(deformer.Precompute(body.V, body.F, {}), std::invalid_argument);
  EXPECT_THROW(deformer.Precompute(body.V, body.F, {3, 3}), std::invalid_argument);
  EXPECT_THROW(deformer.Precompute(body.V, body.F, {int(body.V.rows())}), std::invalid_argument);
  deformer.Precompute(body.V, body.F, {0, 100, 500});
  EXPECT_THROW(deformer.Solve(Eigen::MatrixXd::Zero(2, 3), Eigen::VectorXd::Ones(2)),
               std::invalid_argument);
  EXPECT_THROW(deformer.Solve(Eigen::MatrixXd::Zero(3, 3), Eigen::VectorXd::Zero(3)), Error);
  EXPECT_THROW(LaplacianDeformer({.weight = -1}), std::invalid_argument);
  std::string error;
  EXPECT_FALSE((DeformOptions{.rotation_hops = 0}).Check(&error));
  EXPECT_NE(error.find("rotation_hops"), std::string::npos);
  EXPECT_FALSE((DeformOptions{.rigid_iterations = -1}).Check(&error));
  EXPECT_NE(error.find("rigid_iterations"), std::string::npos);
}

TEST(LaplacianDeformer, SequenceReportsProgressAndCancels) {
  const TriangleMesh body = Body();
  const std::vector<int> targets = SpreadTargets(body.V, 0.4);
  LaplacianDeformer deformer;
  deformer.Precompute(body.V, body.F, targets);
  std::vector<Eigen::MatrixXd> positions(4, Rows(body.V, targets));
  std::vector<Eigen::VectorXd> confidence(4, Eigen::VectorXd::Ones(targets.size()));
  int calls = 0;
  const auto frames = deformer.SolveSequence(positions, confidence, [&](const Progress& p) {
    EXPECT_EQ(p.stage, "deform");
    ++calls;
    return true;
  });
  EXPECT_EQ(frames.size(), 4u);
  EXPECT_EQ(calls, 5);
  EXPECT_THROW(deformer.SolveSequence(positions, confidence,
                                      [](const Progress& p) { return p.frame < 2; }),
               Cancelled);
}

}  // namespace
}  // namespace meshcap

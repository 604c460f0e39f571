// The two-thread pieces of the per-frame solve: the thread pair, the panel product and the
// 3-column triangular solves split along the elimination tree.
#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

#include <Eigen/SparseCholesky>

#include "deform/cholmod_factor.h"
#include "deform/dense_kernels.h"
#include "deform/thread_pair.h"
#include "mesh/geometry.h"
#include "mesh/primitives.h"
#include "util/error.h"

namespace meshcap {
namespace {

TEST(ThreadPair, RunsEveryTaskOnceAndRethrows) {
  ThreadPair threads;
  for (int round = 0; round < 200; ++round) {
    const int count = 1 + round % 9;
    std::vector<std::atomic<int>> runs(count);
    threads.Run(count, [&](int k) { runs[k]++; });
    for (int k = 0; k < count; ++k) ASSERT_EQ(runs[k].load(), 1) << "round " << round;
  }
  for (int thrower = 0; thrower < 4; ++thrower)
    EXPECT_THROW(threads.Run(4, [&](int k) {
                   if (k == thrower) throw std::runtime_error("task");
                 }),
                 std::runtime_error);
  std::atomic<int> sum{0};
  threads.Run(3, [&](int k) { sum += k + 1; });
  EXPECT_EQ(sum.load(), 6);  // still usable after an exception
  threads.Run(0, [&](int) { sum = -1; });
  EXPECT_EQ(sum.load(), 6);
}

TEST(DenseKernels, PanelProductMatchesEigen) {
  const int n = 75, h = 13;  // n not a whole number of panels
  const Eigen::MatrixXd M = Eigen::MatrixXd::Random(n, h);
  const Eigen::MatrixXd Q = Eigen::MatrixXd::Random(h, 4);
  const std::vector<float> panels = PackPanels(M);
  const Eigen::Matrix<float, 4, Eigen::Dynamic> Qt = Q.transpose().cast<float>();
  const int64_t rows = PanelRows(n);
  ASSERT_EQ(rows, 80);
  Eigen::MatrixXf out = Eigen::MatrixXf::Constant(rows, 4, 7.0f);
  Product4(panels.data(), h, Qt.data(), 0, 16, out.data(), rows);
  Product4(panels.data(), h, Qt.data(), 16, rows, out.data(), rows);
  const Eigen::MatrixXd expected = M * Q;
  EXPECT_LT((out.topRows(n).cast<double>() - expected).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_EQ(out.bottomRows(rows - n).cwiseAbs().maxCoeff(), 0.0f);  // zero padding
}

// K = L + delta e_0 e_0^T of a sphere: the deformer's factored matrix.
Eigen::SparseMatrix<double> PinnedLaplacian(int level) {
  const TriangleMesh sphere = MakeIcosphere(0.5, level);
  Eigen::SparseMatrix<double> K = CotangentLaplacian(sphere.V, sphere.F);
  K.coeffRef(0, 0) += 1.0;
  return K;
}

TEST(CholmodFactor, ThreeColumnSolvesOnOneAndTwoThreadsMatchADirectSolve) {
  const Eigen::SparseMatrix<double> K = PinnedLaplacian(4);  // 2,562 vertices
  CholmodFactor factor;
  factor.Compute(K);
  // A mesh's elimination tree splits well: most of the work runs on both threads.
  EXPECT_GT(factor.parallel_fraction(), 0.5);
  const Eigen::MatrixXd B = Eigen::MatrixXd::Random(K.rows(), 3);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> direct(K);
  const Eigen::MatrixXd expected = direct.solve(B);
  const double scale = expected.cwiseAbs().maxCoeff();
  Eigen::MatrixXd one, two, wide;
  factor.Solve(B, &one);
  ThreadPair threads;
  factor.Solve(B, &two, &threads);
  EXPECT_LT((one - expected).cwiseAbs().maxCoeff(), 1e-9 * scale);
  EXPECT_LT((two - expected).cwiseAbs().maxCoeff(), 1e-9 * scale);
  EXPECT_LT((two - one).cwiseAbs().maxCoeff(), 1e-12 * scale);
  // Other column counts go through CHOLMOD's own solve.
  Eigen::MatrixXd B4(K.rows(), 4);
  B4 << B, B.col(0);
  factor.Solve(B4, &wide, &threads);
  EXPECT_LT((wide.leftCols(3) - expected).cwiseAbs().maxCoeff(), 1e-9 * scale);
  EXPECT_THROW(factor.Solve(Eigen::MatrixXd::Zero(5, 3), &one), std::invalid_argument);
}

TEST(CholmodFactor, RefactorReusesTheAnalysisForNewValuesAndRefusesAnotherPattern) {
  const Eigen::SparseMatrix<double> K = PinnedLaplacian(3);
  Eigen::SparseMatrix<double> changed = K;
  for (int i = 0; i < changed.rows(); i += 7) changed.coeffRef(i, i) += 0.5 + 0.01 * i;
  const Eigen::MatrixXd B = Eigen::MatrixXd::Random(K.rows(), 3);
  CholmodFactor factor;
  factor.Refactor(K);  // without a Compute: computes
  Eigen::MatrixXd X;
  factor.Solve(B, &X);
  EXPECT_LT((K * X - B).cwiseAbs().maxCoeff(), 1e-9);
  factor.Refactor(changed);
  factor.Solve(B, &X);
  const Eigen::MatrixXd expected =
      Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>(changed).solve(B);
  EXPECT_LT((X - expected).cwiseAbs().maxCoeff(), 1e-9 * expected.cwiseAbs().maxCoeff());
  EXPECT_GT((X - Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>(K).solve(B))
                .cwiseAbs()
                .maxCoeff(),
            1e-3 * expected.cwiseAbs().maxCoeff());  // the new values were used
  Eigen::SparseMatrix<double> other = K;
  other.coeffRef(0, 5) += 0.1;  // an entry the analysed pattern does not have
  other.coeffRef(5, 0) += 0.1;
  EXPECT_THROW(factor.Refactor(other), std::invalid_argument);
  EXPECT_THROW(factor.Refactor(PinnedLaplacian(2)), std::invalid_argument);
  // A failed factorisation (zero pivots) leaves no factor behind: no solve of the old matrix.
  Eigen::SparseMatrix<double> zero = K;
  for (int k = 0; k < zero.nonZeros(); ++k) zero.valuePtr()[k] = 0;
  EXPECT_THROW(factor.Refactor(zero), Error);
  EXPECT_THROW(factor.Solve(B, &X), Error);
  factor.Refactor(changed);  // without a factor: a fresh Compute
  factor.Solve(B, &X);
  EXPECT_LT((X - expected).cwiseAbs().maxCoeff(), 1e-9 * expected.cwiseAbs().maxCoeff());
}

TEST(CholmodFactor, DisconnectedBlocksSplitWithoutATop) {
  // Two independent spheres: two elimination trees, one per thread.
  const Eigen::SparseMatrix<double> A = PinnedLaplacian(3);
  const int n = static_cast<int>(A.rows());
  std::vector<Eigen::Triplet<double>> triplets;
  for (int k = 0; k < A.outerSize(); ++k)
    for (Eigen::SparseMatrix<double>::InnerIterator it(A, k); it; ++it) {
      triplets.emplace_back(it.row(), it.col(), it.value());
      triplets.emplace_back(it.row() + n, it.col() + n, it.value());
    }
  Eigen::SparseMatrix<double> K(2 * n, 2 * n);
  K.setFromTriplets(triplets.begin(), triplets.end());
  CholmodFactor factor;
  factor.Compute(K);
  EXPECT_GT(factor.parallel_fraction(), 0.95);
  Eigen::MatrixXd B = Eigen::MatrixXd::Random(2 * n, 3);
  Eigen::MatrixXd X;
  ThreadPair threads;
  factor.Solve(B, &X, &threads);
  EXPECT_LT((K * X - B).cwiseAbs().maxCoeff(), 1e-9);
}

}  // namespace
}  // namespace meshcap

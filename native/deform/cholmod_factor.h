// A sparse Cholesky factor (CHOLMOD, simplicial LDL^T) that is computed once and back-substituted many
// times with reused workspace, for the per-frame solves. Three right-hand sides (the per-frame
// case) go through our own triangular solves over a copy of the factor, split over two threads
// along the elimination tree: disjoint sets of subtrees in parallel, their common ancestors
// ("top") alone (forward solve bottom-up, back-substitution top-down; a part writes only its own
// rows and private sums for the top, so no locks). Other counts use cholmod_solve2.
#pragma once

#include <memory>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace meshcap {

class ThreadPair;

class CholmodFactor {
 public:
  CholmodFactor();
  ~CholmodFactor();
  CholmodFactor(const CholmodFactor&) = delete;
  CholmodFactor& operator=(const CholmodFactor&) = delete;
  CholmodFactor(CholmodFactor&&) noexcept;
  CholmodFactor& operator=(CholmodFactor&&) noexcept;

  // A  n x n symmetric positive definite (only its upper triangle is read). Throws meshcap::Error
  // when the factorisation meets a zero or negative pivot (LDL^T does not catch every
  // indefinite matrix); after a failure the factor is released and Solve throws until the next
  // Compute.
  void Compute(const Eigen::SparseMatrix<double>& A);
  // The numeric factorisation of A only, reusing the ordering and symbolic analysis of the
  // last Compute: A must have that matrix's sparsity pattern (explicit zeros count), else
  // std::invalid_argument. For a system whose values change every round but whose pattern
  // does not (the contour fit's); without a previous Compute it is Compute.
  void Refactor(const Eigen::SparseMatrix<double>& A);
  // X = A^-1 B, B  n x k. Not thread-safe (shared workspace): one factor per thread.
  // threads (optional) splits a 3-column solve over two threads.
  void Solve(const Eigen::MatrixXd& B, Eigen::MatrixXd* X, ThreadPair* threads = nullptr);
  // The share of the factor's work in the parallel phase (outside the top; 0..1; benchmarks).
  double parallel_fraction() const;
  int rows() const { return rows_; }
  // Non-zeros of the factor (for reports and benchmarks).
  double factor_nonzeros() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int rows_ = 0;
};

}  // namespace meshcap

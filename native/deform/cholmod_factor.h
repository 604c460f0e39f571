// A sparse Cholesky factor (CHOLMOD, simplicial LDL^T) that is computed once and back-substituted many
// times with reused workspace, for the per-frame solves.
#pragma once

#include <memory>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace meshcap {

class CholmodFactor {
 public:
  CholmodFactor();
  ~CholmodFactor();
  CholmodFactor(const CholmodFactor&) = delete;
  CholmodFactor& operator=(const CholmodFactor&) = delete;
  CholmodFactor(CholmodFactor&&) noexcept;
  CholmodFactor& operator=(CholmodFactor&&) noexcept;

  // A  n x n symmetric positive definite (only its upper triangle is read). Throws meshcap::Error
  // when A is not positive definite.
  void Compute(const Eigen::SparseMatrix<double>& A);
  // X = A^-1 B, B  n x k. Not thread-safe (shared workspace): one factor per thread.
  void Solve(const Eigen::MatrixXd& B, Eigen::MatrixXd* X);
  int rows() const { return rows_; }
  // Non-zeros of the factor (for reports and benchmarks).
  double factor_nonzeros() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int rows_ = 0;
};

}  // namespace meshcap

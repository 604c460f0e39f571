#include "deform/cholmod_factor.h"

#include <cholmod.h>

#include <cstring>

#include "util/error.h"

namespace meshcap {

struct CholmodFactor::Impl {
  cholmod_common common;
  cholmod_factor* factor = nullptr;
  // Reused by cholmod_solve2 between calls.
  cholmod_dense* x = nullptr;
  cholmod_dense* y = nullptr;
  cholmod_dense* e = nullptr;

  Impl() {
    cholmod_start(&common);
    // Simplicial LDL^T: with Debian's reference BLAS, supernodal back-substitution with 3
    // right-hand sides measured 2-3x slower on 30k-40k-vertex Laplacians (deform_bench).
    // Default ordering (AMD, METIS tried when AMD fills badly); forcing METIS saved 13% of the
    // factor but not measurably time.
    common.supernodal = CHOLMOD_SIMPLICIAL;
    common.print = 0;
    common.error_handler = nullptr;
  }
  ~Impl() {
    Release();
    cholmod_finish(&common);
  }
  void Release() {
    if (factor) cholmod_free_factor(&factor, &common);
    if (x) cholmod_free_dense(&x, &common);
    if (y) cholmod_free_dense(&y, &common);
    if (e) cholmod_free_dense(&e, &common);
  }
};

CholmodFactor::CholmodFactor() : impl_(std::make_unique<Impl>()) {}
CholmodFactor::~CholmodFactor() = default;
CholmodFactor::CholmodFactor(CholmodFactor&&) noexcept = default;
CholmodFactor& CholmodFactor::operator=(CholmodFactor&&) noexcept = default;

void CholmodFactor::Compute(const Eigen::SparseMatrix<double>& A_in) {
  if (A_in.rows() != A_in.cols()) ThrowInvalid("CholmodFactor: matrix is not square");
  Eigen::SparseMatrix<double> A = A_in;
  A.makeCompressed();
  impl_->Release();
  // A view of Eigen's compressed-column storage; stype = 1 reads the upper triangle.
  cholmod_sparse view{};
  view.nrow = A.rows();
  view.ncol = A.cols();
  view.nzmax = A.nonZeros();
  view.p = A.outerIndexPtr();
  view.i = A.innerIndexPtr();
  view.x = A.valuePtr();
  view.stype = 1;
  view.itype = CHOLMOD_INT;
  view.xtype = CHOLMOD_REAL;
  view.dtype = CHOLMOD_DOUBLE;
  view.sorted = 1;
  view.packed = 1;
  cholmod_common& c = impl_->common;
  impl_->factor = cholmod_analyze(&view, &c);
  if (!impl_->factor) throw Error("CHOLMOD: analysis failed");
  cholmod_factorize(&view, impl_->factor, &c);
  if (c.status == CHOLMOD_NOT_POSDEF || impl_->factor->minor < impl_->factor->n)
    throw Error("CHOLMOD: matrix is not positive definite");
  if (c.status != CHOLMOD_OK) throw Error("CHOLMOD: factorisation failed");
  rows_ = static_cast<int>(A.rows());
}

void CholmodFactor::Solve(const Eigen::MatrixXd& B, Eigen::MatrixXd* X) {
  if (!impl_->factor) throw Error("CholmodFactor::Solve before Compute");
  if (B.rows() != rows_) ThrowInvalid("CholmodFactor::Solve: B has ", B.rows(), " rows, not ", rows_);
  cholmod_dense b{};
  b.nrow = B.rows();
  b.ncol = B.cols();
  b.nzmax = B.size();
  b.d = B.rows();
  b.x = const_cast<double*>(B.data());
  b.xtype = CHOLMOD_REAL;
  b.dtype = CHOLMOD_DOUBLE;
  if (!cholmod_solve2(CHOLMOD_A, impl_->factor, &b, nullptr, &impl_->x, nullptr, &impl_->y,
                      &impl_->e, &impl_->common))
    throw Error("CHOLMOD: solve failed");
  X->resize(B.rows(), B.cols());
  std::memcpy(X->data(), impl_->x->x, sizeof(double) * B.size());
}

double CholmodFactor::factor_nonzeros() const {
  if (!impl_->factor) return 0;
  cholmod_factor* f = impl_->factor;
  if (f->is_super) {
    // Supernodal: sum over supernodes of (rows x columns).
    double count = 0;
    const int* super = static_cast<const int*>(f->super);
    const int* pi = static_cast<const int*>(f->pi);
    for (size_t s = 0; s < f->nsuper; ++s)
      count += double(pi[s + 1] - pi[s]) * double(super[s + 1] - super[s]);
    return count;
  }
  return static_cast<double>(f->nzmax);
}

}  // namespace meshcap

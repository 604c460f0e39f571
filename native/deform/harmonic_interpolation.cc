#include "deform/harmonic_interpolation.h"

#include "deform/cholmod_factor.h"
#include "mesh/geometry.h"
#include "util/error.h"

namespace meshcap {

void HarmonicInterpolator::Precompute(const Eigen::SparseMatrix<double>& L,
                                      const std::vector<int>& boundary, bool dense_basis) {
  boundary_.clear();
  free_.clear();
  L_fb_.resize(0, 0);
  factor_ = CholmodFactor();
  basis_.resize(0, 0);
  const int n = static_cast<int>(L.rows());
  const int b = static_cast<int>(boundary.size());
  if (L.cols() != n) ThrowInvalid("HarmonicInterpolator: L is not square");
  if (b == 0) ThrowInvalid("HarmonicInterpolator: no boundary vertices");
  // Position of each vertex in the free set (>= 0) or its boundary slot (-1 - slot).
  std::vector<int> slot(n, 0);
  for (int k = 0; k < b; ++k) {
    const int v = boundary[k];
    if (v < 0 || v >= n) ThrowInvalid("HarmonicInterpolator: boundary vertex ", v, " out of range");
    if (slot[v] < 0) ThrowInvalid("HarmonicInterpolator: boundary vertex ", v, " listed twice");
    slot[v] = -1 - k;
  }
  int components = 0;
  const Eigen::VectorXi component = MatrixComponents(L, &components);
  std::vector<char> anchored(components, 0);
  for (int v : boundary) anchored[component[v]] = 1;
  for (int c = 0; c < components; ++c)
    if (!anchored[c]) throw Error("harmonic interpolation: a mesh component has no boundary vertex");
  boundary_ = boundary;
  for (int i = 0; i < n; ++i)
    if (slot[i] >= 0) {
      slot[i] = static_cast<int>(free_.size());
      free_.push_back(i);
    }
  const int free_count = static_cast<int>(free_.size());

  std::vector<Eigen::Triplet<double>> ff, fb;
  for (int col = 0; col < L.outerSize(); ++col)
    for (Eigen::SparseMatrix<double>::InnerIterator it(L, col); it; ++it) {
      const int r = slot[it.row()], c = slot[it.col()];
      if (r >= 0 && c >= 0) ff.emplace_back(r, c, it.value());
      else if (r >= 0) fb.emplace_back(r, -1 - c, it.value());
    }
  L_fb_.resize(free_count, b);
  L_fb_.setFromTriplets(fb.begin(), fb.end());
  if (free_count > 0) {
    Eigen::SparseMatrix<double> Lff(free_count, free_count);
    Lff.setFromTriplets(ff.begin(), ff.end());
    try {
      factor_.Compute(Lff);
    } catch (const Error&) {
      throw Error("harmonic interpolation: a mesh component has no boundary vertex");
    }
  }
  if (dense_basis) {
    basis_ = Interpolate(Eigen::MatrixXd::Identity(b, b));
    factor_ = CholmodFactor();  // the basis is all Interpolate needs now
    L_fb_.resize(0, 0);
  }
}

Eigen::MatrixXd HarmonicInterpolator::Interpolate(const Eigen::MatrixXd& values) {
  if (values.rows() != static_cast<Eigen::Index>(boundary_.size()))
    ThrowInvalid("HarmonicInterpolator: ", values.rows(), " values for ", boundary_.size(),
                 " boundary vertices");
  if (basis_.size()) return basis_ * values;
  Eigen::MatrixXd out(boundary_.size() + free_.size(), values.cols());
  for (size_t k = 0; k < boundary_.size(); ++k) out.row(boundary_[k]) = values.row(k);
  if (!free_.empty()) {
    Eigen::MatrixXd x;
    factor_.Solve(-(L_fb_ * values), &x);
    for (size_t j = 0; j < free_.size(); ++j) out.row(free_[j]) = x.row(j);
  }
  return out;
}

}  // namespace meshcap

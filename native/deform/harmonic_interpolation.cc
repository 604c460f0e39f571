#include "deform/harmonic_interpolation.h"

#include "deform/cholmod_factor.h"
#include "mesh/geometry.h"
#include "util/error.h"

namespace meshcap {

void HarmonicInterpolator::Precompute(const Eigen::SparseMatrix<double>& L,
                                      const std::vector<int>& boundary) {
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
  int free_count = 0;
  for (int i = 0; i < n; ++i)
    if (slot[i] >= 0) slot[i] = free_count++;

  basis_.setZero(n, b);
  for (int k = 0; k < b; ++k) basis_(boundary[k], k) = 1.0;
  if (free_count == 0) return;

  std::vector<Eigen::Triplet<double>> ff;
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(free_count, b);  // -L_fb
  for (int col = 0; col < L.outerSize(); ++col)
    for (Eigen::SparseMatrix<double>::InnerIterator it(L, col); it; ++it) {
      const int r = slot[it.row()], c = slot[it.col()];
      if (r >= 0 && c >= 0) ff.emplace_back(r, c, it.value());
      else if (r >= 0) rhs(r, -1 - c) -= it.value();
    }
  Eigen::SparseMatrix<double> Lff(free_count, free_count);
  Lff.setFromTriplets(ff.begin(), ff.end());
  CholmodFactor factor;
  try {
    factor.Compute(Lff);
  } catch (const Error&) {
    throw Error("harmonic interpolation: a mesh component has no boundary vertex");
  }
  Eigen::MatrixXd free_basis;
  factor.Solve(rhs, &free_basis);
  for (int i = 0; i < n; ++i)
    if (slot[i] >= 0) basis_.row(i) = free_basis.row(slot[i]);
}

Eigen::MatrixXd HarmonicInterpolator::Interpolate(const Eigen::MatrixXd& values) const {
  if (values.rows() != basis_.cols())
    ThrowInvalid("HarmonicInterpolator: ", values.rows(), " values for ", basis_.cols(),
                 " boundary vertices");
  return basis_ * values;
}

}  // namespace meshcap

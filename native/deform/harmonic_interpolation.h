// Harmonic interpolation of values given at a few mesh vertices (Dirichlet boundary conditions):
// solves L x = 0 at the free vertices with x fixed at the boundary vertices, per column.
//
// Precompute factors L restricted to the free vertices once and stores the dense harmonic basis
// (#V x #B, each column the harmonic field that is 1 at one boundary vertex and 0 at the others),
// so each Interpolate is one dense product.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace meshcap {

class HarmonicInterpolator {
 public:
  // L  #V x #V symmetric positive semi-definite Laplacian (geometry.h sign convention) whose
  //    every connected component contains a boundary vertex; boundary  #B distinct vertex ids.
  // Throws std::invalid_argument for bad ids, meshcap::Error when a component has no boundary.
  void Precompute(const Eigen::SparseMatrix<double>& L, const std::vector<int>& boundary);
  // values  #B x k  ->  #V x k; boundary rows equal `values` exactly. With a positive Laplacian
  // (non-obtuse mesh) every row is a convex combination of the values (maximum principle).
  Eigen::MatrixXd Interpolate(const Eigen::MatrixXd& values) const;
  // #V x #B; rows sum to 1.
  const Eigen::MatrixXd& basis() const { return basis_; }

 private:
  Eigen::MatrixXd basis_;
};

}  // namespace meshcap

// Harmonic interpolation of values given at some mesh vertices (Dirichlet boundary conditions):
// solves L x = 0 at the free vertices with x fixed at the boundary vertices, per column.
//
// Precompute factors L restricted to the free vertices once. With the dense basis (#V x #B,
// each column the harmonic field that is 1 at one boundary vertex and 0 at the others; the
// quaternion fields of a few dozen constraints) each Interpolate is one dense product; without
// it (thousands of boundary vertices: the contour fit's proxy) Interpolate back-substitutes.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "deform/cholmod_factor.h"

namespace meshcap {

class HarmonicInterpolator {
 public:
  // L  #V x #V symmetric positive semi-definite Laplacian (geometry.h sign convention) whose
  //    every connected component contains a boundary vertex; boundary  #B distinct vertex ids.
  // Throws std::invalid_argument for bad ids, meshcap::Error when a component has no boundary.
  void Precompute(const Eigen::SparseMatrix<double>& L, const std::vector<int>& boundary,
                  bool dense_basis = true);
  // values  #B x k  ->  #V x k; boundary rows equal `values` exactly. With a positive Laplacian
  // (non-obtuse mesh) every row is a convex combination of the values (maximum principle).
  Eigen::MatrixXd Interpolate(const Eigen::MatrixXd& values);
  // #V x #B; rows sum to 1. Empty without the dense basis.
  const Eigen::MatrixXd& basis() const { return basis_; }

 private:
  std::vector<int> boundary_, free_;  // vertex ids
  Eigen::SparseMatrix<double> L_fb_;  // free x boundary block of L
  CholmodFactor factor_;              // of the free x free block
  Eigen::MatrixXd basis_;
};

}  // namespace meshcap

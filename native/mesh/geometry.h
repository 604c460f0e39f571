// Differential geometry on triangle meshes: cotangent Laplacian, mass matrix, volume, triangle
// quality, connectivity and graph distances.
//
// V  #V by 3 vertex positions; F  #F by 3 triangle indices (counter-clockwise = outward).
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace meshcap {

// A triangle is degenerate when it repeats an index or its area A <= kDegenerateAreaRatio * S,
// S = a^2 + b^2 + c^2 (an equilateral triangle has A / S = sqrt(3) / 12 = 0.144).
constexpr double kDegenerateAreaRatio = 2.5e-5;
bool IsDegenerateTriangle(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, int f);

// Cotangent Laplacian, symmetric positive SEMI-definite convention (opposite sign to libigl's):
//   L(i,j) = -(cot a_ij + cot b_ij) / 2 for an edge ij,  L(i,i) = -sum_j L(i,j),
// so L * constant = 0 and x^T L x = Dirichlet energy >= 0. Degenerate triangles
// (IsDegenerateTriangle) contribute nothing, which bounds the cotangents (|cot| <= ~1e4); a
// vertex only they use has an empty row, as an isolated vertex. Returns #V x #V.
Eigen::SparseMatrix<double> CotangentLaplacian(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);

// Lumped (barycentric) mass matrix: M(i,i) = sum of 1/3 of the adjacent triangle areas [m^2].
Eigen::SparseMatrix<double> MassMatrix(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);

// Signed enclosed volume [m^3] by the divergence theorem, sum over triangles of
// v0 . (v1 x v2) / 6: positive for a closed mesh with outward (counter-clockwise) faces. For an
// open mesh it is the signed volume of the cone from the origin.
double SignedVolume(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);
Eigen::VectorXd TriangleAreas(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);

// Per-triangle Frobenius-norm distortion (paper [34]): with J the 2x2 Jacobian of the affine map
// from an equilateral triangle to this one (in its plane), kappa = ||J||_F ||J^-1||_F / 2, which
// is scale invariant and equals (a^2 + b^2 + c^2) / (4 sqrt(3) A). Quality = kappa - 1: 0 for an
// equilateral triangle, 2/sqrt(3) - 1 = 0.1547 for an isosceles right triangle, +infinity for a
// degenerate one (IsDegenerateTriangle: beyond about 5,800 the number measures only how thin a
// sliver is, and one such triangle would outweigh a whole mesh's mean). #F.
Eigen::VectorXd TriangleQuality(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);
// Mean of TriangleQuality over the non-degenerate triangles (degenerate ones are skipped so the
// mean stays finite; count them with AnalyzeMesh). 0 for an empty mesh.
double MeanTriangleQuality(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);
// The largest quality a non-degenerate triangle can have (about 5,773): a deformed frame's
// triangle that collapsed counts as this, so a bake that crushes triangles scores worse.
double DegenerateTriangleQuality();
// A deformed frame's mean over the triangles that are not degenerate in the scan V_scan, its own
// collapsed ones counted as DegenerateTriangleQuality().
double MeanTriangleQuality(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                           const Eigen::MatrixXd& V_scan);

// Best rotation R and translation t taking `from` onto `to` (n x 3 each, rows corresponding,
// n >= 1) in the least-squares sense (Kabsch), never a reflection.
void RigidMotion(const Eigen::MatrixXd& from, const Eigen::MatrixXd& to, Eigen::Matrix3d* R,
                 Eigen::Vector3d* t);

// Connected components of the vertices through the triangles' edges. Returns #V labels
// 0..count-1 (isolated vertices get their own label) and sets *count.
Eigen::VectorXi ConnectedComponents(int vertex_count, const Eigen::MatrixXi& F, int* count);
// The same after welding vertices closer than `weld_distance` (WeldVertices): a part split at
// a UV seam is one part. Labels per input vertex.
Eigen::VectorXi WeldedComponents(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                 double weld_distance, int* count);
// Components of the graph of the non-zero off-diagonal entries of a sparse symmetric matrix.
Eigen::VectorXi MatrixComponents(const Eigen::SparseMatrix<double>& A, int* count);

// Approximate geodesic distances [m]: shortest paths along the mesh edges (Dijkstra) from each
// source vertex to each target vertex. Returns #sources x #targets, +infinity when unreachable.
Eigen::MatrixXd EdgeGraphDistances(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                   const std::vector<int>& sources,
                                   const std::vector<int>& targets);

// Merges vertices closer than `distance` [m] (UV-seam copies); 0 merges none. Returns #V ids
// of the merged vertices (0..count-1, in order of first appearance) and sets *representatives
// to the input vertex standing for each.
std::vector<int> WeldVertices(const Eigen::MatrixXd& V, double distance,
                              std::vector<int>* representatives);

// Splits every triangle into 4 at its edge midpoints (shared midpoints are merged). Used to make
// dense test and benchmark meshes.
void MidpointSubdivide(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, Eigen::MatrixXd* V_out,
                       Eigen::MatrixXi* F_out);

}  // namespace meshcap

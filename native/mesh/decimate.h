// Quadric-error edge-collapse decimation (OpenMesh) that keeps a subset of the input vertices
// where they are: a coarse stand-in for a dense mesh whose vertices are some of its own (the
// contour fit solves on one and carries the result to the rest).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace meshcap {

struct Decimation {
  std::vector<int> vertices;  // input ids of the kept vertices, increasing
  Eigen::MatrixXi F;          // #F x 3 triangles, indices into `vertices`
};

// Collapses edges by quadric error (no collapse flips a normal) until at most target_vertices
// vertices or target_faces triangles remain (0: that count is not a limit; at least one must
// be positive). `keep` are never removed. A face that does not fit a manifold (a third face on
// an edge) is left out; its vertices are kept. Throws std::invalid_argument for bad ids.
Decimation Decimate(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, int target_vertices,
                    int target_faces, const std::vector<int>& keep = {});

}  // namespace meshcap

// Exact distances from points to a triangle mesh surface, for measuring tracks and deformed
// meshes against ground truth.
#pragma once

#include <Eigen/Core>
#include <unordered_map>
#include <vector>

namespace meshcap {

// Closest point on triangle (a, b, c) to p.
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

// A uniform grid over the triangles: queries visit cells in growing shells around the point and
// stop once no unvisited cell can hold a closer triangle, so the answer is exact.
class SurfaceDistance {
 public:
  // V  #V x 3, F  #F x 3. The cell size defaults to twice the mean edge length.
  SurfaceDistance(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, double cell = 0);
  // Distance [same unit as V] from p to the surface.
  double operator()(const Eigen::Vector3d& p) const;

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3d& p) const;
  long long Key(const Eigen::Vector3i& c) const;

  Eigen::MatrixXd V_;
  Eigen::MatrixXi F_;
  double cell_ = 1;
  Eigen::Vector3d origin_;
  Eigen::Vector3i dims_;
  std::unordered_map<long long, std::vector<int>> cells_;
};

}  // namespace meshcap

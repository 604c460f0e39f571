// Exact nearest neighbour within a fixed radius among 3D points: a hash grid whose cells are
// the radius, so a query visits its 27 neighbouring cells. Deterministic (ties go to the lower
// index), unlike randomised k-d trees.
#pragma once

#include <Eigen/Core>
#include <unordered_map>
#include <vector>

namespace meshcap {

class RadiusGrid {
 public:
  RadiusGrid(const Eigen::MatrixXd& points, double radius) : points_(points), radius_(radius) {
    for (Eigen::Index i = 0; i < points.rows(); ++i)
      cells_[Key(Cell(points.row(i).transpose()))].push_back(static_cast<int>(i));
  }
  // Index of the nearest point within the radius, or -1; *distance2 its squared distance.
  int Nearest(const Eigen::Vector3d& p, double* distance2) const {
    const Eigen::Vector3i c = Cell(p);
    int best = -1;
    double best2 = radius_ * radius_;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (int i : it->second) {
            const double d2 = (points_.row(i).transpose() - p).squaredNorm();
            if (d2 < best2 || (d2 == best2 && best >= 0 && i < best)) best2 = d2, best = i;
          }
        }
    *distance2 = best2;
    return best;
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3d& p) const {
    return (p / radius_).array().floor().cast<int>();
  }
  static long long Key(const Eigen::Vector3i& c) {
    return ((static_cast<long long>(c.x()) + (1 << 20)) << 42) |
           ((static_cast<long long>(c.y()) + (1 << 20)) << 21) |
           (static_cast<long long>(c.z()) + (1 << 20));
  }
  Eigen::MatrixXd points_;
  double radius_;
  std::unordered_map<long long, std::vector<int>> cells_;
};

}  // namespace meshcap

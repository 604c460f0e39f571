// Exact nearest neighbour within a fixed radius among 3D points: a hash grid searched in rings
// of cells around the query, nearest ring first, until no farther cell can hold a nearer point.
// Cells default to the radius (a query visits the 27 neighbouring cells); smaller cells visit
// fewer points when the nearest one is usually much closer than the radius. Deterministic (ties
// go to the lower index), unlike randomised k-d trees.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <unordered_map>
#include <vector>

namespace meshcap {

class RadiusGrid {
 public:
  // cell  edge of a grid cell (0: the radius), same unit as the points.
  RadiusGrid(const Eigen::MatrixXd& points, double radius, double cell = 0)
      : points_(points),
        radius_(radius),
        cell_(cell > 0 && cell < radius ? cell : radius),
        rings_(static_cast<int>(std::ceil(radius_ / cell_))) {
    for (Eigen::Index i = 0; i < points.rows(); ++i)
      cells_[Key(Cell(points.row(i).transpose()))].push_back(static_cast<int>(i));
  }
  // Index of the nearest point within the radius, or -1; *distance2 its squared distance.
  int Nearest(const Eigen::Vector3d& p, double* distance2) const {
    const Eigen::Vector3i c = Cell(p);
    int best = -1;
    double best2 = radius_ * radius_;
    for (int r = 0; r <= rings_; ++r) {
      // The cells at Chebyshev distance r from the query's.
      for (int dx = -r; dx <= r; ++dx)
        for (int dy = -r; dy <= r; ++dy) {
          const bool face = std::abs(dx) == r || std::abs(dy) == r;
          for (int dz = -r; dz <= r; dz += face ? 1 : 2 * std::max(r, 1)) {
            const auto it = cells_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
            if (it == cells_.end()) continue;
            for (int i : it->second) {
              const double d2 = (points_.row(i).transpose() - p).squaredNorm();
              if (d2 < best2 || (d2 == best2 && best >= 0 && i < best)) best2 = d2, best = i;
            }
          }
        }
      // Every point of ring r + 1 is at least r cells away.
      if (best >= 0 && best2 < (r * cell_) * (r * cell_)) break;
    }
    *distance2 = best2;
    return best;
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3d& p) const {
    return (p / cell_).array().floor().cast<int>();
  }
  static long long Key(const Eigen::Vector3i& c) {
    return ((static_cast<long long>(c.x()) + (1 << 20)) << 42) |
           ((static_cast<long long>(c.y()) + (1 << 20)) << 21) |
           (static_cast<long long>(c.z()) + (1 << 20));
  }
  Eigen::MatrixXd points_;
  double radius_, cell_;
  int rings_;
  std::unordered_map<long long, std::vector<int>> cells_;
};

}  // namespace meshcap

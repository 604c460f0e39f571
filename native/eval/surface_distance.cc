#include "eval/surface_distance.h"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "util/error.h"

namespace meshcap {

Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  // Regions of the triangle's Voronoi diagram, tested vertex, edge, then face.
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denominator = va + vb + vc;
  if (std::abs(denominator) < 1e-300) return a;  // degenerate triangle: any corner
  return a + ab * (vb / denominator) + ac * (vc / denominator);
}

SurfaceDistance::SurfaceDistance(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, double cell)
    : V_(V), F_(F) {
  if (V.cols() != 3 || F.cols() != 3 || F.rows() == 0)
    ThrowInvalid("SurfaceDistance: expected V #V x 3 and a non-empty F #F x 3");
  if (cell <= 0) {
    double sum = 0;
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int k = 0; k < 3; ++k) sum += (V.row(F(f, k)) - V.row(F(f, (k + 1) % 3))).norm();
    cell = std::max(2.0 * sum / (3.0 * F.rows()), 1e-9);
  }
  cell_ = cell;
  origin_ = V.colwise().minCoeff().transpose();
  const Eigen::Vector3d extent = V.colwise().maxCoeff().transpose() - origin_;
  dims_ = (extent / cell_).array().floor().cast<int>() + 1;
  for (int f = 0; f < static_cast<int>(F.rows()); ++f) {
    Eigen::Vector3d lo = V.row(F(f, 0)), hi = lo;
    for (int k = 1; k < 3; ++k) {
      lo = lo.cwiseMin(V.row(F(f, k)).transpose());
      hi = hi.cwiseMax(V.row(F(f, k)).transpose());
    }
    const Eigen::Vector3i a = Cell(lo), b = Cell(hi);
    for (int x = a.x(); x <= b.x(); ++x)
      for (int y = a.y(); y <= b.y(); ++y)
        for (int z = a.z(); z <= b.z(); ++z) cells_[Key({x, y, z})].push_back(f);
  }
}

Eigen::Vector3i SurfaceDistance::Cell(const Eigen::Vector3d& p) const {
  Eigen::Vector3i c = ((p - origin_) / cell_).array().floor().cast<int>();
  return c.cwiseMax(Eigen::Vector3i::Zero()).cwiseMin(dims_ - Eigen::Vector3i::Ones());
}

long long SurfaceDistance::Key(const Eigen::Vector3i& c) const {
  return (static_cast<long long>(c.x()) * dims_.y() + c.y()) * dims_.z() + c.z();
}

double SurfaceDistance::operator()(const Eigen::Vector3d& p) const {
  // Points outside the grid start from the nearest boundary cell.
  const Eigen::Vector3i centre = Cell(p);
  double best = std::numeric_limits<double>::infinity();
  const int max_ring = dims_.maxCoeff();
  for (int ring = 0; ring <= max_ring; ++ring) {
    for (int x = centre.x() - ring; x <= centre.x() + ring; ++x) {
      if (x < 0 || x >= dims_.x()) continue;
      for (int y = centre.y() - ring; y <= centre.y() + ring; ++y) {
        if (y < 0 || y >= dims_.y()) continue;
        for (int z = centre.z() - ring; z <= centre.z() + ring; ++z) {
          if (z < 0 || z >= dims_.z()) continue;
          if (std::max({std::abs(x - centre.x()), std::abs(y - centre.y()),
                        std::abs(z - centre.z())}) != ring)
            continue;  // only the shell of this ring
          const auto it = cells_.find(Key({x, y, z}));
          if (it == cells_.end()) continue;
          for (int f : it->second) {
            const Eigen::Vector3d q = ClosestPointOnTriangle(p, V_.row(F_(f, 0)), V_.row(F_(f, 1)),
                                                             V_.row(F_(f, 2)));
            best = std::min(best, (q - p).norm());
          }
        }
      }
    }
    // A cell more than `ring` cells away along some axis is at least ring * cell_ away along
    // that axis, also for points outside the grid.
    if (best <= ring * cell_) break;
  }
  return best;
}

}  // namespace meshcap

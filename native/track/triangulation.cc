#include "track/triangulation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace meshcap {

RayIntersection IntersectRays(const std::vector<Eigen::Vector3d>& origins,
                              const std::vector<Eigen::Vector3d>& directions) {
  RayIntersection result;
  const size_t n = std::min(origins.size(), directions.size());
  if (n < 2) return result;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> unit(n);
  for (size_t i = 0; i < n; ++i) {
    const double norm = directions[i].norm();
    if (!(norm > 0) || !std::isfinite(norm)) return result;
    unit[i] = directions[i] / norm;
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - unit[i] * unit[i].transpose();
    A += P;
    rhs += P * origins[i];
  }
  // Parallel rays: A has a null direction (along the rays). Relative test on the eigenvalues.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(A);
  const Eigen::Vector3d lambda = eigen.eigenvalues();  // ascending
  if (!(lambda(0) > 1e-10 * lambda(2))) return result;
  result.point = A.ldlt().solve(rhs);

  double sum_squares = 0;
  bool in_front = true;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d v = result.point - origins[i];
    const double along = v.dot(unit[i]);
    if (along <= 0) in_front = false;
    sum_squares += (v - along * unit[i]).squaredNorm();
  }
  if (n == 2) {
    // Common perpendicular of the two lines: |(o2 - o1) . (d1 x d2)| / |d1 x d2|.
    const Eigen::Vector3d cross = unit[0].cross(unit[1]);
    result.ray_distance = std::abs((origins[1] - origins[0]).dot(cross)) / cross.norm();
  } else {
    result.ray_distance = 2.0 * std::sqrt(sum_squares / static_cast<double>(n));
  }
  result.confidence = result.ray_distance > 1.0 / kMaxConfidence ? 1.0 / result.ray_distance
                                                                 : kMaxConfidence;
  result.valid = in_front;
  return result;
}

RayIntersection IntersectPixels(const Camera& a, const Eigen::Vector2d& pixel_a, const Camera& b,
                                const Eigen::Vector2d& pixel_b) {
  return IntersectRays({a.Center(), b.Center()},
                       {a.RayDirection(pixel_a), b.RayDirection(pixel_b)});
}

}  // namespace meshcap

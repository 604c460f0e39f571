#include "camera/camera.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

namespace meshcap {

Eigen::Vector3d Camera::Center() const { return -R.transpose() * t; }

Eigen::Vector2d Camera::Distort(const Eigen::Vector2d& n) const {
  const double k1 = dist[0], k2 = dist[1], p1 = dist[2], p2 = dist[3], k3 = dist[4];
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
          y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

Eigen::Vector2d Camera::Undistort(const Eigen::Vector2d& d) const {
  if (!HasDistortion()) return d;
  const double k1 = dist[0], k2 = dist[1], p1 = dist[2], p2 = dist[3], k3 = dist[4];
  Eigen::Vector2d n = d;
  for (int iteration = 0; iteration < 20; ++iteration) {
    const double x = n.x(), y = n.y();
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const Eigen::Vector2d tangential(2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                                     p1 * (r2 + 2 * y * y) + 2 * p2 * x * y);
    const Eigen::Vector2d next = (d - tangential) / radial;
    if ((next - n).squaredNorm() < 1e-24) return next;
    n = next;
  }
  return n;
}

bool Camera::Project(const Eigen::Vector3d& point_in_world, Eigen::Vector2d* pixel) const {
  const Eigen::Vector3d p = PointInCamera(point_in_world);
  if (p.z() <= 1e-9) return false;
  const Eigen::Vector2d d = Distort(p.head<2>() / p.z());
  *pixel = {K(0, 0) * d.x() + K(0, 1) * d.y() + K(0, 2), K(1, 1) * d.y() + K(1, 2)};
  return true;
}

Eigen::Vector3d Camera::RayDirection(const Eigen::Vector2d& pixel) const {
  const double y = (pixel.y() - K(1, 2)) / K(1, 1);
  const double x = (pixel.x() - K(0, 2) - K(0, 1) * y) / K(0, 0);
  const Eigen::Vector2d n = Undistort({x, y});
  return (R.transpose() * Eigen::Vector3d(n.x(), n.y(), 1.0)).normalized();
}

double Camera::SphereImageRadius(const Eigen::Vector3d& c, double radius) const {
  // tan(theta + alpha) - tan(theta) = sin(alpha) / (cos(theta) cos(theta + alpha)), with
  // cos(theta) = z / D, sin(alpha) = r / D and cos(theta + alpha) = (z sqrt(D^2 - r^2) - q r) / D^2
  // (q: the centre's distance from the axis).
  const double d2 = c.squaredNorm(), z = c.z(), q = std::hypot(c.x(), c.y());
  const double denominator = z * (z * std::sqrt(std::max(0.0, d2 - radius * radius)) - q * radius);
  if (!(denominator > 0)) return std::numeric_limits<double>::infinity();
  return std::max(K(0, 0), K(1, 1)) * 1.05 * radius * d2 / denominator;
}

Camera Camera::Scaled(double scale, int new_width, int new_height) const {
  Camera out = *this;
  out.K.row(0) *= scale;
  out.K.row(1) *= scale;
  out.K(0, 2) += 0.5 * scale - 0.5;
  out.K(1, 2) += 0.5 * scale - 0.5;
  out.width = new_width;
  out.height = new_height;
  return out;
}

}  // namespace meshcap

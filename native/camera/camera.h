// Calibrated pinhole camera with OpenCV's lens distortion (SPEC.md section 2).
//
// Conventions: x_cam = R * X_world + t (R, t map world to camera: cam_from_world);
// pixel ~ K * distort(x_cam / z). Image x right, y down, camera z forward; the centre of the
// top-left pixel is (0, 0). World: metres, right-handed, Z up (as Blender).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>

namespace meshcap {

struct Camera {
  std::string name;
  int width = 0;   // pixels
  int height = 0;  // pixels
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  // k1, k2, p1, p2, k3 (OpenCV order).
  Eigen::Matrix<double, 5, 1> dist = Eigen::Matrix<double, 5, 1>::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // rotation of cam_from_world
  Eigen::Vector3d t = Eigen::Vector3d::Zero();      // translation of cam_from_world

  // Camera centre in world coordinates (-R^T t).
  Eigen::Vector3d Center() const;
  Eigen::Vector3d PointInCamera(const Eigen::Vector3d& point_in_world) const {
    return R * point_in_world + t;
  }
  bool HasDistortion() const { return !dist.isZero(0.0); }

  // Pixel of a world point, distortion applied. Returns false for points at or behind the camera
  // plane (z <= 1e-9); *pixel is then left unchanged.
  bool Project(const Eigen::Vector3d& point_in_world, Eigen::Vector2d* pixel) const;

  // Normalised image coordinates (x/z, y/z) <-> distorted normalised coordinates.
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalized) const;
  // Inverse of Distort by fixed-point iteration (OpenCV's undistortPoints scheme).
  Eigen::Vector2d Undistort(const Eigen::Vector2d& distorted) const;

  // Unit direction, in world coordinates, of the viewing ray through a pixel (lens distortion
  // removed). The ray starts at Center().
  Eigen::Vector3d RayDirection(const Eigen::Vector2d& pixel) const;

  // Upper bound, in pixels, of how far the image of a sphere of `radius` metres reaches from the
  // image of its centre (camera coordinates, more than `radius` in front of the camera plane):
  // f (tan(theta + alpha) - tan(theta)), theta the centre's angle off the axis and alpha the
  // sphere's angular radius (off the axis the image stretches); 5 % of margin for lens
  // distortion. Infinite when the sphere reaches 90 degrees off the axis.
  double SphereImageRadius(const Eigen::Vector3d& centre_in_camera, double radius) const;

  // The same camera for the image resized by `scale` to width x height pixels (pixel centres
  // map as x' = (x + 0.5) * scale - 0.5; width and height may round the scaled size up).
  Camera Scaled(double scale, int new_width, int new_height) const;

  bool InImage(const Eigen::Vector2d& pixel) const {
    return pixel.x() > -0.5 && pixel.y() > -0.5 && pixel.x() < width - 0.5 &&
           pixel.y() < height - 0.5;
  }

  // The image pixel nearest a (possibly off-image) position, and how far the position lies
  // off the image (0 inside): a distance measured from that pixel, less off_image, is a lower
  // bound of the distance from the position itself.
  struct ClampedPixel {
    int x, y;
    double off_image;
  };
  ClampedPixel ClampToImage(const Eigen::Vector2d& pixel) const {
    const double cx = std::clamp(pixel.x(), 0.0, width - 1.0);
    const double cy = std::clamp(pixel.y(), 0.0, height - 1.0);
    return {static_cast<int>(std::lround(cx)), static_cast<int>(std::lround(cy)),
            std::hypot(pixel.x() - cx, pixel.y() - cy)};
  }
};

}  // namespace meshcap

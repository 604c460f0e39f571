// The silhouette module's synthetic studio: eight cameras around an upright ellipsoid, whose
// silhouettes and ray chords are exact.
#pragma once

#include <cmath>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "camera/camera.h"
#include "test_cameras.h"

namespace meshcap::testing {

// Eight cameras on a ring of radius 4 m at height 1.3 m, looking at (0, 0, 0.9); Z up. Images
// of size x size pixels (the same field of view at any size).
inline std::vector<Camera> Ring(double k1 = 0, int size = 320) {
  std::vector<Camera> cameras;
  for (int c = 0; c < 8; ++c) {
    const double angle = 2 * M_PI * c / 8;
    const Eigen::Vector3d centre(4 * std::cos(angle), 4 * std::sin(angle), 1.3);
    const Eigen::Vector3d target(0, 0, 0.9);
    Camera camera;
    camera.name = "cam" + std::to_string(c);
    camera.width = camera.height = size;
    const double f = 450.0 * size / 320, principal = (size - 1) / 2.0;
    camera.K << f, 0, principal, 0, f, principal, 0, 0, 1;
    camera.dist[0] = k1;
    LookAt(centre, target, &camera);
    cameras.push_back(camera);
  }
  return cameras;
}

// An upright ellipsoid (semi-axes 0.25, 0.15, 0.8 m), centred at (0.1, -0.05, 0.9): it stands
// from z = 0.1 to 1.7 m.
const Eigen::Vector3d kCentre(0.1, -0.05, 0.9), kSemi(0.25, 0.15, 0.8);

// Where a pixel's ray (distortion removed) enters and leaves the ellipsoid, metres from the
// camera centre; false when it misses.
inline bool EllipsoidChord(const Camera& camera, int x, int y, double* enter, double* leave) {
  const Eigen::Vector3d o = (camera.Center() - kCentre).cwiseQuotient(kSemi);
  const Eigen::Vector3d d = camera.RayDirection({x, y}).cwiseQuotient(kSemi);
  const double a = d.dot(d), b = 2 * o.dot(d), c = o.dot(o) - 1;
  const double disc = b * b - 4 * a * c;
  if (disc < 0) return false;
  *enter = (-b - std::sqrt(disc)) / (2 * a);
  *leave = (-b + std::sqrt(disc)) / (2 * a);
  return true;
}

// Silhouette of the ellipsoid: the pixel's ray hits it.
inline cv::Mat Render(const Camera& camera) {
  cv::Mat mask(camera.height, camera.width, CV_8U, cv::Scalar(0));
  double enter, leave;
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x)
      if (EllipsoidChord(camera, x, y, &enter, &leave)) mask.at<uchar>(y, x) = 255;
  return mask;
}

}  // namespace meshcap::testing

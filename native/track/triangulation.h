// Pseudo-intersection of viewing rays (paper section 4): the point minimising the sum of squared
// distances to the rays, and the confidence cv = 1 / (distance between the rays).
//
// Conventions: world metres. A ray is an origin (camera centre) and a direction (need not be
// unit length; Camera::RayDirection gives unit directions with lens distortion removed).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "camera/camera.h"

namespace meshcap {

// Largest confidence reported [1/m]: rays that meet exactly (distance 0) would give infinity.
inline constexpr double kMaxConfidence = 1e6;

struct RayIntersection {
  Eigen::Vector3d point = Eigen::Vector3d::Constant(NAN);  // pseudo-intersection [m]
  // Two rays: the length of their common perpendicular, i.e. the distance between the closest
  // point of ray 1 to ray 2 and the closest point of ray 2 to ray 1 (computed on the infinite
  // lines) [m]. More rays: twice the root-mean-square distance of `point` to the rays, which
  // equals the two-ray definition for two rays (the pseudo-intersection is then the midpoint of
  // the common perpendicular).
  double ray_distance = NAN;
  // cv = 1 / ray_distance, capped at kMaxConfidence [1/m].
  double confidence = 0;
  // False when the rays are (nearly) parallel (the normal equations are singular) or the point
  // lies behind one of the origins (on the line but not on the ray); point is then still set
  // when it could be computed.
  bool valid = false;
};

// origins, directions: #R >= 2 rays. Solves the 3x3 normal equations
// sum_i (I - d_i d_i^T) X = sum_i (I - d_i d_i^T) o_i  with unit d_i.
RayIntersection IntersectRays(const std::vector<Eigen::Vector3d>& origins,
                              const std::vector<Eigen::Vector3d>& directions);

// The same for the rays through pixel_a of camera a and pixel_b of camera b (stored-image
// pixels; distortion removed by Camera::RayDirection).
RayIntersection IntersectPixels(const Camera& a, const Eigen::Vector2d& pixel_a, const Camera& b,
                                const Eigen::Vector2d& pixel_b);

}  // namespace meshcap

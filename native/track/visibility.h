// Visibility of a triangulated correspondence against the subject's visual hull: a point seen by
// a camera has nothing of the subject between it and that camera. A wrong match that still lies
// on its epipolar line (epipolar-guided matching finds many) triangulates to a point inside the
// body, behind the visible surface: the hull, which contains the body, then covers the ray in
// front of it.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "camera/camera.h"

namespace meshcap {

// True when some point of the segment from `point` towards `camera`'s centre, at distances
// [slack, reach] from `point` (sampled every `step`) [m], projects into every silhouette of
// `masks` (one CV_8UC1 per camera of `cameras`, non-zero = subject), i.e. lies in the visual
// hull. A sample outside a camera's image (or behind it) is outside the hull: the subject is
// in every view of a capture, and near the cameras the other views do not see the ray. An empty
// mask does not constrain.
bool HullInFront(const Eigen::Vector3d& point, const Camera& camera,
                 const std::vector<Camera>& cameras, const std::vector<cv::Mat>& masks,
                 double slack, double reach, double step);

}  // namespace meshcap

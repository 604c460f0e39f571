// Synthetic cameras for the GoogleTest suites.
#pragma once

#include <Eigen/Geometry>

#include "camera/camera.h"

namespace meshcap::testing {

// Points *camera (R, t) from `centre` at `target`, world Z up (image y down); K and size are
// left to the caller.
inline void LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target, Camera* camera) {
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  camera->R.row(0) = x.transpose();
  camera->R.row(1) = y.transpose();
  camera->R.row(2) = z.transpose();
  camera->t = -camera->R * centre;
}

}  // namespace meshcap::testing

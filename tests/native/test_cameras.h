// Synthetic cameras for the GoogleTest suites.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "camera/camera.h"
#include "camera/rasterize.h"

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

// Nine 320 px cameras on a ring of radius 3 m at heights -1, 0, +1 m, looking at the origin.
inline std::vector<Camera> RingOfNine() {
  std::vector<Camera> cameras;
  for (int k = 0; k < 9; ++k) {
    const double angle = 2 * M_PI * k / 9, height = (k % 3) - 1.0;
    Camera camera;
    camera.name = "cam" + std::to_string(k);
    camera.width = camera.height = 320;
    camera.K << 500, 0, 159.5, 0, 500, 159.5, 0, 0, 1;
    LookAt(Eigen::Vector3d(3 * std::cos(angle), 3 * std::sin(angle), height),
           Eigen::Vector3d::Zero(), &camera);
    cameras.push_back(camera);
  }
  return cameras;
}

// Every camera's silhouette of the mesh (V, F).
inline std::vector<cv::Mat> Render(const std::vector<Camera>& cameras, const Eigen::MatrixXd& V,
                                   const Eigen::MatrixXi& F) {
  std::vector<cv::Mat> masks;
  for (const Camera& camera : cameras) masks.push_back(RasterizeSilhouette(camera, V, F));
  return masks;
}

}  // namespace meshcap::testing

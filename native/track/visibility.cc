#include "track/visibility.h"

#include <cmath>

namespace meshcap {

bool HullInFront(const Eigen::Vector3d& point, const Camera& camera,
                 const std::vector<Camera>& cameras, const std::vector<cv::Mat>& masks,
                 double slack, double reach, double step) {
  const Eigen::Vector3d towards = camera.Center() - point;
  const double length = towards.norm();
  if (!(length > 0) || !(step > 0)) return false;
  const Eigen::Vector3d d = towards / length;
  const double end = std::min(reach, length);
  for (double s = slack; s <= end; s += step) {
    const Eigen::Vector3d x = point + s * d;
    bool inside = true;
    for (size_t k = 0; k < cameras.size() && inside; ++k) {
      const cv::Mat& mask = masks[k];
      if (mask.empty()) continue;
      Eigen::Vector2d pixel;
      if (!cameras[k].Project(x, &pixel)) {
        inside = false;
        break;
      }
      const int u = static_cast<int>(std::lround(pixel.x())),
                v = static_cast<int>(std::lround(pixel.y()));
      inside = u >= 0 && v >= 0 && u < mask.cols && v < mask.rows && mask.at<uint8_t>(v, u) != 0;
    }
    if (inside) return true;
  }
  return false;
}

}  // namespace meshcap

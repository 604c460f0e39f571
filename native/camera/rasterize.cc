#include "camera/rasterize.h"

#include <opencv2/imgproc.hpp>
#include <vector>

#include "util/error.h"

namespace meshcap {

namespace {
constexpr int kShiftBits = 8;  // sub-pixel precision of cv::fillConvexPoly
constexpr double kScale = 1 << kShiftBits;
}  // namespace

cv::Mat RasterizeSilhouette(const Camera& camera, const Eigen::MatrixXd& V,
                            const Eigen::MatrixXi& F) {
  if (V.cols() != 3 || F.cols() != 3) ThrowInvalid("RasterizeSilhouette: V and F must be n x 3");
  cv::Mat mask = cv::Mat::zeros(camera.height, camera.width, CV_8U);
  std::vector<cv::Point> projected(V.rows());
  std::vector<uint8_t> visible(V.rows(), 0);
  const double limit = 4.0 * std::max(camera.width, camera.height);  // keeps ints in range
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    Eigen::Vector2d pixel;
    if (!camera.Project(V.row(i).transpose(), &pixel)) continue;
    if (std::abs(pixel.x()) > limit || std::abs(pixel.y()) > limit) continue;
    projected[i] = cv::Point(static_cast<int>(std::lround(pixel.x() * kScale)),
                             static_cast<int>(std::lround(pixel.y() * kScale)));
    visible[i] = 1;
  }
  cv::Point triangle[3];
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const int v = F(f, k);
      if (v < 0 || v >= V.rows()) ThrowInvalid("RasterizeSilhouette: face ", f, " has vertex ", v);
      ok &= visible[v] != 0;
      triangle[k] = projected[v];
    }
    if (ok) cv::fillConvexPoly(mask, triangle, 3, cv::Scalar(255), cv::LINE_8, kShiftBits);
  }
  return mask;
}

double SilhouetteOverlap(const cv::Mat& model, const cv::Mat& silhouette) {
  if (model.size() != silhouette.size() || model.type() != CV_8U || silhouette.type() != CV_8U)
    ThrowInvalid("SilhouetteOverlap: expected two CV_8U masks of the same size");
  cv::Mat model_bin = model != 0, silhouette_bin = silhouette != 0, mismatch;
  cv::bitwise_xor(model_bin, silhouette_bin, mismatch);
  const double area = cv::countNonZero(silhouette_bin);
  const double wrong = cv::countNonZero(mismatch);
  if (area == 0) return wrong == 0 ? 1.0 : 0.0;
  return std::clamp(1.0 - wrong / area, 0.0, 1.0);
}

}  // namespace meshcap

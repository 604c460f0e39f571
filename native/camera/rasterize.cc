#include "camera/rasterize.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "util/error.h"

namespace meshcap {

namespace {

// Sets every pixel whose centre lies in the triangle (edges included, so triangles sharing an
// edge leave no gap). cv::fillConvexPoly also sets pixels its outline merely touches: about
// half a pixel too fat all round (~5% more area on the sample), which biased the overlap.
void FillTriangle(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                  cv::Mat* mask) {
  const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
  if (area == 0) return;
  const double sign = area > 0 ? 1.0 : -1.0;
  const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({a.x(), b.x(), c.x()})))),
            x1 = std::min(mask->cols - 1, static_cast<int>(std::floor(std::max({a.x(), b.x(), c.x()})))),
            y0 = std::max(0, static_cast<int>(std::ceil(std::min({a.y(), b.y(), c.y()})))),
            y1 = std::min(mask->rows - 1, static_cast<int>(std::floor(std::max({a.y(), b.y(), c.y()}))));
  // Edge functions, >= 0 inside for a counter-clockwise triangle (multiplied by sign).
  auto edge = [sign](const Eigen::Vector2d& p, const Eigen::Vector2d& q, double x, double y) {
    return sign * ((q.x() - p.x()) * (y - p.y()) - (q.y() - p.y()) * (x - p.x()));
  };
  for (int y = y0; y <= y1; ++y) {
    uint8_t* row = mask->ptr<uint8_t>(y);
    for (int x = x0; x <= x1; ++x)
      if (edge(a, b, x, y) >= 0 && edge(b, c, x, y) >= 0 && edge(c, a, x, y) >= 0) row[x] = 255;
  }
}

}  // namespace

cv::Mat RasterizeSilhouette(const Camera& camera, const Eigen::MatrixXd& V,
                            const Eigen::MatrixXi& F) {
  if (V.cols() != 3 || F.cols() != 3) ThrowInvalid("RasterizeSilhouette: V and F must be n x 3");
  cv::Mat mask = cv::Mat::zeros(camera.height, camera.width, CV_8U);
  std::vector<Eigen::Vector2d> projected(V.rows());
  std::vector<uint8_t> visible(V.rows(), 0);
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    Eigen::Vector2d pixel;
    if (!camera.Project(V.row(i).transpose(), &pixel) || !pixel.allFinite()) continue;
    projected[i] = pixel;
    visible[i] = 1;
  }
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const int v = F(f, k);
      if (v < 0 || v >= V.rows()) ThrowInvalid("RasterizeSilhouette: face ", f, " has vertex ", v);
      ok &= visible[v] != 0;
    }
    if (ok) FillTriangle(projected[F(f, 0)], projected[F(f, 1)], projected[F(f, 2)], &mask);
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

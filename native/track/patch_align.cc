#include "track/patch_align.h"

#include <Eigen/Dense>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "util/error.h"

namespace meshcap {
namespace {

// Bilinear sample; false outside [0, cols - 1] x [0, rows - 1].
bool Sample(const cv::Mat& image, float x, float y, float* value) {
  if (!(x >= 0 && y >= 0 && x <= image.cols - 1 && y <= image.rows - 1)) return false;
  const int x0 = std::min(static_cast<int>(x), image.cols - 2 < 0 ? 0 : image.cols - 2);
  const int y0 = std::min(static_cast<int>(y), image.rows - 2 < 0 ? 0 : image.rows - 2);
  const int x1 = std::min(x0 + 1, image.cols - 1), y1 = std::min(y0 + 1, image.rows - 1);
  const float fx = x - x0, fy = y - y0;
  const float* r0 = image.ptr<float>(y0);
  const float* r1 = image.ptr<float>(y1);
  *value = (r0[x0] * (1 - fx) + r0[x1] * fx) * (1 - fy) + (r1[x0] * (1 - fx) + r1[x1] * fx) * fy;
  return true;
}

}  // namespace

bool PatchAlignOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = "PatchAlignOptions." + message;
    return false;
  };
  if (radius < 1 || radius > 32) return fail("radius must be in [1, 32] px");
  if (iterations < 1 || iterations > 1000) return fail("iterations must be in [1, 1000]");
  if (!(max_shift_px > 0 && max_shift_px <= 100)) return fail("max_shift_px must be in (0, 100]");
  if (!(min_texture >= 0 && std::isfinite(min_texture))) return fail("min_texture must be >= 0");
  if (!(max_rms > 0)) return fail("max_rms must be > 0");
  if (!(min_mask_fraction >= 0 && min_mask_fraction <= 1))
    return fail("min_mask_fraction must be in [0, 1]");
  return true;
}

cv::Mat AlignmentImage(const cv::Mat& image, double sigma) {
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 1)
    grey = image;
  else
    ThrowInvalid("AlignmentImage: expected 1 or 3 channels, got ", image.channels());
  cv::Mat out;
  grey.convertTo(out, CV_32F);
  if (sigma > 0) cv::GaussianBlur(out, out, cv::Size(), sigma, sigma, cv::BORDER_REPLICATE);
  return out;
}

PatchTemplate MakePatchTemplate(const cv::Mat& reference, const cv::Mat& reference_mask,
                                const Eigen::Vector2f& reference_point,
                                const PatchAlignOptions& options) {
  PatchTemplate patch;
  if (reference.type() != CV_32FC1) ThrowInvalid("MakePatchTemplate: image must be CV_32FC1");
  if (!reference_mask.empty() &&
      (reference_mask.type() != CV_8UC1 || reference_mask.size() != reference.size()))
    ThrowInvalid("MakePatchTemplate: the mask must be CV_8UC1 of the image's size");
  const int r = options.radius;
  patch.window = (2 * r + 1) * (2 * r + 1);
  if (!reference_point.allFinite()) return patch;
  patch.texels.reserve(patch.window);
  for (int dy = -r; dy <= r; ++dy) {
    for (int dx = -r; dx <= r; ++dx) {
      const float x = reference_point.x() + dx, y = reference_point.y() + dy;
      // The texel and its 8 neighbours in the mask: bilinear samples and gradients at the
      // outline would mix in the background.
      if (!reference_mask.empty()) {
        const int ix = static_cast<int>(std::lround(x)), iy = static_cast<int>(std::lround(y));
        bool inside =
            ix >= 1 && iy >= 1 && ix + 1 < reference_mask.cols && iy + 1 < reference_mask.rows;
        for (int my = -1; inside && my <= 1; ++my)
          for (int mx = -1; inside && mx <= 1; ++mx)
            inside = reference_mask.at<uint8_t>(iy + my, ix + mx) != 0;
        if (!inside) continue;
      }
      float v, xp, xm, yp, ym;
      if (!Sample(reference, x, y, &v) || !Sample(reference, x + 0.5f, y, &xp) ||
          !Sample(reference, x - 0.5f, y, &xm) || !Sample(reference, x, y + 0.5f, &yp) ||
          !Sample(reference, x, y - 0.5f, &ym))
        continue;
      patch.texels.push_back({static_cast<float>(dx), static_cast<float>(dy), v, xp - xm, yp - ym});
    }
  }
  if (patch.texels.size() < options.min_mask_fraction * patch.window || patch.texels.size() < 3)
    return patch;
  Eigen::Matrix2d structure = Eigen::Matrix2d::Zero();
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (const PatchTemplate::Texel& t : patch.texels) {
    structure(0, 0) += t.gx * t.gx;
    structure(0, 1) += t.gx * t.gy;
    structure(1, 1) += t.gy * t.gy;
    const Eigen::Vector3d J(t.gx, t.gy, -1.0);
    H += J * J.transpose();
  }
  structure(1, 0) = structure(0, 1);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(structure);
  patch.min_texture = eigen.eigenvalues()(0) / static_cast<double>(patch.texels.size());
  if (patch.min_texture < options.min_texture) return patch;
  // With the template's gradient the Hessian is constant (inverse compositional, translation).
  patch.h_inverse = H.inverse();
  patch.usable = patch.h_inverse.allFinite();
  return patch;
}

PatchAlignResult AlignTemplate(const PatchTemplate& patch, const cv::Mat& target,
                               const Eigen::Vector2f& guess, const PatchAlignOptions& options) {
  PatchAlignResult result;
  result.min_texture = patch.min_texture;
  if (target.type() != CV_32FC1) ThrowInvalid("AlignTemplate: image must be CV_32FC1");
  if (!patch.usable || !guess.allFinite()) return result;
  const double min_used = std::max(3.0, options.min_mask_fraction * patch.window);
  Eigen::Vector2d p = guess.cast<double>();
  double bias = 0;
  // Gauss-Newton on (shift, brightness offset); the last pass only measures the residual.
  for (int iteration = 0; iteration <= options.iterations; ++iteration) {
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    double sum_squares = 0;
    int used = 0;
    for (const PatchTemplate::Texel& t : patch.texels) {
      float v;
      if (!Sample(target, static_cast<float>(p.x() + t.dx), static_cast<float>(p.y() + t.dy), &v))
        continue;
      const double e = v - t.value - bias;
      g += Eigen::Vector3d(t.gx, t.gy, -1.0) * e;
      sum_squares += e * e;
      ++used;
    }
    if (used < min_used) return result;
    result.rms = std::sqrt(sum_squares / used);
    if (iteration == options.iterations) break;
    const Eigen::Vector3d step = -patch.h_inverse * g;
    p += step.head<2>();
    bias += step(2);
    result.iterations = iteration + 1;
    if (!p.allFinite() || (p - guess.cast<double>()).norm() > options.max_shift_px) {
      result.rms = NAN;
      return result;
    }
    if (step.head<2>().norm() < 0.01) iteration = options.iterations - 1;  // one residual pass
  }
  result.point = p.cast<float>();
  result.ok = result.rms <= options.max_rms;
  return result;
}

PatchAlignResult AlignPatch(const cv::Mat& reference, const cv::Mat& reference_mask,
                            const Eigen::Vector2f& reference_point, const cv::Mat& target,
                            const Eigen::Vector2f& guess, const PatchAlignOptions& options) {
  return AlignTemplate(MakePatchTemplate(reference, reference_mask, reference_point, options),
                       target, guess, options);
}

PatchAlignResult AlignOnLine(const cv::Mat& reference, const cv::Mat& reference_mask,
                             const Eigen::Vector2f& reference_point, const cv::Mat& target,
                             const Eigen::Vector2f& guess, const Eigen::Vector2f& line_point,
                             const Eigen::Vector2f& line_direction,
                             const PatchAlignOptions& options) {
  PatchAlignResult result =
      AlignPatch(reference, reference_mask, reference_point, target, guess, options);
  const float norm = line_direction.norm();
  if (!result.ok || !(norm > 0)) {
    result.ok = false;
    return result;
  }
  const Eigen::Vector2f d = line_direction / norm;
  result.point = line_point + d * d.dot(result.point - line_point);
  result.ok = (result.point - guess).norm() <= options.max_shift_px;
  return result;
}

}  // namespace meshcap

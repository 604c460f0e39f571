// Sub-pixel refinement of a tracked pixel by aligning a small patch (Lucas-Kanade, inverse
// compositional, translation plus a brightness offset).
//
// Why: the dense flow is regularised, so it follows a single pixel with a lag (on the 320 px
// sample the flow moves tracks by 0.90 of the true image motion, -0.22 px median per 2-4 px
// step) and, near the outline, smooths the subject's motion into the background's. A window of
// the subject's own pixels aligned locally has neither coupling (but more noise: see
// docs/track_drift.md).
//
// Conventions: pixel centres at integer coordinates (SPEC section 2); images CV_32FC1 (grey
// levels, any scale); masks CV_8UC1, non-zero = pixels that move with the point.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace meshcap {

struct PatchAlignOptions {
  // Half size of the square window: (2 radius + 1)^2 pixels [px]. Default 4.
  int radius = 4;
  // Gauss-Newton iterations at most; stops earlier when a step is below 0.01 px. Default 15.
  int iterations = 15;
  // The refined pixel may move at most this far from the guess, else the guess is kept [px].
  // Default 1.5.
  double max_shift_px = 1.5;
  // Smallest eigenvalue of the window's structure tensor (sum of w g g^T over the window, per
  // window pixel) below which the window is too flat to align [grey levels^2 / px^2].
  // Default 0.5 (8-bit grey levels; 4 leaves 40% of the sample's windows out).
  double min_texture = 0.5;
  // RMS residual after alignment above which the match is rejected [grey levels]. Default 12.
  double max_rms = 12.0;
  // Fewer masked window pixels than this fraction of the window: not refined. Default 0.5.
  double min_mask_fraction = 0.5;

  bool Check(std::string* error) const;
};

struct PatchAlignResult {
  Eigen::Vector2f point = Eigen::Vector2f::Constant(NAN);  // refined pixel in `target`
  bool ok = false;         // false: flat window, too few mask pixels, diverged or too far
  double rms = NAN;        // RMS residual at the end [grey levels]
  double min_texture = 0;  // the window's smallest structure-tensor eigenvalue per pixel
  int iterations = 0;
};

// A reference window prepared once (texels, gradients, Gauss-Newton matrix), so that a track can
// be aligned against its first frame at every later frame without that frame's image.
struct PatchTemplate {
  struct Texel {
    float dx, dy, value, gx, gy;  // offset from the point [px], grey level, gradient
  };
  std::vector<Texel> texels;
  Eigen::Matrix3d h_inverse = Eigen::Matrix3d::Zero();
  double min_texture = 0;  // smallest structure-tensor eigenvalue per texel
  int window = 0;          // (2 radius + 1)^2
  bool usable = false;     // enough texels and texture (PatchAlignOptions)
};

PatchTemplate MakePatchTemplate(const cv::Mat& reference, const cv::Mat& reference_mask,
                                const Eigen::Vector2f& reference_point,
                                const PatchAlignOptions& options);

// Aligns a prepared template in `target` starting from `guess` (see AlignPatch).
PatchAlignResult AlignTemplate(const PatchTemplate& patch, const cv::Mat& target,
                               const Eigen::Vector2f& guess, const PatchAlignOptions& options);

// Finds p near `guess` such that target(p + x) ~= reference(reference_point + x) + b over the
// window x (pixels with reference_mask non-zero at reference_point + x, or all when the mask is
// empty). Sampling is bilinear; window pixels outside either image are left out.
PatchAlignResult AlignPatch(const cv::Mat& reference, const cv::Mat& reference_mask,
                            const Eigen::Vector2f& reference_point, const cv::Mat& target,
                            const Eigen::Vector2f& guess, const PatchAlignOptions& options);

// Cross-view refinement: aligns the window of `reference` around `reference_point` in `target`
// starting from `guess`, then keeps only the move along the line through `line_point` with
// direction `line_direction` (the epipolar line of reference_point): the result is the point of
// that line nearest to the aligned pixel. Matching the second camera's pixel to the first one's
// makes both rays meet on the surface point the first pixel sees; two detections that each
// lean towards their own camera (SIFT on a curved surface) meet behind it instead.
PatchAlignResult AlignOnLine(const cv::Mat& reference, const cv::Mat& reference_mask,
                             const Eigen::Vector2f& reference_point, const cv::Mat& target,
                             const Eigen::Vector2f& guess, const Eigen::Vector2f& line_point,
                             const Eigen::Vector2f& line_direction,
                             const PatchAlignOptions& options);

// Grey CV_32FC1 of a CV_8UC1/CV_8UC3 (BGR) image, Gaussian-smoothed with `sigma` [px] (0: none):
// the input AlignPatch expects.
cv::Mat AlignmentImage(const cv::Mat& image, double sigma);

}  // namespace meshcap

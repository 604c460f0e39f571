// Dense optical flow (paper section 4: every pixel of every camera is tracked through time with
// the warping method of Brox, Bruhn, Papenberg, Weickert, ECCV 2004).
//
// Conventions: images are H x W; a flow is an H x W CV_32FC2 matrix u with u(y, x) = (dx, dy) in
// pixels, x right and y down, mapping image a to image b: a(x) ~ b(x + u(x)). The centre of the
// top-left pixel is (0, 0).
//
// Backends:
//   kBrox  written here: grey-value + gradient constancy with the robust penaliser
//          Psi(s^2) = sqrt(s^2 + eps^2) on the data terms and on the flow-driven smoothness,
//          coarse-to-fine warping with reduction factor eta, nested fixed-point iterations, each
//          linear system solved by red-black SOR. Colour images use every channel in the data
//          term. Runs on all OpenCV worker threads (cv::parallel_for_). Its buffers are kept
//          per calling thread between calls (about 70 floats per pixel of the largest image seen
//          for colour), so that a sequence of frame pairs does not re-allocate them.
//   kFast  OpenCV's DIS (Kroeger et al., ECCV 2016) on grey at quarter resolution, then one
//          warp per level of the kBrox model on a three-level pyramid up to full resolution,
//          built while DIS runs; each level is solved as two overlapping row bands, one per
//          thread.
//          Images with a side below 16 px, too small for DIS, use kBrox.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

namespace meshcap {

enum class FlowBackend { kBrox, kFast };

// "brox" / "fast"; ParseFlowBackend throws std::invalid_argument naming the value.
const char* FlowBackendName(FlowBackend backend);
FlowBackend ParseFlowBackend(const std::string& name);

struct FlowOptions {
  FlowBackend backend = FlowBackend::kFast;

  // ---- kBrox. Intensities are in grey levels (0..255, whatever the input type), flow in pixels.
  // Smoothness weight (dimensionless with the normalised data term; larger = smoother flow).
  double alpha = 8.0;
  // Weight of the gradient-constancy term relative to the grey-value term (dimensionless).
  double gamma = 8.0;
  // Pyramid reduction factor between levels, 0.5 < eta < 1 (paper: 0.95; smaller = faster).
  double eta = 0.65;
  // Coarsest level: the pyramid stops before the smaller image side drops below this [px].
  int min_size = 16;
  // Warps (outer fixed-point iterations) per pyramid level.
  int outer_iterations = 3;
  // Inner fixed-point iterations per warp (re-linearised robust weights).
  int inner_iterations = 2;
  // Red-black SOR sweeps per inner iteration.
  int sor_iterations = 10;
  // SOR relaxation factor, 0 < omega < 2.
  double omega = 1.8;
  // eps of the robust penaliser Psi(s^2) = sqrt(s^2 + eps^2), data and smoothness alike
  // (units of the residual: pixels with the normalised data term).
  double epsilon = 0.01;
  // Gaussian pre-smoothing of both input images, standard deviation [px]; 0 disables.
  double sigma = 0.6;
  // Data-term normalisation (Zimmer et al., IJCV 2011): each constraint is divided by
  // |gradient|^2 + zeta^2 so that it measures a displacement in pixels [grey levels / px];
  // 0 disables (plain Brox data term).
  double zeta = 0.5;
  // Image-driven damping of the smoothness weight, alpha * exp(-edge_kappa * |grad a|) with the
  // gradient in grey levels per pixel [1 / grey level]; 0 disables (pure flow-driven term).
  double edge_kappa = 0.04;
  // Median filter of the flow after every warp (Sun et al., CVPR 2010): 0 off, 3 or 5 [px].
  int median_size = 5;

  // ---- kFast (cv::DISOpticalFlow; grey input), tuned on the Middlebury pairs for speed.
  // DIS preset the fields below start from: 0 ultrafast, 1 fast, 2 medium.
  int dis_preset = 0;
  // Finest pyramid scale DIS computes (0 = full resolution); -1 keeps the preset's.
  int dis_finest_scale = 2;
  // Patch size and stride [px]; -1 keeps the preset's.
  int dis_patch_size = 8;
  int dis_patch_stride = 5;
  // Gradient-descent iterations per patch; -1 keeps the preset's.
  int dis_gradient_iterations = 8;
  // DIS's own variational refinement iterations per scale (0 disables it; the kBrox refinement
  // below does better for the time).
  int dis_refinement_iterations = 0;
  // Variational refinement weights: smoothness, colour constancy, gradient constancy.
  double dis_refinement_alpha = 20.0;
  double dis_refinement_delta = 5.0;
  double dis_refinement_gamma = 10.0;
  // After DIS, this many warps per level of the kBrox model (gamma, epsilon, zeta, edge_kappa,
  // sigma as above; alpha, eta, omega its own below) on a short pyramid from
  // fast_brox_coarsest up to full resolution; 0 = DIS alone.
  int fast_brox_warps = 1;
  // Red-black SOR sweeps per warp of that refinement (one fixed-point iteration per warp), at
  // full resolution and on the coarser levels (cheap there, and they carry the flow further).
  int fast_brox_sor_iterations = 3;
  int fast_brox_coarse_sor_iterations = 9;
  // Coarsest scale of that refinement's pyramid, in (0, 1]: 1 refines at full resolution only;
  // smaller values start on coarser levels, where DIS's quarter-resolution flow is still good.
  double fast_brox_coarsest = 0.2;
  // Smoothness weight, pyramid factor (0.5 < eta < 1) and SOR relaxation of that refinement
  // (a few sweeps converge further with less smoothing and more relaxation than kBrox's).
  double fast_brox_alpha = 8.0;
  double fast_brox_eta = 0.55;
  double fast_brox_omega = 1.8;
  // Refine on all colour channels (true) or on grey (false, about twice as fast).
  bool fast_brox_colour = false;
  // Each level of that refinement as two row bands, one per thread, overlapping by this many
  // rows [px] and joined once per level; 0 solves each level whole (its passes split over the
  // threads one by one: exact, but at ~10 ms a pair the hand-offs eat the second core).
  int fast_split_overlap = 12;

  // Returns false and says why (naming the field) when a value is out of range or not finite.
  bool Check(std::string* error) const;
};

// Sets a numeric field of FlowOptions by its C++ name ("alpha", "outer_iterations", ...), as the
// CLI's --set and the Python keyword arguments do. Throws std::invalid_argument naming the field
// when there is no such field or an integer field gets a fractional value (no range check here:
// that is Check's job).
void SetFlowOption(FlowOptions* options, const std::string& name, double value);
// Every numeric field SetFlowOption takes, by that name, with its value in `options`
// (fast_brox_colour as 0 or 1).
std::vector<std::pair<std::string, double>> FlowOptionValues(const FlowOptions& options);

// a, b: same size, non-empty, CV_8UC1 / CV_8UC3 or CV_32FC1 / CV_32FC3 (floats in 0..255).
// Colour images use all channels in the kBrox data term (kFast works on grey).
// Returns the H x W CV_32FC2 flow u from a to b, a(x) ~ b(x + u(x)).
// Throws std::invalid_argument for images of different sizes or types, empty images, an
// unsupported type, or options that fail Check (message names the field).
cv::Mat ComputeFlow(const cv::Mat& a, const cv::Mat& b, const FlowOptions& options);

// A copy of `image` (any type ComputeFlow takes) with every pixel where `silhouette` (CV_8UC1,
// same size) is zero set to grey level 128. Flow between two such images of a moving subject
// (each masked by its own frame's silhouette) is not pulled towards the static background's
// zero motion near the outline: the flat grey carries no data term, so the smoothness there
// follows the subject. Throws std::invalid_argument for a mask of the wrong size or type.
cv::Mat SubjectOnly(const cv::Mat& image, const cv::Mat& silhouette);

struct FlowValidityOptions {
  // Forward-backward consistency: |u_ab(x) + u_ba(x + u_ab(x))| must not exceed this [px].
  double max_fb_error = 1.0;
  // The paper's warp test: |a(x) - b(x + u_ab(x))| must not exceed this [grey levels]; for
  // colour, the largest channel difference counts.
  double max_warp_error = 25.0;
  bool Check(std::string* error) const;
};

// forward: flow a -> b, backward: flow b -> a (CV_32FC2, size of a and b); a, b as for
// ComputeFlow; silhouette_b: optional CV_8UC1 mask of b (non-zero = subject), same size.
// Returns a CV_8UC1 mask, 255 where the pixel of a is valid: x + u(x) lies inside b (and inside
// silhouette_b, if given, at the nearest pixel), the forward-backward check and the warp test
// pass (b and the backward flow sampled bilinearly). Non-finite flow is invalid.
// Throws std::invalid_argument for mismatched sizes or types and bad options.
cv::Mat FlowValidityMask(const cv::Mat& forward, const cv::Mat& backward, const cv::Mat& a,
                         const cv::Mat& b, const FlowValidityOptions& options,
                         const cv::Mat& silhouette_b = cv::Mat());

}  // namespace meshcap

// Silhouettes by colour-based background subtraction (paper section 3, step 1).
//
// Each pixel of a frame is compared with the camera's background (its clean plate, or a
// per-pixel temporal median of the video when there is none) in a colour model that separates
// brightness from chromaticity (Horprasert et al. 1999): with I the frame colour and B the
// background colour (8-bit BGR vectors),
//   brightness   a  = (I . B) / |B|^2          1 for the background, < 1 in a shadow
//   chromaticity cd = |I - a B| / |B|          0 when I is a scaled copy of B
// A pixel is subject when it differs from B by more than the noise floor AND either its
// chromaticity changed (cd > chroma_threshold) or its brightness is outside what a shadow or a
// highlight does to a surface ([shadow_min_brightness, highlight_max_brightness]). Soft shadows
// on the floor (darker, same chromaticity) are therefore background. Then: morphological
// opening and closing, the subject's connected component(s) are kept (the largest and any other
// large enough), holes are filled.
//
// Then, with every camera of the frame together, pixels near the floor that the other cameras'
// visual hull says are subject are added (silhouette/multiview.h).
//
// When the capture has masks/<camera>/, those masks are returned instead.
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "io/capture.h"
#include "io/frame_reader.h"

namespace meshcap {

struct SilhouetteOptions {
  // --- colour model (intensities in 8-bit units, 0..255 per channel) ---
  // Gaussian pre-blur of frame and background, sigma in pixels. It tames sensor noise but
  // spreads the subject's outline outward (on the sample it costs 0.05 IoU at sigma 1). 0
  // disables. Default 0.
  double blur_sigma = 0.0;
  // Noise floor: a pixel whose Euclidean BGR distance to the background is below this is
  // background, whatever its chromaticity. 8-bit units, default 14.
  double min_difference = 14.0;
  // Chromaticity distortion |I - aB| / |B| above which a pixel is subject. Dimensionless (about
  // the sine of the angle between the colour vectors; sensor noise stays below 0.015), default
  // 0.02.
  double chroma_threshold = 0.02;
  // Brightness ratio a below which a pixel is too dark to be a shadow (subject). Contact shadows
  // under the feet reach 0.5. Default 0.4.
  double shadow_min_brightness = 0.4;
  // Brightness ratio a above which a pixel is too bright to be the background (subject): a
  // studio's lights do not brighten the floor, so only noise (covered by min_difference) does.
  // Default 1.03.
  double highlight_max_brightness = 1.03;

  // Chromaticity distortion above which a pixel is subject when measured on colours averaged
  // over a 3x3 box (at 320, scaled): averaging nine pixels cuts the noise threefold, so a
  // threshold well under chroma_threshold finds faintly tinted surfaces (the shaded undersides
  // of the sample's limbs) that the per-pixel test leaves for the floor. Its detections are
  // eroded by the box's radius, the brightness limit is 1 + 1.5 x this, and the noise floor
  // half of min_difference. Used only with a plate: an estimated background errs by more than
  // this. 0 disables. Default 0.007 (on the sample: worst camera IoU 0.907 -> 0.917).
  double averaged_chroma_threshold = 0.007;

  // --- boundary (sub-pixel) refinement ---
  // Pixels within this distance of the silhouette's outline are re-decided by their coverage:
  // alpha = (I - B) . (F - B) / |F - B|^2 with F the mean colour of the subject's interior nearby;
  // subject when alpha >= boundary_alpha. Mixed pixels at the outline otherwise go to the subject
  // as soon as they differ from the background by the noise floor. Pixels (at 320, scaled), 0
  // disables. Default 1.
  int boundary_band = 1;
  // Coverage above which an outline pixel is subject. 0.5 is the geometric rule; slightly more
  // compensates for the outward spread of the pixel filter (renders) or lens blur. Default 0.6.
  double boundary_alpha = 0.6;
  // Half size of the window whose interior pixels give F, pixels (at 320, scaled). Default 2.
  int boundary_window = 2;

  // --- outline smoothing (after the boundary refinement) ---
  // The outline's pixel decisions are noisy (sensor or render noise, JPEG): each one alone
  // errs on about a third of the outline pixels even when the mask is otherwise exact. The
  // mask is Gaussian-smoothed with this sigma and re-thresholded at outline_level, which
  // averages the decisions along the outline (a straight edge stays where it is, noise and
  // one-pixel notches and bumps go). Pixels (at 320, scaled as the clean-up radii), 0 disables.
  // Default 1 (on the sample: mean IoU 0.922 -> 0.930 with plates).
  double outline_sigma = 1.0;
  // Level of the smoothed mask (0..1) above which a pixel is subject. Above 0.5 moves the
  // outline inward by a fraction of a pixel (0.25 px at the defaults), against the outward
  // spread of mixed outline pixels (taken for subject as soon as they differ from the
  // background); at other resolutions the level is adjusted so that the move stays that many
  // pixels (the mixed pixels stay one pixel wide). Default 0.6.
  double outline_level = 0.6;

  // --- clean-up (radii in pixels of a 320-pixel image, see scale_with_resolution) ---
  // Radius of the opening that removes isolated specks, pixels. 0 disables; specks are also
  // dropped by the component selection, and opening erodes thin limbs. Default 0.
  int open_radius = 0;
  // Radius of the closing that bridges small gaps in the subject, pixels. 0 disables. Default 1.
  int close_radius = 1;
  // Scale open/close radii with the image size, relative to 320 pixels on the longer side
  // (radius * max(w, h) / 320, rounded). Default true.
  bool scale_with_resolution = true;
  // A connected component other than the largest is kept when its area is at least this fraction
  // of the largest one's (e.g. a hand separated from the body by an occluder). Default 0.05.
  double min_component_fraction = 0.05;
  // ... and at least this fraction of the image area (specks never count). Default 0.0002.
  double min_component_area = 0.0002;
  // Holes (background regions not connected to the image border) smaller than this fraction of
  // the subject's area are filled; larger ones (the gap between the legs, or between an arm and
  // the body) stay. Default 0.005.
  double max_hole_fraction = 0.005;
  // A silhouette smaller than this fraction of the image area is reported empty (a warning for
  // that camera and frame; the mask returned is all zero). Default 0.0005.
  double min_silhouette_area = 0.0005;

  // --- multi-view recovery (silhouette/multiview.h; needs all of a frame's cameras) ---
  // A pixel outside a camera's silhouette is added when its viewing ray runs at least this far
  // inside the visual hull of the other cameras' silhouettes, within the lowest
  // multiview_band of the subject's height: the soles and shaded insteps that have the floor's
  // colour. Metres, 0 disables. Default 0.04 (on the sample: 2 cm adds three times the wrong
  // pixels for 40 % more found).
  double multiview_depth = 0.04;
  // Fraction of the subject's height (its visual hull's, from the floor up) where pixels are
  // recovered. Default 0.2.
  double multiview_band = 0.2;

  // --- background estimation (cameras without a clean plate) ---
  // Number of frames, evenly spaced over the capture, whose per-pixel median is the background.
  // Default 25.
  int background_samples = 25;
  // Re-estimates after excluding each sample's (dilated) silhouette from the median, so a
  // subject that stands still part of the time leaves the estimate; pixels never seen free
  // enough (see background_min_free), and whatever the moving parts enclose, are filled from
  // the background around them. Passes, default 5 (on the sample, mean IoU 0.63 with none, 0.79
  // after one pass, 0.88 after three, 0.905 after five).
  int background_refine_passes = 5;
  // Dilation of the silhouettes excluded in a refinement pass, pixels at 320 (scaled as above).
  // Default 3.
  int background_refine_dilation = 3;
  // Quantile of a pixel's free samples taken for its background in the refinement passes. Above
  // the median: a foot's contact shadow, present while the foot stands, is darker than the floor
  // and should not become the background. Default 0.65.
  double background_quantile = 0.65;
  // Fraction of the samples in which a pixel must be seen free (outside every dilated
  // silhouette) for its own samples to be trusted; otherwise it is filled from the free
  // background around it (FillAlongStructure): a few free samples may still hold a shadow or
  // a missed limb, the fill along the background's structure is the better guess. Default 0.6
  // (on the sample, worst camera IoU 0.898 at 0.4, 0.906-0.913 from 0.5 to 0.7).
  double background_min_free = 0.6;

  bool Check(std::string* error) const;
};

// The background one camera's frames are compared with, precomputed once (the blur and the
// per-pixel reciprocals), so that each frame is a single pass over its pixels.
struct BackgroundModel {
  cv::Mat colour;    // CV_32FC3 blurred background, BGR
  cv::Mat inv_norm2;  // CV_32F 1 / |B|^2 (|B| clamped below at 1)
  // colour box-averaged for SilhouetteOptions::averaged_chroma_threshold (empty when it is 0),
  // and its 1 / |B|^2
  cv::Mat averaged, averaged_inv_norm2;
  bool estimated = false;  // true when estimated from the video (no plate)
};

// Precomputes the model of a BGR plate (CV_8UC3).
BackgroundModel MakeBackgroundModel(const cv::Mat& plate, const SilhouetteOptions& options);

// Per-pixel, per-channel median of `frames` (CV_8UC3, all the same size); pixels where a
// `exclude` mask (CV_8U, same size, may be empty) is non-zero are left out of that frame's vote;
// a pixel excluded in every frame takes `fallback` (CV_8UC3) or, when that is empty, the plain
// median.
cv::Mat TemporalMedian(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& exclude,
                       const cv::Mat& fallback);

// `image` (CV_8UC3) with the pixels where `known` (CV_8U, same size) is zero filled smoothly from
// the known ones around them (push-pull over an image pyramid). All unknown: returned as is.
cv::Mat FillUnknown(const cv::Mat& image, const cv::Mat& known);

// As FillUnknown, but each unknown pixel is interpolated along its row and its column between
// the known pixels that end its run, the two weighted by how well their ends agree: a straight
// edge of the background (a horizon) crossing the unknown region is continued rather than
// blurred. Pixels whose row and column both reach the image's edge take FillUnknown's value.
cv::Mat FillAlongStructure(const cv::Mat& image, const cv::Mat& known);

// As TemporalMedian, with the given quantile (0.5: the median) of each pixel's unexcluded values.
cv::Mat TemporalQuantile(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& exclude,
                         const cv::Mat& fallback, double quantile);

// Raw per-pixel classification of one frame against a background model: CV_8U, 255 = subject.
cv::Mat ClassifyPixels(const cv::Mat& frame, const BackgroundModel& background,
                       const SilhouetteOptions& options);

// Morphological clean-up, component selection and hole filling of a raw CV_8U 0/255 mask.
cv::Mat CleanSilhouette(const cv::Mat& raw, const SilhouetteOptions& options);

// Re-decides the pixels near the outline of `mask` (CV_8U 0/255, modified in place) by their
// coverage (see SilhouetteOptions::boundary_band).
void RefineBoundary(const cv::Mat& frame, const BackgroundModel& background,
                    const SilhouetteOptions& options, cv::Mat* mask);

// Gaussian smoothing and re-thresholding of the outline of `mask` (CV_8U 0/255, modified in
// place), see SilhouetteOptions::outline_sigma.
void SmoothOutline(const SilhouetteOptions& options, cv::Mat* mask);

// Background subtraction of one BGR frame: ClassifyPixels, CleanSilhouette, RefineBoundary,
// SmoothOutline.
cv::Mat ComputeSilhouette(const cv::Mat& frame, const BackgroundModel& background,
                          const SilhouetteOptions& options);

// Intersection over union of two CV_8U masks (non-zero = subject); 1 when both are empty.
double MaskIoU(const cv::Mat& a, const cv::Mat& b);

// Silhouettes of a capture, per camera and frame. Thread-safe: several threads may compute
// different (or the same) cameras at once; each camera's background model is built on first
// use (plate, or estimated from the video when the camera has no plate). Cameras with masks in
// the capture return those masks.
class SilhouetteExtractor {
 public:
  // `capture` and `reader` must outlive the extractor. Throws std::invalid_argument for bad
  // options.
  SilhouetteExtractor(const Capture& capture, FrameReader& reader,
                      SilhouetteOptions options = {});

  // CV_8U, 255 = subject, height x width of the camera. An empty silhouette is all zero and
  // adds a warning naming the camera and frame (it does not throw). Invalid input (unreadable
  // frame, wrong size) throws std::invalid_argument naming file, camera and frame.
  cv::Mat Compute(int camera, int frame);
  // Every camera's silhouette of a frame, computed in parallel. Call it outside parallel loops
  // (OpenCV runs a nested loop serially): it is the fast way through a capture frame by frame.
  std::vector<cv::Mat> ComputeFrame(int frame);

  // Where the camera's silhouettes come from: "masks", "plate" or "estimated".
  std::string Source(int camera) const;
  // The background model of a camera (built on first use); for cameras with masks, the plate
  // or estimate is still built so that it can be inspected.
  const BackgroundModel& Background(int camera);

  // Warnings so far (empty silhouettes, once per camera and frame), in the order they occurred.
  std::vector<std::string> warnings() const;
  const SilhouetteOptions& options() const { return options_; }
  const Capture& capture() const { return capture_; }
  FrameReader& reader() { return reader_; }

 private:
  struct PerCamera {
    std::once_flag once;
    BackgroundModel model;
  };
  // One frame's silhouettes of every camera, computed together for the multi-view recovery.
  struct PerFrame {
    std::once_flag once;
    std::vector<cv::Mat> silhouettes;
  };
  BackgroundModel EstimateBackground(int camera);
  cv::Mat ComputeOne(int camera, int frame);
  // work(camera) for every camera in parallel; after all ran, the exception of the lowest
  // camera that threw is rethrown.
  void ForEachCamera(const std::function<void(int)>& work);
  // Whether a frame's cameras are computed together (the multi-view recovery is on).
  bool Recovers() const;
  // Source(camera) and the frame's range; throws std::invalid_argument naming them.
  void CheckRequest(int camera, int frame);
  // Every camera's silhouette of a frame with the recovery, computed once (call_once).
  std::shared_ptr<const PerFrame> Recovered(int frame);
  void WarnIfEmpty(int camera, int frame, const cv::Mat& silhouette);
  std::shared_ptr<PerFrame> Frame(int frame);

  const Capture& capture_;
  FrameReader& reader_;
  SilhouetteOptions options_;
  std::vector<std::unique_ptr<PerCamera>> cameras_;
  // The 8 most recently used frames (callers go through a capture frame by frame, cameras in
  // parallel).
  std::mutex frames_mutex_;
  std::vector<std::pair<int, std::shared_ptr<PerFrame>>> frames_;
  mutable std::mutex warnings_mutex_;
  std::vector<std::string> warnings_;
  std::set<std::pair<int, int>> warned_;  // (camera, frame): each warned once
};

}  // namespace meshcap

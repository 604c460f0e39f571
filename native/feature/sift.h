// SIFT keypoints and descriptors per camera and frame (paper section 4, Fig. 2b), restricted to
// the subject: only keypoints inside the (slightly dilated) silhouette are kept.
//
// Conventions: pixel positions are in the stored (distorted) image, x right, y down, the centre
// of the top-left pixel at (0, 0). Lens distortion is removed later, where pixels become rays.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace meshcap {

struct FeatureOptions {
  // Most keypoints kept per camera and frame, the strongest first (cv::SIFT nfeatures);
  // 0 keeps all. Default 4000.
  int max_features = 4000;
  // Scale-space layers per octave (cv::SIFT nOctaveLayers). Default 3 (Lowe).
  int octave_layers = 3;
  // DoG contrast threshold (cv::SIFT contrastThreshold, on intensities scaled to 0..1, divided
  // by octave_layers inside OpenCV). Default 0.01: a quarter of OpenCV's 0.04, because clothing
  // is low-contrast and the matching tests remove the weak keypoints' wrong matches anyway.
  double contrast_threshold = 0.01;
  // Principal-curvature ratio above which edge-like keypoints are rejected (cv::SIFT
  // edgeThreshold, dimensionless). Default 10 (Lowe).
  double edge_threshold = 10.0;
  // Gaussian sigma of the base octave [px]. Default 1.6 (Lowe).
  double sigma = 1.6;
  // The silhouette is dilated by this radius before keypoints are kept [px]; keypoints whose
  // rounded position lies outside it are dropped. Default 3. Negative disables the mask.
  int mask_dilation_px = 3;

  // Extra keypoints: up to this many Shi-Tomasi corners per camera and frame (cv::
  // goodFeaturesToTrack, sub-pixel refined), each with an upright SIFT descriptor of size
  // corner_size_px, appended after the SIFT keypoints. The Cesium Man's smooth texture gives
  // few DoG extrema; corners of its texture are many more, and epipolar-guided matching
  // (MatchOptions::guided) tells them apart (640 px studio: about 1,200 corners per image beside
  // 400 SIFT keypoints). 0 = none (the paper's: SIFT only). Default 4000.
  int corners = 4000;
  // Smallest corner response kept, relative to the image's strongest (cv::goodFeaturesToTrack
  // qualityLevel, dimensionless). Default 0.001.
  double corner_quality = 0.001;
  // Smallest distance between two corners [px]. Default 3.
  double corner_min_distance_px = 3.0;
  // Descriptor size of a corner keypoint (cv::KeyPoint::size, the neighbourhood's diameter)
  // [px]. Default 12.
  double corner_size_px = 12.0;
  // Corners are taken only this far inside the silhouette: on the outline they are where the
  // subject meets the background, a different 3D point in every view [px]. Default 3.
  int corner_margin_px = 3;

  // Returns false and names the field when a value is out of range.
  bool Check(std::string* error) const;
};

// The keypoints of one image.
struct Features {
  // #L pixel positions of the keypoints (see conventions above).
  std::vector<Eigen::Vector2f> points;
  // #L keypoint sizes (diameter of the meaningful neighbourhood) [px].
  std::vector<float> sizes;
  // #L by 128 CV_32F SIFT descriptors, row i for points[i].
  cv::Mat descriptors;

  int size() const { return static_cast<int>(points.size()); }
};

// image: CV_8UC1 or CV_8UC3 (BGR); silhouette: CV_8UC1 of the same size, non-zero = subject, or
// empty for the whole image. Throws std::invalid_argument for bad types/sizes or options.
Features DetectFeatures(const cv::Mat& image, const cv::Mat& silhouette,
                        const FeatureOptions& options);

// The systematic offset of OpenCV's SIFT keypoints from the true blob centres, measured once on a
// synthetic Gaussian blob at a known sub-pixel position [px] (OpenCV 4.6 places them about
// (+0.25, +0.25) off, from how it doubles the image for its first octave). DetectFeatures
// subtracts it, so a keypoint is where the feature is in the pixel convention above.
Eigen::Vector2f SiftLocationBias();

// A compact binary form (for the on-disk cache). ReadFeatures throws std::invalid_argument naming
// the file when it is missing, truncated or not a feature file.
void WriteFeatures(const std::string& path, const Features& features);
Features ReadFeatures(const std::string& path);

}  // namespace meshcap

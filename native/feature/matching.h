// Cross-view SIFT matching (paper section 4, Fig. 2c): nearest neighbour in descriptor space with
// Lowe's distance-ratio test (T_MATCH), mutual best match, and the epipolar constraint of the
// calibrated pair.
//
// Conventions: "ideal" pixels are pixels of the undistorted pinhole image, K * (x/z, y/z, 1);
// the fundamental matrix F_ba maps an ideal pixel x_a of camera a to the epipolar line
// l_b = F_ba * x_a in camera b (x_b^T F_ba x_a = 0).
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "camera/camera.h"
#include "feature/sift.h"

namespace meshcap {

struct MatchOptions {
  // T_MATCH: a match is kept when (distance to the nearest descriptor) / (distance to the second
  // nearest) is below this (Euclidean distances, dimensionless; lower = stricter). Default 0.8
  // (Lowe's value): with the strict epipolar test below, 0.7 and 0.6 lost more right matches
  // than wrong ones on the sample (trajectory error is filtered later by confidence).
  double ratio = 0.8;
  // Keep a match only when each keypoint is the other's nearest neighbour. Default true.
  bool mutual = true;
  // Largest distance of either keypoint to the epipolar line of the other, after undistortion
  // [px]. Default 1.5.
  double max_epipolar_px = 1.5;
  // Camera pairs are matched only when the angle between their viewing directions towards the
  // subject (the point closest to all optical axes) is at most this [degrees]. Default 95.
  double max_pair_angle_deg = 95.0;
  // Epipolar-guided matching: for each keypoint of a, only the keypoints of b within
  // max_epipolar_px of its epipolar line compete (nearest, second nearest for T_MATCH, and the
  // mutual check among the keypoints of a whose lines pass near b's). With a single candidate
  // on the line, the nearest keypoint off the line stands in for the second nearest. Far more
  // right matches pass the ratio test than when the whole image competes (640 px studio: 19,145
  // correspondences instead of 1,469). Default true; false is the paper's matching (nearest
  // neighbour over the whole image, then the epipolar test).
  bool guided = true;

  bool Check(std::string* error) const;
};

struct FeatureMatch {
  int index_a = -1;         // row in the features of camera a
  int index_b = -1;         // row in the features of camera b
  float ratio = 0;          // nearest / second-nearest descriptor distance
  float epipolar_px = 0;    // larger of the two point-to-epipolar-line distances [px]
};

// Ideal pixel (see conventions) of a stored-image pixel.
Eigen::Vector2d IdealPixel(const Camera& camera, const Eigen::Vector2d& pixel);

// F_ba for ideal pixels (see conventions). Throws std::invalid_argument for coincident centres.
Eigen::Matrix3d FundamentalMatrix(const Camera& a, const Camera& b);

// Larger of the distances of ideal pixel x_b to the line F_ba x_a and of x_a to F_ba^T x_b [px].
double EpipolarDistance(const Eigen::Matrix3d& F_ba, const Eigen::Vector2d& ideal_a,
                        const Eigen::Vector2d& ideal_b);

// The point closest (least squares) to every camera's optical axis: where a ring of cameras
// looks. Falls back to the mean of the centres plus one metre along the mean axis when the axes
// are (nearly) parallel.
Eigen::Vector3d RigFocus(const std::vector<Camera>& cameras);

// Pairs (a, b), a < b, that share a view of the subject: the angle at the rig focus between the
// two cameras is at most options.max_pair_angle_deg and the focus is in front of both.
std::vector<std::pair<int, int>> MatchingPairs(const std::vector<Camera>& cameras,
                                               const MatchOptions& options);

// Matches the features of camera a with those of camera b (options.guided picks the mode). Each
// keypoint of a appears at most once, each of b at most once. Throws std::invalid_argument for
// bad options.
std::vector<FeatureMatch> MatchFeatures(const Features& a, const Camera& camera_a,
                                        const Features& b, const Camera& camera_b,
                                        const MatchOptions& options);

}  // namespace meshcap

// Rigid alignment of the scan to the subject at the reference frame (paper section 5): principal
// axes of the visual hull against those of the scan, the axis-sign ambiguity resolved by
// multi-view silhouette overlap, then ICP to the hull's surface.
//
// Conventions: aligned = R * scan + t (world metres). V  #V x 3, F  #F x 3.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "camera/camera.h"

namespace meshcap {

enum class AlignMode { kAuto, kPca, kNone };  // auto = PCA + sign by overlap + ICP

// "auto" / "pca" / "none"; throws std::invalid_argument naming the value.
AlignMode ParseAlignMode(const std::string& name);
const char* AlignModeName(AlignMode mode);  // the name ParseAlignMode takes

struct AlignOptions {
  AlignMode mode = AlignMode::kAuto;
  int icp_iterations = 40;       // ICP rounds after PCA (kAuto only)
  double icp_max_distance = 0.15;  // metres: scan points farther from the hull are ignored
  int max_points = 4000;         // scan points used by ICP (evenly subsampled)
  bool Check(std::string* error) const;
};

struct Alignment {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double overlap = 0;      // mean multi-view silhouette overlap of the aligned scan, 0..1
  double icp_rms = 0;      // metres, RMS distance of the used scan points to the hull surface
  int candidates = 0;      // PCA sign candidates tried
  Eigen::MatrixXd Apply(const Eigen::MatrixXd& V) const;
};

// Principal axes of a point set: columns of `axes` sorted by decreasing variance, right-handed.
// Points may be weighted (#P or empty).
void PrincipalAxes(const Eigen::MatrixXd& points, const Eigen::VectorXd& weights,
                   Eigen::Vector3d* centroid, Eigen::Matrix3d* axes);

// scan_V/scan_F: the scan anywhere in space; hull_points: samples of the visual hull surface
// at the reference frame (#P x 3); cameras and silhouettes (CV_8U) at that frame, for choosing
// among the PCA sign candidates.
Alignment AlignScanToHull(const Eigen::MatrixXd& scan_V, const Eigen::MatrixXi& scan_F,
                          const Eigen::MatrixXd& hull_points, const std::vector<Camera>& cameras,
                          const std::vector<cv::Mat>& silhouettes, const AlignOptions& options);

}  // namespace meshcap

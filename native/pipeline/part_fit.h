// Beyond the paper: a rigid pose, per frame, for each mesh part that holds no track constraint.
//
// A scan made of loose parts (docs/second_subject.md: the robot's legs, feet and hands) has
// parts on which no trajectory starts. The deformer joins each such part by one bridge edge to
// the nearest constrained part, so it keeps its scan pose while the subject's limb moves, and
// the contour fit (a few pixels, vertex by vertex) cannot swing it. Here each such part gets the
// rotation and translation that best explains every camera's silhouette of the frame:
//
//   score = sum over cameras of the pixels the part covers, each worth +1 where the silhouette
//   is not yet covered (by a constrained part or by another loose part), a small loss where it
//   is, and a loss growing with the distance to the uncovered silhouette where it is outside;
//
// divided by the part's area at the start, less a penalty on the change of its distance to the
// part it hangs from (its bridge) and a weak one on the change from the start pose. The start
// is the better of the solve's pose and the previous frame's fitted pose carried by its parent's
// motion where it hangs (the parent's vertices near the bridge). A compass search on 6
// parameters (rotation about the bridge vertex, translation), the parts taken in order from the
// constrained ones outwards, so a foot is fitted after its leg.
//
// Parts are the connected components after welding coincident vertices. A scan in one piece
// (every part constrained) is returned unchanged.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "camera/camera.h"

namespace meshcap {

struct PartFitOptions {
  // Default on: the robot (docs/second_subject.md) 95.8 -> 46.6 mm mean vertex error, overlap
  // against the exact masks 0.830 -> 0.895; the Cesium sample is in one piece, so unchanged.
  bool enabled = true;
  // Compass search: first and last steps [rad about the bridge vertex, m], and the most
  // evaluations of the score per part and frame.
  double rotation_step = 0.1;
  double min_rotation_step = 0.01;
  double translation_step = 0.03;
  double min_translation_step = 0.002;
  int max_evaluations = 200;
  // Penalty per (change of the bridge length / bridge_tolerance)^2, in units of the part's area.
  double bridge_weight = 0.5;
  double bridge_tolerance = 0.02;  // [m]
  // Weak pull towards the start pose, per (angle / 0.5 rad)^2 and (shift / 0.1 m)^2.
  double prior_weight = 0.2;
  // A part covering fewer pixels than this over all cameras keeps its start pose.
  int min_pixels = 30;
  // Most parts fitted, the largest (by faces) first; the others stay on their bridges. A raw
  // scan's debris islands would otherwise cost time quadratic in their number.
  int max_parts = 256;

  bool Check(std::string* error) const;
};

class PartFitter {
 public:
  // V, F  the aligned scan at the reference frame; held  the track constraints' target
  // vertices (a part holding one is left to the solve).
  PartFitter(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::vector<int>& held,
             const PartFitOptions& options, double weld_distance = 1e-6);
  // Nothing to fit: every part holds a constraint (Fit returns its input).
  bool empty() const { return loose_.empty(); }
  int loose_parts() const { return static_cast<int>(loose_.size()); }
  // V_t  one frame's solve; silhouettes  every camera's mask of that frame (CV_8U, non-zero =
  // subject). Frames in order: the previous call's poses are the next one's start.
  Eigen::MatrixXd Fit(const Eigen::MatrixXd& V_t, const std::vector<Camera>& cameras,
                      const std::vector<cv::Mat>& silhouettes);
  // Makes `previous` (an earlier Fit's output, e.g. a baked frame read back) the next Fit's
  // previous frame, as if that Fit had returned it: a frame re-solved alone (Blender's
  // Re-solve) starts where the sequence would have. An empty matrix forgets it (a first frame).
  void Continue(const Eigen::MatrixXd& previous);
  // Score evaluations of the last Fit (for tests and timing).
  int last_evaluations() const { return last_evaluations_; }

 private:
  struct Pose {
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
  };
  struct Part {
    std::vector<int> vertices;  // input ids
    Eigen::MatrixXi faces;      // into `vertices`
    Eigen::MatrixXd rest;       // the scan's positions of `vertices`
    int parent = -1;            // part it hangs from
    int bridge = -1;            // its own vertex nearest the parent (index into `vertices`)
    int parent_vertex = -1;     // the parent's vertex there (input id)
    std::vector<int> joint;     // the parent's vertices near parent_vertex (input ids)
    double bridge_length = 0;   // at the scan [m]
  };
  class Scorer;

  PartFitOptions options_;
  Eigen::MatrixXd V_;
  std::vector<Part> parts_;
  std::vector<int> loose_;             // parts to fit, parents first
  std::vector<char> is_loose_;         // per part
  Eigen::MatrixXi fixed_faces_;        // faces of the constrained parts
  std::vector<Pose> previous_;         // per part, last Fit's pose (loose ones)
  Eigen::MatrixXd previous_V_;         // last Fit's output
  int last_evaluations_ = 0;
};

}  // namespace meshcap

// Choosing the deformation constraints among the 3D trajectories (paper section 6, T_DIST):
// take trajectories in a random (seeded) order; for each one still available, gather the
// available points within T_DIST of it at the reference frame, select the one with the highest
// confidence, and retire every available point within T_DIST of the selected one. Selected
// points are therefore pairwise more than T_DIST apart. Each selected point's target vertex is
// the closest scan vertex.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace meshcap {

struct ConstraintSelectionOptions {
  // T_DIST [m]: minimum spacing of the selected points; the paper finds 0.10-0.20 best (20-50
  // points on a person). Default 0.15.
  double t_dist = 0.15;
  // Seed of the random visiting order; the same seed gives the same selection. Default 0.
  uint64_t seed = 0;
  // [m] points farther than this from every scan vertex are not used (0 = no limit), e.g. stray
  // tracks off the body. Default 0.
  double max_vertex_distance = 0.0;

  bool Check(std::string* error) const;
};

struct ConstraintSelection {
  std::vector<int> tracks;               // indices of the selected rows of `positions`
  std::vector<int> target_vertices;      // closest scan vertex of each, distinct
  std::vector<double> vertex_distances;  // [m] point to target vertex
  int dropped_shared_vertex = 0;         // selected points whose closest vertex was taken
  int dropped_far = 0;                   // points beyond max_vertex_distance
};

// positions  N x 3 point positions at the reference frame [m] (rows with a non-finite
// coordinate are unknown); confidence  N (<= 0 or non-finite = unknown); V  #V x 3 scan
// vertices at the reference frame. known_vertices (empty, or N: >= 0 = that point's target
// vertex is already known, e.g. from a pose at another frame; -1 = the closest). preselected:
// known points taken first, in their order, before the seeded visit (each retires the points
// within T_DIST of it, so one within T_DIST of an earlier one is not taken). Throws
// std::invalid_argument for bad shapes or options.
ConstraintSelection SelectConstraints(const Eigen::MatrixXd& positions,
                                      const Eigen::VectorXd& confidence, const Eigen::MatrixXd& V,
                                      const ConstraintSelectionOptions& options = {},
                                      const std::vector<int>& known_vertices = {},
                                      const std::vector<int>& preselected = {});

}  // namespace meshcap

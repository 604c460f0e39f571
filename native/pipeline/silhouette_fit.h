// Beyond the paper: after each frame's feature-based solve (eq. 3), the mesh is pulled back
// into that frame's visual hull wherever it leaves it. Body parts that no trajectory reached
// (hands, lower arms on a small capture) otherwise keep the pose the rotation field guesses for
// them, and the silhouettes say where they really are.
//
// Per iteration: every fit vertex (a subset of the scan spaced by `spacing`) lying outside the
// hull gets the nearest hull surface point as a soft target; the track target vertices are held
// where the feature solve put them; LaplacianDeformer::SolvePositions then finds the mesh
// nearest (in the Laplacian sense) to the feature solve that meets these points, so the pose
// and the scan's details are kept.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "deform/laplacian_deformer.h"
#include "silhouette/visual_hull.h"

namespace meshcap {

struct SilhouetteFitOptions {
  // Off is the paper's method. Opt-in: on the sample (late tracks off) mean vertex error
  // 8.2 -> 5.6 cm and overlap 0.50 -> 0.68, but the volume change grows (15.6% -> 22.7%: limbs
  // pulled in from one side flatten). Default off.
  bool enabled = false;
  // [m] spacing of the fit vertices on the scan. Default 0.04.
  double spacing = 0.04;
  // Pull-and-solve rounds per frame. Default 3.
  int iterations = 3;
  // Positional weight of a fit point, dimensionless like DeformOptions.weight: lower than the
  // tracks' because the hull is a superset of the body (it only says where the body is not).
  // Default 0.3.
  double weight = 0.3;
  // Weight holding each track target vertex where the feature solve put it. Default 10.
  double track_weight = 10.0;
  // [m] a vertex farther than this outside the hull is left alone (a gross error the hull
  // cannot fix, e.g. a phantom limb). Default 0.3.
  double max_distance = 0.3;
  // [m] vertices within this of the hull surface count as inside: about a voxel plus a pixel's
  // footprint, since silhouettes a pixel too tight would otherwise shrink the whole body.
  // Default 0.02.
  double tolerance = 0.02;

  bool Check(std::string* error) const;
};

class SilhouetteFitter {
 public:
  // V, F  the aligned scan at the reference frame; track_targets  the feature constraints'
  // vertices (held during the fit).
  SilhouetteFitter(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                   const std::vector<int>& track_targets, const SilhouetteFitOptions& options,
                   const DeformOptions& deform);
  // The feature solve V_t of one frame, refined against that frame's hull. Frames come in
  // order: the previous frame's correction (fit minus feature solve) is carried over as the
  // starting point, so a limb the hull has placed stays placed while it moves a little per
  // frame, instead of being searched for anew from the feature solve's guess.
  Eigen::MatrixXd Fit(const Eigen::MatrixXd& V_t, const VisualHull& hull);

  int fit_vertex_count() const { return static_cast<int>(fit_vertices_.size()); }
  // Fit points that were outside the hull in the last Fit's first round.
  int last_outside() const { return last_outside_; }

 private:
  SilhouetteFitOptions options_;
  std::vector<int> track_targets_, fit_vertices_;
  LaplacianDeformer deformer_;  // targets: track targets, then fit vertices
  int last_outside_ = 0;
  Eigen::MatrixXd correction_;  // #V x 3, last fit minus its feature solve
};

}  // namespace meshcap

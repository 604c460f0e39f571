// Beyond the paper: after each frame's feature-based solve (eq. 3), the mesh's outline in every
// camera is pulled onto that camera's silhouette outline, in both directions (the hull fit,
// silhouette_fit.h, can only pull inwards). It is the silhouette term of de Aguiar et al.'s
// later performance capture (SIGGRAPH 2008), here as a post-pass on the feature solve.
//
// Per round: in each camera, a rim vertex is one whose normal is nearly perpendicular to its
// viewing ray and which lies on the outline of the mesh's own rasterised silhouette (so
// occluded rims are skipped). Along its projected normal the silhouette's boundary (the 0.5
// level of the lightly blurred mask, sub-pixel) is sought within `search` pixels; the vertex's
// observation asks the vertex to move by the distance between the mesh's outline and the
// silhouette's, along the outline's normal carried to the vertex's depth, and says nothing
// about the other two directions. The displacement field u minimising
// |L u|^2 + sum w^2 (n_j . u_j - d_j)^2 (L the cotangent Laplacian) moves the mesh; track
// constraint vertices are held (u = 0), so the feature solve's pose is kept where the tracks
// know it.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "camera/camera.h"
#include "deform/cholmod_factor.h"

namespace meshcap {

struct ContourFitOptions {
  // Default on (the README's Parameters table has the sample's figures with and without).
  bool enabled = true;
  // Pull-and-solve rounds per frame; each moves a rim vertex at most 2 px. More rounds match the
  // outlines closer but distort more triangles (sample: 2 -> 4 rounds, overlap 0.72 -> 0.75,
  // mean triangle quality change 0.18 -> 0.24, twice the time). Default 2.
  int iterations = 2;
  // [px] farthest the silhouette boundary is sought from a rim vertex, along its normal.
  // Default 6.
  double search = 6.0;
  // Largest |cos| of the angle between a vertex normal and its viewing ray for a rim vertex.
  // Default 0.3.
  double rim_cosine = 0.3;
  // Weight of a rim target, dimensionless (relative to the cotangent weights). Default 1.
  double weight = 1.0;
  // Weight holding each track constraint vertex where the feature solve put it (the feature
  // solve's own positional weight is 10). Lower lets the silhouettes correct a drifted track's
  // vertex too. Mean vertex error over T_DIST 0.12-0.18 (with the volume restored after the
  // fit, which no longer changes with it): sample 20.8 (2) / 20.1 (1) / 19.1 mm (0.5, better at
  // each of the 7); 640 px over 0.13-0.17 22.5 / 22.8 / 23.0 mm. Default 0.5.
  double track_weight = 0.5;

  bool Check(std::string* error) const;
};

class ContourFitter {
 public:
  // V, F  the aligned scan at the reference frame (the Laplacian's geometry); held  vertices
  // kept where the solve put them (the track constraints' target vertices).
  ContourFitter(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::vector<int>& held,
                const ContourFitOptions& options, double weld_distance = 1e-6);
  // V_t  one frame's solve (#V x 3); silhouettes  every camera's mask at that frame (CV_8U,
  // non-zero = subject). Returns the refined vertices.
  Eigen::MatrixXd Fit(const Eigen::MatrixXd& V_t, const std::vector<Camera>& cameras,
                      const std::vector<cv::Mat>& silhouettes);

  // Rim targets of the last Fit's first round, and their mean distance to the silhouette
  // boundary [px] (a measure of how far off the outline was).
  int last_rim_points() const { return last_rim_points_; }
  double last_mean_offset() const { return last_mean_offset_; }

 private:
  struct RimTarget {
    int vertex;                 // welded id
    Eigen::Vector3d direction;  // unit, the outline's normal in 3D
    double distance;            // [m] along it to the silhouette's outline
  };
  // Welded #V x 3 displacements: smooth (|L u|^2), meeting the rim targets and keeping the
  // held vertices (weights held_weight, 0 = free).
  Eigen::MatrixXd SolveDisplacement(const std::vector<RimTarget>& rims,
                                    const Eigen::VectorXd& held_weight);

  ContourFitOptions options_;
  std::vector<int> weld_, representatives_;
  Eigen::MatrixXi F_welded_;
  std::vector<int> held_;  // welded ids
  Eigen::SparseMatrix<double> LtL_;
  CholmodFactor factor_;
  int last_rim_points_ = 0;
  double last_mean_offset_ = 0;
};

}  // namespace meshcap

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
// know it. A dense scan is fitted on a decimated proxy of its own vertices and the displacement
// carried to the rest harmonically (ContourFitOptions::proxy_vertices).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "camera/camera.h"
#include "deform/cholmod_factor.h"
#include "deform/harmonic_interpolation.h"

namespace meshcap {

struct ContourFitOptions {
  // Default on (the README's Parameters table has the sample's figures with and without).
  bool enabled = true;
  // Pull-and-solve rounds per frame; each moves a rim vertex at most 2 px. More rounds match the
  // outlines closer but distort more triangles; on the 1200-vertex proxy 3 rounds are the best
  // error (sample over T_DIST 0.12-0.18: 15.2 / 15.0 / 15.4 mm with 2 / 3 / 4; the README's
  // Parameters table has overlap, quality and 640 px). Default 3.
  int iterations = 3;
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
  // A scan with more (welded) vertices than this is fitted on a decimated copy with at most
  // this many where the collapses allow (quadric error; its vertices are the scan's own, the
  // same copy whatever is held: a held vertex it lacks holds its nearest one and moves with it),
  // whose displacement is carried to every vertex by harmonic interpolation on the whole scan.
  // Why a small copy: every rim vertex is one observation against the same per-vertex
  // smoothness, so where the scan is dense (the sample's head holds 45 % of its vertices) the
  // fit follows the outline's noise and crumples the surface; about 1200 vertices (4-5 cm apart
  // on a person) keep it about as smooth everywhere, and the cost per round hardly grows with
  // the scan. Sample, over T_DIST 0.12-0.18: 16.9 mm fitted whole -> 15.2 mm (the README's
  // Parameters table has the other sizes, 640 px and the dense scan). 0 fits the whole scan.
  // Default 1200.
  int proxy_vertices = 1200;

  bool Check(std::string* error) const;
};

// The contour fit's linear solve: the displacements u (n x 3) minimising
//   |L u|^2 (per coordinate) + sum_i h_i^2 |u_i|^2 + w^2 sum_j (n_j . u_(v_j) - d_j)^2
// for a fixed Laplacian and observations that change every call (each fixes its vertex's
// motion along n_j only). The normal equations (L^T L (x) I3 + diag(h^2) + blockdiag(M_i)) u = b
// couple a vertex's three coordinates through M_i = w^2 sum n n^T; factoring that 3n x 3n
// system every round took 0.1 s at 3k vertices. Instead, conjugate gradients preconditioned by
// the scalar system with each M_i replaced by a quarter of its trace: one factor for all three
// coordinates, its ordering analysed once and its values refactored per call.
class RimDisplacementSolver {
 public:
  struct Observation {
    int vertex;
    Eigen::Vector3d direction;  // n_j, unit
    double distance;            // d_j, along it
  };
  // Converged when the residual is this fraction of the right-hand side's norm, or after
  // kMaxIterations steps. What is left is in the directions the observations leave free (the
  // slide along the ray and the outline): at 37k vertices the energy is within 4e-5 of its
  // minimum, in 5-7x less time than the direct solve (meshcap_deform_bench). Steps per round:
  // 35 on average on the sample fitted whole (3,273 vertices, at most 47), 46 on a 6000-vertex
  // proxy.
  static constexpr double kRelativeResidual = 1e-3;
  static constexpr int kMaxIterations = 500;

  RimDisplacementSolver() = default;
  // LtL  L^T L, n x n.
  explicit RimDisplacementSolver(const Eigen::SparseMatrix<double>& LtL);
  // held_weight  h (n, 0 = free); weight  w. Throws std::invalid_argument for a vertex or size
  // outside the system.
  Eigen::MatrixXd Solve(const std::vector<Observation>& observations,
                        const Eigen::VectorXd& held_weight, double weight);
  int last_iterations() const { return last_iterations_; }
  // The normal equations A u = b assembled as one 3n x 3n system (unknowns interleaved, 3i + k),
  // which Solve never forms: for checking it against a direct solve (tests, benchmarks).
  void CoupledSystem(const std::vector<Observation>& observations,
                     const Eigen::VectorXd& held_weight, double weight,
                     Eigen::SparseMatrix<double>* A, Eigen::VectorXd* b) const;

 private:
  Eigen::SparseMatrix<double> LtL_;
  std::vector<double> smoothness_values_;  // LtL_'s values
  std::vector<int> diagonal_entries_;      // per vertex, the value index of its diagonal
  Eigen::SparseMatrix<double> preconditioner_;  // LtL_'s pattern, values set per call
  CholmodFactor factor_;  // of preconditioner_
  int last_iterations_ = 0;
};

class ContourFitter {
 public:
  // V, F  the aligned scan at the reference frame (the Laplacian's geometry); held  vertices
  // kept where the solve put them (the track constraints' target vertices).
  ContourFitter(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::vector<int>& held,
                const ContourFitOptions& options, double weld_distance = 1e-6);
  // V_t  one frame's solve (#V x 3); silhouettes  every camera's mask at that frame (CV_8U,
  // non-zero = subject). Returns the refined vertices. `pinned` (flags per held vertex, as given
  // to the constructor; empty = none) are held firmly rather than at track_weight: a vertex the
  // artist put on a handle stays there (Blender's re-solve of an edited frame).
  Eigen::MatrixXd Fit(const Eigen::MatrixXd& V_t, const std::vector<Camera>& cameras,
                      const std::vector<cv::Mat>& silhouettes,
                      const std::vector<bool>& pinned = {});

  // Vertices the rims and the solve are on: the proxy's, or every welded vertex.
  int fit_vertex_count() const { return static_cast<int>(fit_ids_.size()); }
  // Rim targets of the last Fit's first round, and their mean distance to the silhouette
  // boundary [px] (a measure of how far off the outline was).
  int last_rim_points() const { return last_rim_points_; }
  double last_mean_offset() const { return last_mean_offset_; }
  // Conjugate-gradient steps of the last round's displacement solve.
  int last_iterations() const { return solver_.last_iterations(); }

 private:
  ContourFitOptions options_;
  std::vector<int> weld_, representatives_;
  Eigen::MatrixXi F_welded_;
  // The fit mesh's displacement (#fit x 3) carried to every welded vertex.
  Eigen::MatrixXd ToFullMesh(const Eigen::MatrixXd& u_fit);

  // The fit mesh: the proxy (ContourFitOptions::proxy_vertices), or the welded scan itself.
  std::vector<int> fit_ids_;  // welded id of each fit vertex
  Eigen::MatrixXi F_fit_;
  std::vector<int> held_;  // fit ids (may repeat)
  RimDisplacementSolver solver_;  // on the fit mesh
  // With a proxy: its displacement carried to the whole (welded) scan. The transfer's boundary
  // is the proxy's vertices, then the held vertices it lacks, each following the proxy vertex
  // it holds (follows_), then still_ vertices of parts without a proxy vertex (kept at 0).
  bool proxy_ = false;
  std::vector<int> follows_;
  int still_ = 0;
  HarmonicInterpolator transfer_;
  int last_rim_points_ = 0;
  double last_mean_offset_ = 0;
};

}  // namespace meshcap

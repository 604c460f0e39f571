// Feature-based Laplacian mesh deformation (paper section 5, eqs. 2-3), precompute / solve split.
//
// Precompute (once per mesh and target vertex set):
//   vertices closer than weld_distance (UV-seam copies) are merged for the solver; outputs are
//       expanded back to the input's vertex order;
//   L   cotangent Laplacian (geometry.h, positive semi-definite), plus "bridge" edges that join
//       every component holding no target vertex to the nearest component that does;
//   d = L V  differential coordinates;
//   the harmonic basis for the Dirichlet problem L q = 0 with the target vertices fixed
//       (#V x H, from one factorisation of L restricted to the free vertices);
//   K = L + delta e_k e_k^T (one vertex k pinned per component), Cholesky-factored once
//       (CHOLMOD); it applies N = L^+ (pseudo-inverse) to vectors;
//   Y = N^2 S (#V x H) and G = S^T Y (H x H), S = #V x H selection of the targets;
//   the minimum spanning tree over the H reference points, weighted by edge-graph (approximate
//   geodesic) distance between their target vertices.
// Solve (per frame t, given H positions p and confidences):
//   (a/b) per point the rotation best mapping its tree edges at the reference onto frame t
//         (Kabsch over >= 2 non-parallel edges, else the minimal rotation of one edge; points
//         whose direct edges are parallel, e.g. tree leaves, widen to their neighbours'
//         neighbours up to rotation_hops), as quaternions made hemisphere-consistent along the
//         tree;
//   (c)   quaternions interpolated harmonically over the mesh (4 scalar fields), normalised;
//   (d)   d'_i = q_i d_i q_i^-1;
//   (e)   the least-squares problem of eq. 2, (L^T L + A^T A) v = L^T d' + A^T A p with
//         A = diag(w), w_j = c * confidence_j / scale, solved EXACTLY in reduced form: with
//         r = A^T A (S^T v - p) the normal equations give L (L v - d') = -S r, hence
//             v = N d' - Y r + E alpha   (E: component indicators, alpha: a constant each),
//         and r, alpha solve the small (H + #components) system
//             (I + W G) r - W S^T E alpha = W (S^T N d' - p),   E^T S r = 0,   W = A^T A.
//         So a frame costs one back-substitution with the Laplacian factor (3 right-hand
//         sides), two dense #V x H products and an (H + #components)^2 LU: confidences change
//         freely per frame with no refactorisation and no low-rank update at all, and the
//         bi-Laplacian L^T L (whose factor is ~2-4x denser) is never factored. N^2 S and the
//         harmonic basis are stored in float, in 16-row panels (dense_kernels.h; these products
//         are memory-bound): results agree with a double-precision solve of eq. 3 to ~1e-8 m.
//   Beyond the paper (off by default here, on in the pipeline, PipelineOptions.deform):
//   (f)   rigid_iterations rounds: per vertex the rotation fitted to its one-ring, d' from those,
//         (e) again (~10 ms per round at 37k vertices);
//   (g)   preserve_volume: d' scaled so the mesh keeps the scan's volume (one more small solve).
// Two threads (DeformOptions.threads): the products of (c) and MeetPoints split by rows, the
// back-substitution along the factor's elimination tree (cholmod_factor.h); 74,752 triangles
// and 50 points take ~3 ms per frame on 2 cores (~5 ms on one).
// Translation: L^T L has the constants in its null space (alpha above); the positional rows fix
// them, since every component holds a target, directly or through a bridge.
//
// V  #V x 3 scan vertices at the reference frame [m]; F  #F x 3 triangles;
// targets  H distinct vertex ids; positions  H x 3 [m]; confidence  H (> 0; <= 0 or a non-finite
// position marks the point as missing in this frame: weight 0, its rotation from the nearest
// tree neighbour).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "deform/cholmod_factor.h"
#include "deform/harmonic_interpolation.h"
#include "deform/thread_pair.h"
#include "util/progress.h"

namespace meshcap {

enum class ConfidenceWeighting {
  kProportional,  // w_j = c * confidence_j / scale (paper eq. 3)
  kUniform,       // w_j = c for every valid point (confidence only marks missing points)
};

struct DeformOptions {
  // c, the positional weight (A_jj = c * confidence / scale), dimensionless: it is relative to
  // the cotangent weights, which are scale-free. Larger follows the points more tightly, smaller
  // preserves the scan's details more. Default 10.
  double weight = 10.0;
  // How confidences become weights. Default kProportional (the paper's).
  ConfidenceWeighting weighting = ConfidenceWeighting::kProportional;
  // [1/m, the unit of the tracker's confidence] the confidence that gets weight exactly c.
  // 0 = the mean confidence of the valid points of each frame (weights relative within a frame).
  // Default 0.
  double confidence_scale = 0.0;
  // Largest number of MST hops used to collect a point's edges for its rotation when its direct
  // tree edges do not span a plane (e.g. tree leaves). 1 = direct edges only (the paper's
  // outgoing edges). Default 2.
  int rotation_hops = 2;
  // Beyond the paper: a point whose edges hardly span a plane (second over first singular value
  // of its reference edges below 1) gets only part of its estimated twist about their principal
  // direction, none below this floor (point_rotations.h, DampedTwistRotation). 0 = the full
  // Kabsch rotation (the paper's). Default 0 (the pipeline uses 0.3).
  double twist_planarity = 0.0;
  // Keep each point's offset from its target vertex at the reference frame, rotated with the
  // point (vertex target = p + R (v_ref - p_ref)); false pins the vertex onto p itself.
  // No effect when the reference positions are the target vertices. Default true.
  bool keep_offsets = true;
  // Weight of each bridge edge joining a component without targets to its nearest constrained
  // component (dimensionless, like a cotangent weight). Default 1.
  double bridge_weight = 1.0;
  // [m] vertices closer than this are one vertex for the solver (scans split at UV seams store
  // each seam vertex several times, which would cut the Laplacian into pieces); welded copies
  // get identical outputs, still in the input's vertex order. 0 = no welding. Default 1e-6.
  double weld_distance = 1e-6;
  // As-rigid-as-possible refinement (Sorkine & Alexa 2007) after the paper's solve: each round
  // fits every vertex the rotation that best maps its cotangent-weighted edges at the scan onto
  // the solved frame, rotates the differential coordinates by those rotations (averaged over
  // each edge) and solves eq. 3 again with the same factor and weights. The harmonic quaternions
  // blend the rotations of the limbs across a joint, and the solve meeting such inconsistent
  // coordinates shrinks the mesh there; per-vertex fitted rotations keep every one-ring rigid.
  // This alternates ARAP's local step with eq. 3's least-squares solve rather than ARAP's own
  // global step, so neither energy is guaranteed to fall; on the sample and the bend test the
  // error and the shrinking do. The fit skips obtuse (negative) cotangent weights and adds the
  // vertex's current rotation with 1% of its fan's weight, so a degenerate one-ring keeps its
  // rotation instead of turning on rounding. 0 = the paper's solve only. Default 0 (the
  // pipeline uses 3).
  int rigid_iterations = 0;
  // Scale the rotated differential coordinates of each frame by the one factor that gives the
  // solved mesh the scan's volume (the solve is linear in them, so this costs one more small
  // solve and one pass over the triangles); RestoreVolume does it again after a refinement of
  // the solve (the pipeline's contour fit). Default false (the pipeline uses true).
  bool preserve_volume = false;
  // Threads of the per-frame solve: 0 = two on a machine with >= 2 cores for meshes of >= 8,192
  // solver vertices (below, handing work over costs more than it saves), 1 or 2 = that many.
  // Results agree to rounding (~1e-15 m). Default 0.
  int threads = 0;

  bool Check(std::string* error) const;
};

// Wall time of the stages of the last Solve [s].
struct DeformTimings {
  double rotations = 0;          // (a, b) point rotations
  double interpolation = 0;      // (c, d) harmonic quaternions and rotated coordinates
  double back_substitution = 0;  // (e) N d', the sparse back-substitution
  double update = 0;             // (e) the small system and v = N d' - Y r + E alpha
  double rigid = 0;              // (f, g) the rigid rounds and the volume scale, all stages
};

class LaplacianDeformer {
 public:
  explicit LaplacianDeformer(DeformOptions options = {});

  // reference_positions  H x 3 positions of the points at the reference frame; empty = the
  // target vertices' own positions. Throws std::invalid_argument for bad shapes, ids or options.
  void Precompute(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                  const std::vector<int>& targets,
                  const Eigen::MatrixXd& reference_positions = Eigen::MatrixXd());
  // One frame: #V x 3 deformed vertices in the scan's vertex order. Not thread-safe (shared
  // solver workspace). Throws meshcap::Error when a constrained component has no valid point.
  Eigen::MatrixXd Solve(const Eigen::MatrixXd& positions, const Eigen::VectorXd& confidence);
  // Positions only, no rotations: the mesh nearest to `rest` (#V x 3, scan vertex order) in the
  // Laplacian sense that meets the weighted points, argmin |L v - L rest|^2 + sum_j w_j^2
  // |v_j - p_j|^2. weights are absolute (dimensionless, like DeformOptions.weight); 0 skips a
  // point. Refines a solved frame (e.g. towards the silhouettes) keeping its pose and details.
  Eigen::MatrixXd SolvePositions(const Eigen::MatrixXd& rest, const Eigen::MatrixXd& positions,
                                 const Eigen::VectorXd& weights);
  // One frame with the weights given directly (w_j = A_jj, no confidence scaling; <= 0 or a
  // non-finite position = missing). pinned (empty = none) marks points whose position is where
  // their target vertex itself must go (an artist's edit): their reference offset is not added.
  // Solve(p, c) is SolveWeighted(p, w(c), {}) with w from the options' weighting.
  Eigen::MatrixXd SolveWeighted(const Eigen::MatrixXd& positions, const Eigen::VectorXd& weights,
                                const std::vector<char>& pinned = {});
  // With preserve_volume: `refined` (#V x 3, input rows), a refinement of the last Solve's
  // output (e.g. the contour fit's), with the coordinates' part of that solve re-scaled so the
  // volume is the scan's again, keeping the refinement's displacement u: s a + b + u is still
  // a cubic in s. Without preserve_volume, or unless the last call was a Solve that completed,
  // returns `refined`. Reads the last solve's scratch: not concurrently with a solve.
  Eigen::MatrixXd RestoreVolume(const Eigen::MatrixXd& refined) const;
  // The weights Solve gives these confidences (the options' weighting and scale).
  Eigen::VectorXd Weights(const Eigen::MatrixXd& positions, const Eigen::VectorXd& confidence) const;
  // `confidence` with `hold` in place on every mesh component (after bridging) where no point
  // has a finite `weighted` value > 0 (empty = the confidences), which Solve would refuse: the
  // pipeline's hold confidences (HoldTracks) keep such a component where it was.
  Eigen::VectorXd HoldUnweighted(const Eigen::VectorXd& confidence, const Eigen::VectorXd& hold,
                                 const Eigen::VectorXd& weighted = {}) const;
  // Every frame of a sequence; reports stage "deform" with the frame index and lets the callback
  // cancel (meshcap::Cancelled).
  std::vector<Eigen::MatrixXd> SolveSequence(const std::vector<Eigen::MatrixXd>& positions,
                                             const std::vector<Eigen::VectorXd>& confidence,
                                             const ProgressCallback& progress = {});

  bool precomputed() const { return precomputed_; }
  const DeformOptions& options() const { return options_; }
  int vertex_count() const { return input_vertex_count_; }
  int solver_vertex_count() const { return static_cast<int>(V_.rows()); }  // after welding
  int target_count() const { return static_cast<int>(targets_.size()); }
  const std::vector<int>& targets() const { return input_targets_; }
  // The MST over the points (pairs of indices into targets).
  const std::vector<std::pair<int, int>>& tree() const { return tree_; }
  int bridges() const { return bridges_; }
  // The mesh component (after bridging) of target h: a frame whose points of one component all
  // have weight 0 cannot be solved (Solve throws); HoldUnweighted holds them.
  int target_component(int h) const { return target_component_.at(h); }
  int component_count() const { return components_; }
  const DeformTimings& last_timings() const { return timings_; }
  double factor_nonzeros() const { return factor_.factor_nonzeros(); }  // of K
  // Threads of the per-frame solve (1 or 2) and the share of the back-substitution that runs
  // on both (for benchmarks).
  int solve_threads() const { return threads_ ? 2 : 1; }
  double parallel_back_substitution() const { return threads_ ? factor_.parallel_fraction() : 0; }
  // Per-vertex unit quaternions (w, x, y, z) of the last Solve, #V x 4.
  Eigen::MatrixXd last_rotations() const { return Expand(rotations_); }
  // Per-point quaternions (w, x, y, z) of the last Solve, H x 4, hemisphere-consistent.
  const Eigen::MatrixXd& last_point_rotations() const { return point_rotations_; }

 private:
  void PrecomputeWelded(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                        const std::vector<int>& targets, const Eigen::MatrixXd& reference_positions);
  Eigen::MatrixXd Expand(const Eigen::MatrixXd& welded) const;  // solver rows -> input rows
  // Given solution_ = N d', adds -Y r + E alpha so the points p (H x 3) are met with squared
  // weights w2 (eq. 3 in reduced form).
  void MeetPoints(const Eigen::MatrixXd& p, const Eigen::VectorXd& w2);
  void EstimatePointRotations(const Eigen::MatrixXd& positions, const std::vector<char>& valid);
  // rotated_d_ (and rotations_) from each vertex's best-fit rotation of its edges at the scan
  // onto solution_: one as-rigid-as-possible local step.
  void FitLocalRotations();
  // Replaces solution_ (solved for points p, squared weights w2) by s a + b with the scale s of
  // the coordinates' part a that restores the rest volume.
  void ScaleToRestVolume(const Eigen::MatrixXd& p, const Eigen::VectorXd& w2);
  // Throws unless precomputed, positions H x 3 and `values` == H.
  void CheckFrame(const Eigen::MatrixXd& positions, Eigen::Index values, const char* what) const;

  DeformOptions options_;
  bool precomputed_ = false;
  int input_vertex_count_ = 0;
  std::vector<int> input_targets_;
  std::vector<int> weld_;  // input vertex -> solver vertex
  Eigen::MatrixXd V_;      // solver (welded) vertices
  Eigen::MatrixXi F_;      // solver triangles
  double rest_volume_ = 0;
  std::vector<int> targets_;  // solver ids
  std::vector<int> target_component_;  // component (after bridging) of each target
  int components_ = 0;
  Eigen::MatrixXd reference_;  // H x 3
  Eigen::MatrixXd offsets_;    // H x 3, v_ref - p_ref
  Eigen::SparseMatrix<double> L_;
  Eigen::MatrixXd d_;  // #V x 3
  HarmonicInterpolator harmonic_;
  // Applies N = L^+ in place: project out the component means, solve with K, project again.
  void ApplyPseudoInverse(Eigen::MatrixXd* X);
  void RemoveComponentMeans(Eigen::MatrixXd* X) const;

  Eigen::VectorXi vertex_component_;  // #V, after bridging
  Eigen::VectorXd component_size_;    // #components
  CholmodFactor factor_;              // of K
  // Float in 16-row panels (the products stream them once per frame; dense_kernels.h).
  std::vector<float> basis_;          // #V x H harmonic basis
  std::vector<float> Y_;              // #V x H, N^2 S
  // The second thread of the per-frame loops and back-substitution (null on one core or on
  // small meshes, where handing work over costs more than it saves).
  std::unique_ptr<ThreadPair> threads_;
  // Runs part(begin, end) over rows [0, n), in chunks over both threads when threads_ is set.
  template <typename Part>
  void ForRows(int n, const Part& part);
  Eigen::MatrixXd G_;                 // H x H, S^T N^2 S
  std::vector<std::pair<int, int>> tree_;
  std::vector<std::vector<int>> adjacent_;  // tree adjacency
  std::vector<int> tree_order_, tree_parent_;
  int bridges_ = 0;
  DeformTimings timings_;
  // Per-solve scratch.
  Eigen::MatrixXd rotations_, point_rotations_, rotated_d_, solution_;
  // The last ScaleToRestVolume's split about the centroids: solution_ = scale a + b + mean.
  Eigen::MatrixXd volume_a_, volume_b_;
  Eigen::RowVector3d volume_a_mean_ = Eigen::RowVector3d::Zero(),
                     volume_b_mean_ = Eigen::RowVector3d::Zero();
  double volume_scale_ = 1.0;
  std::vector<Eigen::Matrix3d> local_rotations_;  // #V, of the last FitLocalRotations
  std::vector<Eigen::Vector3d> rest_edges_;       // v_i - v_j per non-zero of L (column i)
  Eigen::MatrixXf planes_;  // PanelRows(#V) x 4, outputs of the products
};

}  // namespace meshcap

// The whole run (SPEC section 3, `meshcap run CAPTURE --scan SCAN -o OUT`) and the stages the
// Blender add-on calls one by one: track (track/tracker.h), align the scan at the first
// processed frame, select constraints and deform every frame, measure.
//
// The add-on and the CLI call these same functions with the same options, so a bake in Blender
// equals the CLI's anim.pc2 for the same input.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "deform/align.h"
#include "deform/constraint_selection.h"
#include "deform/laplacian_deformer.h"
#include "eval/metrics.h"
#include "io/capture.h"
#include "io/frame_reader.h"
#include "mesh/triangle_mesh.h"
#include "pipeline/contour_fit.h"
#include "pipeline/part_fit.h"
#include "pipeline/silhouette_fit.h"
#include "silhouette/silhouette.h"
#include "silhouette/visual_hull.h"
#include "track/tracker.h"

namespace meshcap {

struct PipelineOptions {
  TrackOptions track;                     // T_MATCH, T_CONF, T_SIL, flow, silhouettes
  TrackRunOptions run;                    // frame range, cache folder
  // Voxel size of the alignment's (and the silhouette fit's) visual hull. A camera whose
  // silhouette of the frame is empty (already warned per camera and frame) is left out.
  VisualHullOptions hull = [] {
    VisualHullOptions o;
    o.skip_empty_silhouettes = true;
    return o;
  }();
  AlignOptions align;                     // --align auto|pca|none
  ConstraintSelectionOptions selection;   // T_DIST
  // Positional weight c, confidence weighting. Beyond the paper, the pipeline's deformer adds 3
  // as-rigid-as-possible rounds and the volume scale (the paper's solve: 0 and false): over
  // T_DIST 0.14-0.16 they took the volume change of the sample from 5.7-7.9% to 0.8-2.1% at the
  // same mean vertex error; the volume scale is found again after the contour fit (SolvePass),
  // so each frame ends with the scan's volume (README, Measured). The twist damping (0.3) took
  // the sample's mean vertex error over T_DIST 0.12-0.18 from 19.1 to 16.9 mm (better at each).
  DeformOptions deform{.twist_planarity = 0.3, .rigid_iterations = 3, .preserve_volume = true};
  SilhouetteFitOptions fit;               // pulls each frame back into its visual hull
  ContourFitOptions contour;              // pulls each frame's outlines onto the silhouettes
  // A rigid pose, per frame, for each part of the scan that holds no constraint, after the
  // contour fit of the final pass (part_fit.h); nothing on a scan in one piece.
  PartFitOptions part_fit;
  // A constraint whose track is unknown at a frame holds its last known position, weighted by
  // this fraction of its last confidence, so the body part it pins does not float free.
  // Dimensionless, default 0.05; 0 drops the constraint in such frames.
  double missing_weight = 0.05;
  // [m] A held constraint is carried by the rigid motion, since it was last seen, of the (up to
  // 3) nearest constraints known then and now within this distance of it, so a limb whose
  // trajectories end moves on with its neighbours rather than staying where it was last seen.
  // 0 = held still (the previous rule). Sample, mean vertex error over T_DIST 0.10-0.20 (7
  // values): 15.9 -> 15.2 mm, none worse; at T_DIST 0.10 the worst vertex 689 -> 243 mm (a
  // foot held in the air while the walk went on); the nearest one's translation alone: 15.4.
  // Default 0.15.
  double carry_radius = 0.15;
  // Beyond the paper, which constrains only trajectories known at the reference frame: a first
  // pass deforms the scan with those (only its pose is used: when silhouettes are given, it is
  // refined by the contour fit when that is on, else fitted to each frame's visual hull
  // whatever `fit` says, and by both with `fit` on; the contour fit there took the sample's
  // mean vertex error over T_DIST 0.12-0.18 from 23.3 to 20.9 mm, 640 px 23.4 -> 22.3 mm);
  // every trajectory that starts later is attached to the vertex of that pass nearest to it
  // over its first late_window frames; constraints are then chosen among all trajectories and
  // the sequence is solved again. A late constraint is unknown (weight 0) before its first
  // frame. On the sample this lets the limbs, whose tracks mostly start after frame 0, be
  // driven at all. Default true.
  bool late_tracks = true;
  // Frames of a late trajectory (from its first) over which its vertex is chosen, by least mean
  // distance to the first pass. Default 4.
  int late_window = 4;
  // Association rounds: each solves the sequence once more with the constraints chosen so far
  // and attaches the late trajectories to that pose. Default 2.
  int late_rounds = 2;
  // [m] a late trajectory farther than this (mean over late_window) from every vertex of the
  // pass is not attached: that pass has the body part somewhere else. Default 0.1.
  double late_max_distance = 0.1;
  // Beyond the paper: constraints are chosen frame by frame among the trajectories known at that
  // frame, keeping those chosen at earlier frames, so where a trajectory ends another one takes
  // over; the paper chooses once, at the reference frame, and a body part whose trajectories all
  // end is then only held. Every frame has T_DIST-spaced live constraints, and a held constraint
  // with a live one within T_DIST lets go. Sample (mean over T_DIST 0.14/0.15/0.16): mean vertex
  // error 36.6 -> 28.9 mm, p95 145 -> 79 mm, overlap 0.79 -> 0.86, with 61 instead of 39
  // constraints. Default true.
  bool select_over_time = true;
  bool measure = true;  // metrics.json needs every camera's silhouette at every frame
  bool report = true;   // OUT/report.html (report/report.h), from the files just written
  bool Check(std::string* error) const;
};

// The smallest scan the alignment and the deformation take: 4 vertices and 4 non-degenerate
// triangles (a tetrahedron). Throws std::invalid_argument naming `name` (the file) otherwise, e.g.
// for a point cloud or a single triangle.
void CheckScan(const TriangleMesh& scan, const std::string& name);

// Outside [1 / kMaxScanScaleRatio, kMaxScanScaleRatio] times the subject's size (the visual
// hull's), the scan is refused before it is aligned: it is in other units (a scan in
// millimetres is 1000x the subject) or of another subject. Size: the RMS distance of the
// surface (area-weighted) from its centroid. The sample's scan is 1.01x its hull at frame 0.
constexpr double kMaxScanScaleRatio = 3;
// With --align none RunPipeline checks the size too, before the tracking, but refuses only
// outside [1 / this, this]: a unit mistake (centimetres, inches, millimetres). Alignment off is
// the way round a hull of poor silhouettes, which can be a few times the subject's size.
constexpr double kMaxUnalignedScaleRatio = 8;
// [m] The finest voxel of the hull that checks the size of a scan not aligned (--voxel when
// coarser): the size is all it is for.
constexpr double kScaleCheckVoxel = 0.01;
// An alignment whose multi-view silhouette overlap is below this is warned about (meshcap run's
// warnings, run.json): the scan does not match the subject there. Measured on the sample
// (README, Parameters, align): 0.93 aligned at frame 0; a scan 10 % too small or large
// 0.65-0.69, 5 cm off 0.64 (2 cm: 0.83), aligned at frame 6 or 12 (the subject in another pose
// than the scan's) 0.41, upside down 0.06.
constexpr double kLowAlignmentOverlap = 0.75;
// [m] The trajectories at the reference frame lying a median farther than this from the scan's
// nearest vertex: the scan is not on the subject, and deforming it is refused (DeformToTracks).
constexpr double kMaxTrackToScan = 0.25;
// What the warning advises, in the caller's names for "--align none" and "the frame range".
std::string LowAlignmentAdvice(const std::string& align_none, const std::string& frame_range);

// Rigid alignment of `scan` (anywhere in space) to the subject at capture frame `frame`:
// silhouettes, visual hull, AlignScanToHull. CheckScan first; with alignment on (auto, pca),
// a scan whose size is off the hull's by more than kMaxScanScaleRatio is refused, naming
// `scan_name` and the ratio.
Alignment AlignScanToCapture(const Capture& capture, int frame, const TriangleMesh& scan,
                             const PipelineOptions& options,
                             const ProgressCallback& progress = {},
                             const std::string& scan_name = "the scan");

// Every camera's silhouette at one frame, computed once for the silhouette fit and the metrics
// of that frame (the last frame asked is kept).
class FrameSilhouettes {
 public:
  FrameSilhouettes(const Capture& capture, const SilhouetteOptions& options);
  const std::vector<cv::Mat>& At(int frame);
  const std::vector<Camera>& cameras() const { return capture_.calibration.cameras; }

 private:
  const Capture& capture_;
  FrameReader reader_;
  SilhouetteExtractor extractor_;
  int frame_ = -1;
  std::vector<cv::Mat> silhouettes_;
};

struct DeformResult {
  ConstraintSelection selection;  // tracks used, their target vertices
  std::vector<bool> selected;     // N, SPEC's `selected`
  // H x 3, each constraint's position at the reference frame (a late trajectory's is where
  // its vertex carries it back to, from the first pass).
  Eigen::MatrixXd reference_positions;
  int late_constraints = 0;       // of the selection, trajectories unknown at the reference
};

// What each frame of a bake constrains, for the selected trajectories `chosen` (DeformToTracks
// and the add-on's re-solve read these same numbers). A trajectory unknown at a row holds its
// last known position (carried along by its neighbours' motion when carry_radius > 0, see
// PipelineOptions) at missing_weight times its last confidence; before its first known row
// (a late one) it has confidence 0 at its first known position. With `references` (H x 3, the
// constraints at the reference frame) and t_dist > 0 (chosen over time; 0 = chosen once), a
// held constraint with a known one within t_dist of it lets go (confidence 0).
struct HeldTracks {
  std::vector<Eigen::MatrixXd> positions;   // per row, H x 3
  std::vector<Eigen::VectorXd> confidence;  // per row, H
  // Per row, H: the confidence of a point on a mesh component left with no weighted point
  // (LaplacianDeformer::HoldUnweighted; all late, or all let go, as on a scan of loose parts):
  // missing_weight (0.05 when it is 0) times its first known confidence if late, else its
  // last, so the component stays put (at the positions above) until its points are live again.
  std::vector<Eigen::VectorXd> hold;
};
HeldTracks HoldTracks(const TrackResult& tracks, const std::vector<int>& chosen,
                      double missing_weight, const Eigen::MatrixXd& references = {},
                      double t_dist = 0, double carry_radius = 0);

// Deforms the aligned scan (V world metres, F) through every processed frame of `tracks`; the
// reference is the first processed frame. `on_frame(row, V_t)` receives each frame in order.
// With `silhouettes` and options.fit.enabled, each frame is refined against its visual hull
// (silhouette_fit.h). With options.late_tracks, two passes (see there); on_frame gets the
// second. Throws meshcap::Error when no track is known at the reference frame.
DeformResult DeformToTracks(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                            const TrackResult& tracks, const PipelineOptions& options,
                            const std::function<void(int, const Eigen::MatrixXd&)>& on_frame,
                            const ProgressCallback& progress = {},
                            FrameSilhouettes* silhouettes = nullptr);

struct RunResult {
  TrackResult tracks;  // stats.warnings: the run's warnings (the scan's and the alignment's first)
  Alignment alignment;
  DeformResult deform;
  RunMetrics metrics;
  std::vector<std::string> written;  // the files of OUT this run wrote (report.html if it could)
};

// Writes OUT/tracks.npz, OUT/anim.pc2, OUT/metrics.json, OUT/run.json (what was run on) and
// OUT/report.html (with the capture's ground truth when it has one).
//
// Everything that can be checked is checked before tracking: the options, the capture and frame
// range, the scan (CheckScan), OUT and the cache folder (created, written and removed a probe
// file: util/output_files.h), then the alignment at the first processed frame (its visual hull,
// so its voxel budget, and the scan's size against the subject's, with alignment off too). The
// outputs are written into a hidden folder in OUT and moved into place together once all of
// them are complete: a failed or cancelled run leaves OUT's previous outputs as they were. A
// report.html that cannot be made is a warning; the previous run's page is then removed, not
// left beside the new outputs.
RunResult RunPipeline(const std::filesystem::path& capture_dir, const std::filesystem::path& scan,
                      const std::filesystem::path& out_dir, const PipelineOptions& options,
                      const ProgressCallback& progress = {});

}  // namespace meshcap

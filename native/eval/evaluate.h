// `meshcap eval`: a run's output (SPEC section 3) against ground truth (section 4).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "eval/metrics.h"

namespace meshcap {

struct PointError {
  long long count = 0;  // known (frame, track) positions measured
  double mean = 0, median = 0, p95 = 0, max = 0;  // metres, distance to the true surface
};

// The metrics.json measures with ground truth in place of estimates: the run's mesh against the
// exact masks, and the true mesh itself, which tells what each measure can reach on this capture
// (skinning changes volume and triangle shapes; the rasteriser and the masks' coverage rule
// disagree on outline pixels). Means over the processed frames.
struct TruthMetrics {
  bool measured = false;  // false without ground_truth/masks/ or calibration, or with a bad mask
  std::string note;                  // why not measured
  double overlap = 0;                // the run's mesh against ground_truth/masks
  double truth_overlap = 0;          // the true mesh against ground_truth/masks
  double truth_volume_change = 0;    // mean |volume change| of the true mesh against the scan
  double truth_triangle_quality_change = 0;  // mean per-triangle |quality - the scan's|
};

struct EvalReport {
  std::vector<VertexError> frames;  // per processed frame
  double mean = 0, p95 = 0, max = 0;  // per-vertex error [m] over all frames (p95 of the pooled)
  PointError selected_tracks;  // the tracks used as constraints
  PointError all_tracks;
  TruthMetrics truth;
};

// out_dir holds anim.pc2 and tracks.npz; ground_truth holds vertices.npy (and optionally masks/,
// with the capture's calibration.json beside the folder); the scan's faces come from `scan` (the
// file the run animated; its shape, not its placement, is what volume and quality compare
// against). A missing or bad mask only leaves TruthMetrics out (its note names the file, camera
// and frame). Throws std::invalid_argument naming a missing or inconsistent file (vertex counts,
// frame indices outside the ground truth).
EvalReport EvaluateRun(const std::filesystem::path& out_dir,
                       const std::filesystem::path& ground_truth,
                       const std::filesystem::path& scan);

// Why ground_truth/vertices.npy cannot be compared with a run of a scan of `scan_vertices`
// vertices on a capture of `capture_frames` frames (another vertex or frame count, not [F, V, 3]),
// from its header alone; empty when it can. EvaluateRun refuses it with the same words.
std::string GroundTruthMismatch(const std::filesystem::path& ground_truth, int scan_vertices,
                                int capture_frames, const std::string& scan_name,
                                const std::string& capture_name);

void WriteEvalJson(const EvalReport& report, const std::filesystem::path& path);

// Distances of known points (positions F x N x 3 flattened, NaN unknown) to the true surface at
// their frame. truth: F_gt x V x 3 flattened; frames: capture frame of each of the F rows;
// `use`: which of the N tracks to measure (empty = all).
PointError MeasureTrackError(const std::vector<float>& positions, const std::vector<int>& frames,
                             int track_count, const std::vector<float>& truth, int truth_vertices,
                             const Eigen::MatrixXi& F, const std::vector<bool>& use);

}  // namespace meshcap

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

struct EvalReport {
  std::vector<VertexError> frames;  // per processed frame
  double mean = 0, p95 = 0, max = 0;  // per-vertex error [m] over all frames (p95 of the pooled)
  PointError selected_tracks;  // the tracks used as constraints
  PointError all_tracks;
};

// out_dir holds anim.pc2 and tracks.npz; ground_truth holds vertices.npy; the scan's faces come
// from `scan` (the file the run animated). Throws std::invalid_argument naming a missing or
// inconsistent file (vertex counts, frame indices outside the ground truth).
EvalReport EvaluateRun(const std::filesystem::path& out_dir,
                       const std::filesystem::path& ground_truth,
                       const std::filesystem::path& scan);

void WriteEvalJson(const EvalReport& report, const std::filesystem::path& path);

// Distances of known points (positions F x N x 3 flattened, NaN unknown) to the true surface at
// their frame. truth: F_gt x V x 3 flattened; frames: capture frame of each of the F rows;
// `use`: which of the N tracks to measure (empty = all).
PointError MeasureTrackError(const std::vector<float>& positions, const std::vector<int>& frames,
                             int track_count, const std::vector<float>& truth, int truth_vertices,
                             const Eigen::MatrixXi& F, const std::vector<bool>& use);

}  // namespace meshcap

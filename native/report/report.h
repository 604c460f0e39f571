// OUT/report.html: what a run measured, to be read in a browser (issue 9). One self-contained
// page: the paper's Table 1 row for this run, the multi-view silhouette overlap per frame and
// camera (Fig. 6), the vertex error per frame against ground truth when there is one, the
// confidence histogram, and for a few frames and cameras the input frame beside the reprojected
// model (Fig. 5) and the tracks (Fig. 4), and the settings the run used (run.json's "options").
// Plots are SVG written by svg_plot.h, pictures JPEG via OpenCV, both embedded as data URIs.
//
// The report reads only a run's output folder (SPEC section 3), the capture named in run.json
// and, optionally, ground truth (section 4), so `meshcap report OUT` rebuilds it at any time.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "eval/evaluate.h"
#include "eval/metrics.h"
#include "io/pc2.h"

namespace meshcap {

struct ReportOptions {
  int shown_frames = 3;   // processed frames pictured (first, middle, last, ...)
  int shown_cameras = 2;  // cameras pictured per frame, spread over the calibration order
  int picture_size = 320; // longest side of each picture, px (never enlarged)
  int trail = 8;          // processed frames of history drawn behind each selected track
  int histogram_bins = 30;
  bool Check(std::string* error) const;
};

// Everything the page shows, as read from OUT (LoadReportData) or filled by the caller.
struct ReportData {
  std::filesystem::path out_dir;
  std::filesystem::path capture_dir;  // run.json's capture; pictures need its frames
  std::filesystem::path scan;         // run.json's scan
  std::vector<int> frames;            // F processed capture frames
  int track_count = 0;                // N
  std::vector<float> positions;       // F x N x 3 world metres, NaN unknown
  std::vector<float> confidence;      // F x N [1/m], 0 unknown
  std::vector<bool> selected;         // N
  Eigen::MatrixXi faces;              // of the scan
  std::vector<PointsF> vertices;      // F deformed frames (anim.pc2)
  RunMetrics metrics;                 // metrics.json
  std::vector<std::string> warnings;  // run.json's
  // run.json's "options" as (flag name, value as text), the paper's thresholds first; empty
  // for a run.json from before options were recorded.
  std::vector<std::pair<std::string, std::string>> settings;
  std::optional<EvalReport> ground_truth;
  std::string ground_truth_note;      // why ground truth is missing or was not used
};

// Reads OUT/{metrics.json, tracks.npz, anim.pc2, run.json} and the scan named in run.json.
// ground_truth: a ground_truth/ folder, or empty for the capture's own when it has one. A
// ground truth that does not fit the run (other vertex count, frames) is left out with a note.
// Throws std::invalid_argument naming a missing or inconsistent file.
ReportData LoadReportData(const std::filesystem::path& out_dir,
                          const std::filesystem::path& ground_truth = {});

// The Table 1 row (metrics.json's "summary" and counts) plus the ground-truth errors.
struct ReportSummary {
  int frames = 0;
  int features = 0;            // FEAT
  int selected = 0;
  double mean_confidence = 0;  // CV [1/m]
  double overlap = 0;          // OVLP, 0..1, mean over frames
  double volume_change = 0;    // VOL, mean |relative change|
  double triangle_quality = 0; // QLT, mean Frobenius distortion
  double triangle_quality_change = 0;
  std::optional<double> error_mean, error_p95;  // metres, pooled over vertices and frames
};
ReportSummary SummarizeReport(const ReportData& data);

// Writes the page to `html` and returns its size in bytes. Pictures are left out, with a note
// on the page, when the capture cannot be opened.
size_t WriteReport(const ReportData& data, const std::filesystem::path& html,
                   const ReportOptions& options = {});

// Rows (indices into data.frames) pictured: `count` spread evenly from first to last.
std::vector<int> ShownRows(int frames, int count);

// RFC 4648 base64 (for data URIs).
std::string Base64(const std::string& bytes);

}  // namespace meshcap

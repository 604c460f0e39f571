#include "eval/evaluate.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "eval/run_folder.h"
#include "eval/surface_distance.h"
#include "io/capture.h"
#include "io/calibration.h"
#include "io/npy.h"
#include "io/pc2.h"
#include "mesh/mesh_io.h"
#include "util/error.h"
#include "util/output_files.h"

namespace meshcap {

namespace fs = std::filesystem;

namespace {

Eigen::MatrixXd TruthAt(const std::vector<float>& truth, int frame, int vertices) {
  Eigen::MatrixXd V(vertices, 3);
  const float* p = truth.data() + static_cast<size_t>(frame) * vertices * 3;
  for (int v = 0; v < vertices; ++v) V.row(v) << p[3 * v], p[3 * v + 1], p[3 * v + 2];
  return V;
}

PointError Summarise(std::vector<double> distances) {
  PointError error;
  error.count = static_cast<long long>(distances.size());
  if (distances.empty()) return error;
  double sum = 0;
  for (double d : distances) sum += d, error.max = std::max(error.max, d);
  error.mean = sum / distances.size();
  error.median = Percentile(distances, 50);
  error.p95 = Percentile(std::move(distances), 95);
  return error;
}

// The exact silhouettes of one frame, in calibration order (ground_truth/masks/<name>/<frame>.png).
std::vector<cv::Mat> TruthMasks(const fs::path& masks_dir, const std::vector<Camera>& cameras,
                                int frame) {
  char file[32];
  std::snprintf(file, sizeof(file), "%06d.png", frame);
  std::vector<cv::Mat> masks;
  for (const Camera& camera : cameras) {
    const fs::path path = masks_dir / camera.name / file;
    const cv::Mat mask = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
    if (mask.empty())
      ThrowInvalid(path.string(), ": cannot read the exact mask of camera '", camera.name,
                   "', frame ", frame);
    if (mask.cols != camera.width || mask.rows != camera.height)
      ThrowInvalid(path.string(), ": ", mask.cols, "x", mask.rows, ", but camera '", camera.name,
                   "' is ", camera.width, "x", camera.height, " (frame ", frame, ")");
    masks.push_back(mask > 127);
  }
  return masks;
}

// The metrics.json measures against ground_truth/masks for the run (pc2) and the true mesh.
// A bad mask leaves them out, named in the note: the vertex errors stand without them.
TruthMetrics MeasureAgainstMasks(const fs::path& ground_truth, const std::vector<int>& frames,
                                 const Pc2& pc2, const std::vector<float>& truth,
                                 const TriangleMesh& mesh) {
  const fs::path masks_dir = ground_truth / "masks";
  const fs::path calibration_file = ground_truth.parent_path() / "calibration.json";
  TruthMetrics t;
  if (!fs::is_directory(masks_dir)) {
    t.note = masks_dir.string() + " is missing";
    return t;
  }
  if (!fs::exists(calibration_file)) {
    t.note = calibration_file.string() + " is missing (the masks need the cameras)";
    return t;
  }
  if (frames.empty()) return t;
  const int vertices = static_cast<int>(mesh.V.rows());
  try {
    const std::vector<Camera> cameras = ReadCalibrationJson(calibration_file).cameras;
    for (size_t i = 0; i < frames.size(); ++i) {
      const std::vector<cv::Mat> masks = TruthMasks(masks_dir, cameras, frames[i]);
      const Eigen::MatrixXd deformed = pc2.samples[i].cast<double>();
      const FrameMetrics ours = MeasureFrame(frames[i], cameras, masks, mesh.V, deformed, mesh.F);
      const FrameMetrics exact = MeasureFrame(frames[i], cameras, masks, mesh.V,
                                              TruthAt(truth, frames[i], vertices), mesh.F);
      t.overlap += ours.overlap;
      t.truth_overlap += exact.overlap;
      t.truth_volume_change += std::abs(exact.volume_change);
      t.truth_triangle_quality_change += exact.triangle_quality_change;
    }
  } catch (const std::invalid_argument& e) {
    TruthMetrics failed;
    failed.note = e.what();
    return failed;
  }
  const double n = static_cast<double>(frames.size());
  t.overlap /= n, t.truth_overlap /= n, t.truth_volume_change /= n;
  t.truth_triangle_quality_change /= n;
  t.measured = true;
  return t;
}

}  // namespace

PointError MeasureTrackError(const std::vector<float>& positions, const std::vector<int>& frames,
                             int track_count, const std::vector<float>& truth, int truth_vertices,
                             const Eigen::MatrixXi& F, const std::vector<bool>& use) {
  std::vector<double> distances;
  for (size_t row = 0; row < frames.size(); ++row) {
    const SurfaceDistance surface(TruthAt(truth, frames[row], truth_vertices), F);
    for (int n = 0; n < track_count; ++n) {
      if (!use.empty() && !use[n]) continue;
      const float* p = positions.data() + (row * track_count + n) * 3;
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) continue;
      distances.push_back(surface(Eigen::Vector3d(p[0], p[1], p[2])));
    }
  }
  return Summarise(std::move(distances));
}

namespace {

// The frame count of the capture the run tracked: run.json's capture_frames, or for a run.json
// written before it was recorded, its capture's as opened now (trimmed, as the run may have
// been); -1 when neither tells (no run.json, the capture gone).
int RunCaptureFrames(const fs::path& out_dir, std::string* capture) {
  const fs::path run_file = out_dir / "run.json";
  if (!fs::exists(run_file)) return -1;
  const nlohmann::json run = ReadRunJsonFile(run_file);
  if (run.contains("capture") && run["capture"].is_string())
    *capture = run["capture"].get<std::string>();
  if (run.contains("capture_frames") && run["capture_frames"].is_number_integer())
    return run["capture_frames"].get<int>();
  if (capture->empty()) return -1;
  try {
    CaptureOptions open;
    open.trim = true;
    open.check_frame_sizes = false;
    return OpenCapture(*capture, open).frame_count;
  } catch (const std::exception&) {
    return -1;
  }
}

std::string ShapeMismatch(const fs::path& truth_file, const std::vector<size_t>& shape,
                          int scan_vertices, int capture_frames, const std::string& scan_name,
                          const std::string& capture_name) {
  if (shape.size() != 3 || shape[2] != 3) return Concat(truth_file.string(), ": expected [F, V, 3]");
  // Ground truth of another frame count belongs to another capture (or one with a frame
  // dropped from every camera): frame f of the run would be compared with another moment.
  if (capture_frames >= 0 && static_cast<int>(shape[0]) != capture_frames)
    return Concat(truth_file.string(), ": ", shape[0], " frames, but the run's capture ",
                  capture_name, " has ", capture_frames,
                  ": its frames would be compared with other moments of the ground truth");
  if (scan_vertices >= 0 && static_cast<int>(shape[1]) != scan_vertices)
    return Concat(scan_name, ": ", scan_vertices, " vertices, but ", truth_file.string(), " has ",
                  shape[1]);
  return "";
}

}  // namespace

std::string GroundTruthMismatch(const fs::path& ground_truth, int scan_vertices,
                                int capture_frames, const std::string& scan_name,
                                const std::string& capture_name) {
  const fs::path truth_file = ground_truth / "vertices.npy";
  try {
    return ShapeMismatch(truth_file, ReadNpyShape(truth_file), scan_vertices, capture_frames,
                         scan_name, capture_name);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
}

EvalReport EvaluateRun(const fs::path& out_dir, const fs::path& ground_truth,
                       const fs::path& scan) {
  CheckRunFolder(out_dir);
  const fs::path truth_file = ground_truth / "vertices.npy";
  const NpyArray truth_npy = ReadNpy(truth_file);
  std::string capture;
  const int capture_frames = RunCaptureFrames(out_dir, &capture);
  const TriangleMesh mesh = ReadTriangleMesh(scan);
  const std::string mismatch = ShapeMismatch(truth_file, truth_npy.shape,
                                             static_cast<int>(mesh.V.rows()), capture_frames,
                                             scan.string(), capture);
  if (!mismatch.empty()) ThrowInvalid(mismatch);
  const int truth_frames = static_cast<int>(truth_npy.shape[0]);
  const int vertices = static_cast<int>(truth_npy.shape[1]);
  const std::vector<float> truth = truth_npy.ToFloat();
  for (size_t i = 0; i < truth.size(); ++i)
    if (!std::isfinite(truth[i]))
      ThrowInvalid(truth_file.string(), ": frame ", i / (3 * static_cast<size_t>(vertices)),
                   ", vertex ", i / 3 % vertices, " is not a finite number (", truth[i], ")");

  const fs::path tracks_file = out_dir / "tracks.npz";
  const auto arrays = ReadNpz(tracks_file);
  const NpyArray& frames_npy = NpzMember(arrays, "frames", tracks_file);
  const NpyArray& positions_npy = NpzMember(arrays, "positions", tracks_file);
  const NpyArray& selected_npy = NpzMember(arrays, "selected", tracks_file);
  std::vector<int> frames(frames_npy.size());
  std::memcpy(frames.data(), frames_npy.bytes.data(), frames.size() * 4);
  for (int f : frames)
    if (f < 0 || f >= truth_frames)
      ThrowInvalid(tracks_file.string(), ": frame ", f, " is outside the ground truth's ",
                   truth_frames, " frames");
  const int track_count = positions_npy.shape.size() == 3 ? static_cast<int>(positions_npy.shape[1]) : 0;
  std::vector<bool> selected(track_count);
  for (int n = 0; n < track_count; ++n) selected[n] = selected_npy.bytes[n] != 0;
  const std::vector<float> positions = positions_npy.ToFloat();

  EvalReport report;
  const fs::path pc2_file = out_dir / "anim.pc2";
  const Pc2 pc2 = ReadPc2(pc2_file);
  if (pc2.samples.size() != frames.size())
    ThrowInvalid(pc2_file.string(), ": ", pc2.samples.size(), " samples for ", frames.size(),
                 " frames in ", tracks_file.string());
  std::vector<double> pooled;
  double sum = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    const Eigen::MatrixXd deformed = pc2.samples[i].cast<double>();
    if (deformed.rows() != vertices)
      ThrowInvalid(pc2_file.string(), ": ", deformed.rows(), " vertices, ground truth ", vertices);
    const Eigen::MatrixXd expected = TruthAt(truth, frames[i], vertices);
    report.frames.push_back(MeasureVertexError(frames[i], deformed, expected));
    for (Eigen::Index v = 0; v < deformed.rows(); ++v) {
      const double e = (deformed.row(v) - expected.row(v)).norm();
      pooled.push_back(e);
      sum += e;
      report.max = std::max(report.max, e);
    }
  }
  report.mean = pooled.empty() ? 0 : sum / pooled.size();

  report.truth = MeasureAgainstMasks(ground_truth, frames, pc2, truth, mesh);
  report.p95 = Percentile(std::move(pooled), 95);
  report.selected_tracks =
      MeasureTrackError(positions, frames, track_count, truth, vertices, mesh.F, selected);
  report.all_tracks = MeasureTrackError(positions, frames, track_count, truth, vertices, mesh.F, {});
  return report;
}

void WriteEvalJson(const EvalReport& report, const fs::path& path) {
  auto points = [](const PointError& e) {
    return nlohmann::json{{"count", e.count}, {"mean", e.mean}, {"median", e.median},
                          {"p95", e.p95}, {"max", e.max}};
  };
  nlohmann::json root;
  root["format"] = "meshcap.eval.v1";
  root["vertex_error"] = {{"mean", report.mean}, {"p95", report.p95}, {"max", report.max}};
  for (const VertexError& e : report.frames)
    root["frames"].push_back({{"frame", e.frame}, {"mean", e.mean}, {"p95", e.p95}, {"max", e.max}});
  root["selected_tracks"] = points(report.selected_tracks);
  root["all_tracks"] = points(report.all_tracks);
  const TruthMetrics& t = report.truth;
  if (t.measured)
    root["ground_truth_metrics"] = {{"overlap", t.overlap},
                                    {"truth_overlap", t.truth_overlap},
                                    {"truth_volume_change", t.truth_volume_change},
                                    {"truth_triangle_quality_change", t.truth_triangle_quality_change}};
  else
    root["ground_truth_metrics"] = {{"note", t.note}};
  WriteFileAtomically(path, root.dump(2) + "\n");
}

}  // namespace meshcap

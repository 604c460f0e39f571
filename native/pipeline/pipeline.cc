#include "pipeline/pipeline.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "io/frame_reader.h"
#include "io/npy.h"
#include "io/pc2.h"
#include "mesh/geometry.h"
#include "mesh/mesh_io.h"
#include "report/report.h"
#include "silhouette/silhouette.h"
#include "util/error.h"

namespace meshcap {

namespace fs = std::filesystem;

bool PipelineOptions::Check(std::string* error) const {
  std::string why;
  if (!track.Check(&why)) return *error = "track: " + why, false;
  if (!hull.Check(&why)) return *error = "hull: " + why, false;
  if (!align.Check(&why)) return *error = "align: " + why, false;
  if (!selection.Check(&why)) return *error = "selection: " + why, false;
  if (!deform.Check(&why)) return *error = "deform: " + why, false;
  if (!fit.Check(&why)) return *error = "fit: " + why, false;
  if (!(missing_weight >= 0 && missing_weight <= 1))
    return *error = "missing_weight must be in [0, 1]", false;
  return true;
}

namespace {

class Stopwatch {
 public:
  double Lap() {
    const auto now = std::chrono::steady_clock::now();
    const double seconds = std::chrono::duration<double>(now - last_).count();
    last_ = now;
    return seconds;
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

void CheckOptions(const PipelineOptions& options) {
  std::string error;
  if (!options.Check(&error)) ThrowInvalid("options: ", error);
}

}  // namespace

Alignment AlignScanToCapture(const Capture& capture, int frame, const TriangleMesh& scan,
                             const PipelineOptions& options, const ProgressCallback& progress) {
  CheckOptions(options);
  if (frame < 0 || frame >= capture.frame_count)
    ThrowInvalid(capture.root.string(), ": frame ", frame, " is outside the capture's ",
                 capture.frame_count, " frames");
  FrameSilhouettes frame_silhouettes(capture, options.track.silhouettes);
  const std::vector<cv::Mat>& silhouettes = frame_silhouettes.At(frame);
  Eigen::MatrixXd hull_points;
  if (options.align.mode != AlignMode::kNone) {
    const VisualHull hull =
        CarveVisualHull(capture.calibration.cameras, silhouettes, options.hull, progress);
    hull_points = hull.V;
  }
  return AlignScanToHull(scan.V, scan.F, hull_points, capture.calibration.cameras, silhouettes,
                         options.align);
}

FrameSilhouettes::FrameSilhouettes(const Capture& capture, const SilhouetteOptions& options)
    : capture_(capture), reader_(capture), extractor_(capture, reader_, options) {}

const std::vector<cv::Mat>& FrameSilhouettes::At(int frame) {
  if (frame != frame_) {
    silhouettes_.resize(capture_.cameras.size());
    for (size_t c = 0; c < silhouettes_.size(); ++c)
      silhouettes_[c] = extractor_.Compute(static_cast<int>(c), frame);
    frame_ = frame;
  }
  return silhouettes_;
}

DeformResult DeformToTracks(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                            const TrackResult& tracks, const PipelineOptions& options,
                            const std::function<void(int, const Eigen::MatrixXd&)>& on_frame,
                            const ProgressCallback& progress, FrameSilhouettes* silhouettes) {
  CheckOptions(options);
  const int frames = static_cast<int>(tracks.frames.size());
  const int N = tracks.trajectory_count;
  if (frames == 0 || N == 0) throw Error("deformation: there are no tracks to follow");
  auto position = [&](int row, int n) {
    const float* p = tracks.positions.data() + (static_cast<size_t>(row) * N + n) * 3;
    return Eigen::Vector3d(p[0], p[1], p[2]);
  };
  auto confidence = [&](int row, int n) {
    return static_cast<double>(tracks.confidence[static_cast<size_t>(row) * N + n]);
  };

  Eigen::MatrixXd reference(N, 3);
  Eigen::VectorXd reference_confidence(N);
  for (int n = 0; n < N; ++n) {
    reference.row(n) = position(0, n);
    reference_confidence[n] = confidence(0, n);
  }
  DeformResult result;
  result.selection = SelectConstraints(reference, reference_confidence, V, options.selection);
  const std::vector<int>& chosen = result.selection.tracks;
  if (chosen.empty())
    throw Error(Concat("deformation: no track is known at the first processed frame (",
                       tracks.frames.front(), "); start the frame range where the subject is seen"));
  result.selected.assign(N, false);
  for (int n : chosen) result.selected[n] = true;

  const int H = static_cast<int>(chosen.size());
  Eigen::MatrixXd reference_points(H, 3);
  for (int h = 0; h < H; ++h) reference_points.row(h) = reference.row(chosen[h]);
  LaplacianDeformer deformer(options.deform);
  deformer.Precompute(V, F, result.selection.target_vertices, reference_points);

  std::unique_ptr<SilhouetteFitter> fitter;
  if (silhouettes && options.fit.enabled)
    fitter = std::make_unique<SilhouetteFitter>(V, F, result.selection.target_vertices,
                                                options.fit, options.deform);

  ProgressReporter reporter(progress);
  Eigen::MatrixXd points = reference_points, held = reference_points;
  Eigen::VectorXd weights(H), held_confidence(H);
  for (int h = 0; h < H; ++h) held_confidence[h] = reference_confidence[chosen[h]];
  for (int row = 0; row < frames; ++row) {
    for (int h = 0; h < H; ++h) {
      const Eigen::Vector3d p = position(row, chosen[h]);
      const double c = confidence(row, chosen[h]);
      if (p.allFinite() && c > 0) {
        points.row(h) = held.row(h) = p;
        weights[h] = held_confidence[h] = c;
      } else {
        points.row(h) = held.row(h);
        weights[h] = options.missing_weight * held_confidence[h];
      }
    }
    Eigen::MatrixXd V_t = deformer.Solve(points, weights);
    if (fitter) {
      const VisualHull hull =
          CarveVisualHull(silhouettes->cameras(), silhouettes->At(tracks.frames[row]), options.hull);
      V_t = fitter->Fit(V_t, hull);
    }
    on_frame(row, V_t);
    reporter.Report({"deform", "", tracks.frames[row], (row + 1.0) / frames});
  }
  return result;
}

RunResult RunPipeline(const fs::path& capture_dir, const fs::path& scan_path,
                      const fs::path& out_dir, const PipelineOptions& options,
                      const ProgressCallback& progress) {
  CheckOptions(options);
  const Capture capture = OpenCapture(capture_dir);
  MeshReadResult scan = ReadMesh(scan_path);
  // Blender keeps vertex positions in float32: rounding here makes a bake in Blender start from
  // exactly the numbers the CLI uses, so both give the same animation.
  scan.mesh.V = scan.mesh.V.cast<float>().cast<double>();
  fs::create_directories(out_dir);
  RunResult result;
  Stopwatch clock;

  result.tracks = TrackCapture(capture_dir, options.track, options.run, progress);
  result.metrics.timing["track"] = clock.Lap();
  const int reference_frame = result.tracks.frames.front();

  result.alignment = AlignScanToCapture(capture, reference_frame, scan.mesh, options, progress);
  const Eigen::MatrixXd V = result.alignment.Apply(scan.mesh.V);
  result.metrics.timing["align"] = clock.Lap();

  // Frames stream to the point cache; metrics need the silhouettes of the same frame.
  FrameSilhouettes silhouettes(capture, options.track.silhouettes);
  Pc2Writer pc2(out_dir / "anim.pc2", static_cast<int>(V.rows()),
                static_cast<float>(reference_frame));
  double measure_seconds = 0;
  result.deform = DeformToTracks(
      V, scan.mesh.F, result.tracks, options,
      [&](int row, const Eigen::MatrixXd& V_t) {
        pc2.Append(V_t.cast<float>());
        if (!options.measure) return;
        Stopwatch measure;
        const int frame = result.tracks.frames[row];
        result.metrics.frames.push_back(MeasureFrame(frame, capture.calibration.cameras,
                                                     silhouettes.At(frame), V, V_t, scan.mesh.F));
        measure_seconds += measure.Lap();
      },
      progress, &silhouettes);
  pc2.Close();
  result.metrics.timing["deform"] = clock.Lap() - measure_seconds;
  result.metrics.timing["measure"] = measure_seconds;

  // tracks.npz with the constraint selection.
  const TrackResult& tracks = result.tracks;
  const size_t F = tracks.frames.size(), N = tracks.trajectory_count;
  std::vector<int32_t> frames(tracks.frames.begin(), tracks.frames.end());
  std::unique_ptr<bool[]> selected(new bool[N]);
  for (size_t n = 0; n < N; ++n) selected[n] = result.deform.selected[n];
  WriteNpz(out_dir / "tracks.npz",
           {{"positions", NpyArray::Float32({F, N, 3}, tracks.positions.data())},
            {"confidence", NpyArray::Float32({F, N}, tracks.confidence.data())},
            {"frames", NpyArray::Int32({F}, frames.data())},
            {"selected", NpyArray::Bool({N}, selected.get())}});

  result.metrics.features = tracks.trajectory_count;
  result.metrics.selected = static_cast<int>(result.deform.selection.tracks.size());
  result.metrics.mean_confidence = tracks.stats.mean_confidence;
  result.metrics.scan_volume = SignedVolume(V, scan.mesh.F);
  result.metrics.scan_triangle_quality = MeanTriangleQuality(V, scan.mesh.F);
  WriteMetricsJson(result.metrics, out_dir / "metrics.json");

  nlohmann::json run;
  run["format"] = "meshcap.run.v1";
  run["capture"] = fs::absolute(capture_dir).string();
  run["scan"] = fs::absolute(scan_path).string();
  run["frames"] = frames;
  run["alignment"] = {{"R", {{result.alignment.R(0, 0), result.alignment.R(0, 1), result.alignment.R(0, 2)},
                             {result.alignment.R(1, 0), result.alignment.R(1, 1), result.alignment.R(1, 2)},
                             {result.alignment.R(2, 0), result.alignment.R(2, 1), result.alignment.R(2, 2)}}},
                      {"t", {result.alignment.t.x(), result.alignment.t.y(), result.alignment.t.z()}},
                      {"overlap", result.alignment.overlap},
                      {"icp_rms", result.alignment.icp_rms}};
  run["selected_tracks"] = result.deform.selection.tracks;
  run["target_vertices"] = result.deform.selection.target_vertices;
  run["warnings"] = tracks.stats.warnings;
  std::ofstream(out_dir / "run.json") << run.dump(2) << "\n";

  if (options.report) {
    // Built from the files just written, as `meshcap report OUT` does; its time goes into
    // metrics.json afterwards. The outputs above stand even when the page cannot be made.
    Stopwatch report_clock;
    try {
      WriteReport(LoadReportData(out_dir), out_dir / "report.html");
    } catch (const std::exception& e) {
      result.tracks.stats.warnings.push_back(Concat("report.html not written: ", e.what()));
    }
    result.metrics.timing["report"] = report_clock.Lap();
    WriteMetricsJson(result.metrics, out_dir / "metrics.json");
  }
  return result;
}

}  // namespace meshcap

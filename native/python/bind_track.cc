// meshcap._core.track: hybrid 3D point tracking from Python (GIL released while it runs).
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cstring>
#include <optional>

#include "python/bindings.h"
#include "python/progress.h"
#include "track/tracker.h"
#include "util/error.h"

namespace py = pybind11;

namespace meshcap::python {

namespace {

template <typename T>
py::array_t<T> ToArray(const std::vector<T>& data, std::vector<py::ssize_t> shape) {
  py::array_t<T> array(shape);
  if (!data.empty()) std::memcpy(array.mutable_data(), data.data(), data.size() * sizeof(T));
  return array;
}

py::dict Track(const std::filesystem::path& capture_dir, double t_match, double t_conf,
               double median_conf,
               double t_sil, double tr_sil, double sil_consistency, double epipolar_px, const std::string& flow,
               std::optional<std::pair<int, int>> frames, const std::string& cache_dir,
               int max_features, double contrast_threshold, double merge_distance,
               bool multi_view, int threads, int flow_margin, bool guided, int corners,
               double visibility_slack, double max_fb_error, bool flow_subject,
               double recover_depth, double recover_band, bool trim,
               const py::object& progress) {
  TrackOptions options;
  options.matching.ratio = t_match;
  options.t_conf = t_conf;
  options.min_median_confidence = median_conf;
  options.tr_sil_fraction = t_sil;
  options.tr_sil = tr_sil;
  options.min_silhouette_consistency = sil_consistency;
  options.matching.max_epipolar_px = epipolar_px;
  options.flow.backend = ParseFlowBackend(flow);
  options.features.max_features = max_features;
  options.features.contrast_threshold = contrast_threshold;
  options.merge_distance_m = merge_distance;
  options.multi_view = multi_view;
  options.threads = threads;
  options.flow_margin_px = flow_margin;
  options.matching.guided = guided;
  options.features.corners = corners;
  options.visibility_slack_m = visibility_slack;
  options.flow_validity.max_fb_error = max_fb_error;
  options.flow_subject_only = flow_subject;
  options.silhouettes.multiview_depth = recover_depth;
  options.silhouettes.multiview_band = recover_band;
  TrackRunOptions run;
  if (frames) run.frame_begin = frames->first, run.frame_end = frames->second;
  run.cache_dir = cache_dir;
  run.trim = trim;
  // Before TrackCapture's own check, whose message names the C++ field.
  std::string error;
  if (!options.Check(&error)) ThrowInvalid(KeywordMessage(error));

  std::optional<py::error_already_set> callback_error;
  const ProgressCallback callback = WrapProgress(progress, &callback_error);
  TrackResult result;
  try {
    py::gil_scoped_release release;
    result = TrackCapture(capture_dir, options, run, callback);
  } catch (const Cancelled&) {
    if (callback_error) throw std::move(*callback_error);
    throw;
  }

  const py::ssize_t F = static_cast<py::ssize_t>(result.frames.size());
  const py::ssize_t N = result.trajectory_count;
  std::vector<int32_t> frame_indices(result.frames.begin(), result.frames.end());
  std::vector<int32_t> cameras;
  for (const auto& pair : result.cameras) cameras.push_back(pair[0]), cameras.push_back(pair[1]);
  std::vector<int32_t> merged(result.merged_tracks.begin(), result.merged_tracks.end());
  py::array_t<bool> selected(N);
  std::fill(selected.mutable_data(), selected.mutable_data() + N, false);
  const auto& s = result.stats;
  py::dict stats(py::arg("camera_pairs") = s.camera_pairs, py::arg("features") = s.features,
                 py::arg("correspondences") = s.correspondences,
                 py::arg("tracks_2d") = s.tracks_2d,
                 py::arg("tracks_confident") = s.tracks_confident,
                 py::arg("tracks_silhouette") = s.tracks_silhouette, py::arg("tr_sil") = s.tr_sil,
                 py::arg("tr_sil_fraction") = s.tr_sil_fraction,
                 py::arg("tr_sil_views") = s.tr_sil_views,
                 py::arg("mean_confidence") = s.mean_confidence, py::arg("resumed") = s.resumed,
                 py::arg("warnings") = s.warnings);
  return py::dict(py::arg("positions") = ToArray(result.positions, {F, N, 3}),
                  py::arg("confidence") = ToArray(result.confidence, {F, N}),
                  py::arg("frames") = ToArray(frame_indices, {F}),
                  py::arg("selected") = selected,
                  py::arg("cameras") = ToArray(cameras, {N, 2}),
                  py::arg("merged") = ToArray(merged, {N}), py::arg("stats") = stats);
}

}  // namespace

void BindTrack(py::module_& m) {
  const TrackOptions d;
  m.def("track", &Track, py::arg("capture_dir"), py::kw_only(),
        py::arg("t_match") = d.matching.ratio, py::arg("t_conf") = d.t_conf,
        py::arg("median_conf") = d.min_median_confidence,
        py::arg("t_sil") = d.tr_sil_fraction, py::arg("tr_sil") = d.tr_sil,
        py::arg("sil_consistency") = d.min_silhouette_consistency,
        py::arg("epipolar_px") = d.matching.max_epipolar_px, py::arg("flow") = "fast",
        py::arg("frames") = py::none(), py::arg("cache_dir") = "",
        py::arg("max_features") = d.features.max_features,
        py::arg("contrast_threshold") = d.features.contrast_threshold,
        py::arg("merge_distance") = d.merge_distance_m, py::arg("multi_view") = d.multi_view,
        py::arg("threads") = d.threads, py::arg("flow_margin") = d.flow_margin_px,
        py::arg("guided") = d.matching.guided, py::arg("corners") = d.features.corners,
        py::arg("visibility_slack") = d.visibility_slack_m,
        py::arg("max_fb_error") = d.flow_validity.max_fb_error,
        py::arg("flow_subject") = d.flow_subject_only,
        py::arg("recover_depth") = d.silhouettes.multiview_depth,
        py::arg("recover_band") = d.silhouettes.multiview_band, py::arg("trim") = false,
        py::arg("progress") = py::none(),
        "Hybrid SIFT + flow 3D point tracking (paper section 4). Returns a dict: positions "
        "float32 [F, N, 3] (NaN unknown), confidence float32 [F, N] (1/m, 0 unknown), frames "
        "int32 [F], selected bool [N] (all False), cameras int32 [N, 2] (camera pair of each "
        "trajectory), merged int32 [N] (tracks merged into it), stats (counts). frames=(a, b) "
        "processes a .. b-1; trim=True cuts cameras with different frame counts to the "
        "shortest. progress(dict(stage, camera, frame, fraction)) returning False "
        "cancels (CancelledError; a cache_dir can resume). ValueError for bad input, "
        "meshcap.Error when nothing is found.");
}

}  // namespace meshcap::python

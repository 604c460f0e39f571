// meshcap._core.run / align_scan / deform_tracks: the pipeline's stages for the add-on, with the
// same options as `meshcap run` (keyword arguments, see OptionsFromKwargs).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <mutex>
#include <optional>
#include <type_traits>

#include "io/frame_reader.h"
#include "mesh/geometry.h"
#include "mesh/triangle_mesh.h"
#include "silhouette/silhouette.h"
#include "pipeline/pipeline.h"
#include "pipeline/run_options.h"
#include "track/tracker.h"
#include "python/bindings.h"
#include "python/progress.h"
#include "util/error.h"
#include "util/nearest_name.h"

namespace py = pybind11;

namespace meshcap::python {

namespace {

using ArrayF = py::array_t<float, py::array::c_style | py::array::forcecast>;
using ArrayD = py::array_t<double, py::array::c_style | py::array::forcecast>;
using ArrayI = py::array_t<int, py::array::c_style | py::array::forcecast>;

// The keyword of a flag of run_options.h: its name in snake case, except where the keyword
// keeps more of the field's name.
std::string Keyword(const std::string& flag) {
  if (flag == "contrast") return "contrast_threshold";
  if (flag == "fb-error") return "max_fb_error";
  if (flag == "contour-proxy") return "contour_proxy_vertices";
  std::string keyword = flag;
  std::replace(keyword.begin(), keyword.end(), '-', '_');
  return keyword;
}

// Every row with a field, by its keyword.
const FieldNames& FieldKeywords() {
  static const FieldNames names = [] {
    FieldNames out;
    const PipelineOptions o;
    auto add = [&](const char* flag, const char* field, const auto&) {
      if (field) out.emplace_back(field, Keyword(flag));
    };
    VisitTrackOptions(o.track, add);
    VisitPipelineOptions(o, add);
    return out;
  }();
  return names;
}

// visit(keyword, field&) for every keyword of run / align_scan / deform_tracks / FrameFits:
// the flags of run_options.h, then the Python-only seed and flow_margin.
template <typename Visit>
void VisitKeywords(PipelineOptions& o, Visit&& visit) {
  auto row = [&](const char* flag, const char*, auto& field) { visit(Keyword(flag), field); };
  VisitTrackOptions(o.track, row);
  VisitPipelineOptions(o, row);
  visit("seed", o.selection.seed);
  visit("flow_margin", o.track.flow_margin_px);
}

template <typename T>
void SetFromPython(const py::handle& value, T& field) {
  if constexpr (std::is_same_v<T, FlowBackend>) field = ParseFlowBackend(value.cast<std::string>());
  else if constexpr (std::is_same_v<T, AlignMode>) field = ParseAlignMode(value.cast<std::string>());
  else field = value.cast<T>();
}

template <typename T>
py::object ToPython(const T& value) {
  if constexpr (std::is_same_v<T, FlowBackend>) return py::str(FlowBackendName(value));
  else if constexpr (std::is_same_v<T, AlignMode>) return py::str(AlignModeName(value));
  else return py::cast(value);
}

// The keywords in their order, for run()'s help.
const std::string& KeywordList() {
  static const std::string list = [] {
    std::string out;
    PipelineOptions o;
    VisitKeywords(o, [&](const std::string& keyword, auto&) {
      out += (out.empty() ? "" : ", ") + keyword;
    });
    return out + ", frame_range=(a, b), cache_dir";
  }();
  return list;
}

// " (did you mean t_dist?)" for a keyword two edits or fewer from a known one.
std::string Suggestion(const std::string& key) {
  std::vector<std::string> keywords = {"frame_range", "cache_dir"};
  PipelineOptions o;
  VisitKeywords(o, [&](const std::string& keyword, auto&) { keywords.push_back(keyword); });
  const std::string best = NearestName(key, keywords);
  return best.empty() ? " (help(meshcap._core.run) lists them)"
                      : " (did you mean " + best + "?)";
}

const std::string& RunDoc() {
  static const std::string doc =
      "meshcap run: writes OUT/tracks.npz, anim.pc2, metrics.json, run.json. Options as "
      "keywords, each a flag of meshcap run in snake case (README, Parameters): " +
      KeywordList();
  return doc;
}

// The add-on's settings by name; an unknown name is a ValueError (no silent typos).
PipelineOptions OptionsFromKwargs(const py::kwargs& kwargs) {
  PipelineOptions o;
  for (const auto& [key_object, value] : kwargs) {
    const std::string key = py::str(key_object);
    try {
      bool known = true;
      if (key == "frame_range") {
        if (!value.is_none()) {
          const auto range = value.cast<std::pair<int, int>>();
          o.run.frame_begin = range.first;
          o.run.frame_end = range.second;
        }
      } else if (key == "cache_dir") {
        o.run.cache_dir = value.cast<std::string>();
      } else {
        known = false;
        VisitKeywords(o, [&](const std::string& keyword, auto& field) {
          if (known || keyword != key) return;
          SetFromPython(value, field);
          known = true;
        });
      }
      if (!known) ThrowInvalid("unknown option '", key, "'", Suggestion(key));
    } catch (const py::cast_error&) {
      // pybind11's own text names neither the keyword nor the value.
      ThrowInvalid("option '", key, "': ", std::string(py::repr(value)), " (",
                   std::string(py::str(value.get_type().attr("__name__"))),
                   ") is not of its type (see help(meshcap._core.run))");
    }
  }
  std::string error;
  // A message that names no field keeps its "options: ".
  if (!o.Check(&error)) ThrowInvalid(KeywordMessage("options: " + error));
  return o;
}

TrackResult TracksFromArrays(const ArrayF& positions, const ArrayF& confidence,
                             const ArrayI& frames) {
  if (positions.ndim() != 3 || positions.shape(2) != 3)
    ThrowInvalid("positions must be [F, N, 3]");
  const py::ssize_t F = positions.shape(0), N = positions.shape(1);
  if (confidence.ndim() != 2 || confidence.shape(0) != F || confidence.shape(1) != N)
    ThrowInvalid("confidence must be [F, N] like positions");
  if (frames.ndim() != 1 || frames.shape(0) != F) ThrowInvalid("frames must be [F]");
  TrackResult tracks;
  tracks.trajectory_count = static_cast<int>(N);
  tracks.positions.assign(positions.data(), positions.data() + F * N * 3);
  tracks.confidence.assign(confidence.data(), confidence.data() + F * N);
  tracks.frames.assign(frames.data(), frames.data() + F);
  return tracks;
}

Eigen::MatrixXd Matrix3(const ArrayD& a, const char* name) {
  if (a.ndim() != 2 || a.shape(1) != 3) ThrowInvalid(name, " must be N x 3");
  Eigen::MatrixXd m(a.shape(0), 3);
  for (py::ssize_t i = 0; i < a.shape(0); ++i)
    for (int k = 0; k < 3; ++k) m(i, k) = a.at(i, k);
  return m;
}

Eigen::MatrixXi Faces(const ArrayI& a) {
  if (a.ndim() != 2 || a.shape(1) != 3) ThrowInvalid("F must be #F x 3");
  Eigen::MatrixXi m(a.shape(0), 3);
  for (py::ssize_t i = 0; i < a.shape(0); ++i)
    for (int k = 0; k < 3; ++k) m(i, k) = a.at(i, k);
  return m;
}

// The scan of the fits, which index V by F unchecked.
Eigen::MatrixXi ScanFaces(const Eigen::MatrixXd& V, const ArrayI& F, const std::string& what) {
  Eigen::MatrixXi m = Faces(F);
  ValidateMesh(V, m, what);
  return m;
}

// A capture's silhouettes (frame by frame, the last one kept) for re-applying the contour fit
// and the part fit to frames solved again in Blender.
class PyFrameFits {
 public:
  PyFrameFits(const std::filesystem::path& capture_dir, const PipelineOptions& options)
      : options_(options),
        capture_(OpenCapture(capture_dir, {.trim = options.run.trim})),
        silhouettes_(capture_, options.track.silhouettes) {}
  Eigen::MatrixXd Contour(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                          const std::vector<int>& held, const Eigen::MatrixXd& V_t, int frame,
                          const std::vector<bool>& pinned) {
    const std::lock_guard<std::mutex> lock(mutex_);  // called without the GIL
    const std::vector<cv::Mat>& silhouettes = Silhouettes(frame);
    // Re-solving many frames keeps the scan and (mostly) the handles: the welded Laplacian is
    // built again only when they change.
    if (!contour_ || contour_scan_.Changed(V, F, held)) {
      contour_.emplace(V, F, held, options_.contour, options_.deform.weld_distance);
      contour_scan_ = {held, V, F};
    }
    return contour_->Fit(V_t, silhouettes_.cameras(), silhouettes, pinned);
  }
  // `previous`: the fitted frame before `frame` (empty: none, a first frame).
  Eigen::MatrixXd Parts(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                        const std::vector<int>& held, const Eigen::MatrixXd& V_t, int frame,
                        const Eigen::MatrixXd& previous) {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (V_t.rows() != V.rows()) ThrowInvalid("FrameFits.parts: V_t must be ", V.rows(), " x 3");
    if (!parts_ || parts_scan_.Changed(V, F, held)) {
      parts_.emplace(V, F, held, options_.part_fit, options_.deform.weld_distance);
      parts_scan_ = {held, V, F};
    }
    if (!options_.part_fit.enabled || parts_->empty()) return V_t;  // no silhouettes read
    parts_->Continue(previous);
    return parts_->Fit(V_t, silhouettes_.cameras(), Silhouettes(frame));
  }

 private:
  struct Scan {
    std::vector<int> held;
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    bool Changed(const Eigen::MatrixXd& V2, const Eigen::MatrixXi& F2,
                 const std::vector<int>& held2) const {
      return held2 != held || V2.rows() != V.rows() || F2.rows() != F.rows() || V2 != V ||
             F2 != F;
    }
  };
  const std::vector<cv::Mat>& Silhouettes(int frame) {
    if (frame < 0 || frame >= capture_.frame_count)
      ThrowInvalid(capture_.root.string(), ": frame ", frame, " is outside the capture's ",
                   capture_.frame_count, " frames");
    return silhouettes_.At(frame);
  }
  std::mutex mutex_;
  std::optional<ContourFitter> contour_;
  std::optional<PartFitter> parts_;
  Scan contour_scan_, parts_scan_;
  PipelineOptions options_;
  Capture capture_;
  FrameSilhouettes silhouettes_;
};

}  // namespace

std::string KeywordMessage(const std::string& message) {
  return NameFieldIn(message, FieldKeywords());
}

void BindPipeline(py::module_& m) {
  py::class_<PyFrameFits>(m, "FrameFits",
                          "The contour fit and the part fit of solved frames against a "
                          "capture's silhouettes")
      .def(py::init([](const std::filesystem::path& capture, const py::kwargs& kwargs) {
             return std::make_unique<PyFrameFits>(capture, OptionsFromKwargs(kwargs));
           }),
           py::arg("capture"),
           "Options as keywords, as for run (contour_iterations, ...; the silhouettes' too)")
      .def(
          "contour",
          [](PyFrameFits& self, const ArrayD& V, const ArrayI& F, const std::vector<int>& held,
             const ArrayD& V_t, int frame, const std::vector<bool>& pinned) {
            const Eigen::MatrixXd Vm = Matrix3(V, "V"), Vt = Matrix3(V_t, "V_t");
            const Eigen::MatrixXi Fm = ScanFaces(Vm, F, "FrameFits.contour");
            py::gil_scoped_release release;
            return self.Contour(Vm, Fm, held, Vt, frame, pinned);
          },
          py::arg("V"), py::arg("F"), py::arg("held"), py::arg("V_t"), py::arg("frame"),
          py::arg("pinned") = std::vector<bool>(),
          "V_t (the solve of capture frame `frame` of the aligned scan V, F) with its outlines "
          "pulled onto that frame's silhouettes; `held` vertices are held at the contour track "
          "weight, those flagged in `pinned` (one flag per held vertex) firmly")
      .def(
          "parts",
          [](PyFrameFits& self, const ArrayD& V, const ArrayI& F, const std::vector<int>& held,
             const ArrayD& V_t, int frame, std::optional<ArrayD> previous) {
            const Eigen::MatrixXd Vm = Matrix3(V, "V"), Vt = Matrix3(V_t, "V_t");
            const Eigen::MatrixXd Vp =
                previous ? Matrix3(*previous, "previous") : Eigen::MatrixXd(0, 3);
            const Eigen::MatrixXi Fm = ScanFaces(Vm, F, "FrameFits.parts");
            py::gil_scoped_release release;
            return self.Parts(Vm, Fm, held, Vt, frame, Vp);
          },
          py::arg("V"), py::arg("F"), py::arg("held"), py::arg("V_t"), py::arg("frame"),
          py::arg("previous") = py::none(),
          "V_t with each part of the scan that holds none of the `held` vertices posed rigidly "
          "to fit that frame's silhouettes (as the bake's part fit), starting, as the bake did, "
          "from `previous` (the fitted frame before, None for a first frame); V_t itself for a "
          "scan in one piece");

  m.def(
      "scan_parts",
      [](const ArrayD& V, const ArrayI& F, double weld_distance,
         const std::optional<std::vector<int>>& held) {
        const Eigen::MatrixXd Vm = Matrix3(V, "V");
        const Eigen::MatrixXi Fm = ScanFaces(Vm, F, "scan_parts");
        int count = 0;
        const Eigen::VectorXi label = WeldedComponents(Vm, Fm, weld_distance, &count);
        std::vector<char> counted(count, 0);
        for (Eigen::Index f = 0; f < Fm.rows(); ++f) counted[label[Fm(f, 0)]] = 1;
        for (int h : held.value_or(std::vector<int>())) {
          if (h < 0 || h >= Vm.rows())
            ThrowInvalid("scan_parts: held vertex ", h, " outside 0..", Vm.rows() - 1);
          counted[label[h]] = 0;
        }
        return static_cast<int>(std::count(counted.begin(), counted.end(), 1));
      },
      py::arg("V"), py::arg("F"), py::arg("weld_distance") = DeformOptions{}.weld_distance,
      py::arg("held") = py::none(),
      "How many parts (connected through faces, vertices closer than weld_distance [m] "
      "merged) the scan V, F is made of: 1 for a scan in one piece, which the part fit leaves; "
      "with `held`, how many hold none of those vertices (the parts the part fit poses)");

  m.def(
      "defaults",
      [] {
        PipelineOptions o;
        py::dict out;
        VisitKeywords(o, [&](const std::string& keyword, const auto& field) {
          out[py::str(keyword)] = ToPython(field);
        });
        return out;
      },
      "The C++ defaults of every keyword of run() (the add-on's properties mirror them)");

  m.def(
      "parse_frames",
      [](const std::string& text) -> std::pair<int, std::optional<int>> {
        TrackRunOptions run;
        ParseFrameRange(text, &run);
        return {run.frame_begin, run.frame_end < 0 ? std::nullopt : std::optional(run.frame_end)};
      },
      py::arg("text"),
      "--frames 'a:b' as meshcap run reads it: (a, b), b None to the end; a ValueError names "
      "the text");

  m.def(
      "measure_frames",
      [](const std::filesystem::path& capture_dir, const ArrayD& V_scan, const ArrayI& F,
         const ArrayF& vertices, const ArrayI& frames, double recover_depth, double recover_band) {
        // Baked frames exist in every camera: an uneven capture was trimmed by its run.
        const Capture capture = OpenCapture(capture_dir, {.trim = true});
        SilhouetteOptions silhouette_options;
        silhouette_options.multiview_depth = recover_depth;
        silhouette_options.multiview_band = recover_band;
        std::string problem;
        if (!silhouette_options.Check(&problem)) ThrowInvalid(KeywordMessage(problem));
        const Eigen::MatrixXd scan = Matrix3(V_scan, "V_scan");
        const Eigen::MatrixXi faces = Faces(F);
        if (vertices.ndim() != 3 || vertices.shape(0) != frames.shape(0) ||
            vertices.shape(1) != scan.rows() || vertices.shape(2) != 3)
          ThrowInvalid("vertices must be [frames, #V_scan, 3]");
        std::vector<FrameMetrics> out;
        {
          py::gil_scoped_release release;
          FrameSilhouettes frame_silhouettes(capture, silhouette_options);
          for (py::ssize_t row = 0; row < frames.shape(0); ++row) {
            const int frame = frames.at(row);
            if (frame < 0 || frame >= capture.frame_count)
              ThrowInvalid("frame ", frame, " is outside the capture");
            const std::vector<cv::Mat>& silhouettes = frame_silhouettes.At(frame);
            Eigen::MatrixXd V(scan.rows(), 3);
            for (Eigen::Index i = 0; i < V.rows(); ++i)
              for (int k = 0; k < 3; ++k) V(i, k) = vertices.at(row, i, k);
            out.push_back(MeasureFrame(frame, capture.calibration.cameras, silhouettes, scan, V,
                                       faces));
          }
        }
        py::list result;
        for (const FrameMetrics& f : out)
          result.append(py::dict(py::arg("frame") = f.frame, py::arg("overlap") = f.overlap,
                                 py::arg("overlap_per_camera") = f.overlap_per_camera,
                                 py::arg("volume_change") = f.volume_change,
                                 py::arg("triangle_quality") = f.triangle_quality,
                                 py::arg("triangle_quality_change") = f.triangle_quality_change));
        return result;
      },
      py::arg("capture"), py::arg("V_scan"), py::arg("F"), py::arg("vertices"), py::arg("frames"),
      py::kw_only(), py::arg("recover_depth") = SilhouetteOptions{}.multiview_depth,
      py::arg("recover_band") = SilhouetteOptions{}.multiview_band,
      "metrics.json's per-frame measures of deformed frames, against the silhouettes of the "
      "run's recovery settings: list of dicts");

  m.def(
      "run",
      [](const std::filesystem::path& capture, const std::filesystem::path& scan,
         const std::filesystem::path& out, const py::object& progress, const py::kwargs& kwargs) {
        const PipelineOptions options = OptionsFromKwargs(kwargs);
        const RunResult result = WithProgress(progress, [&](const ProgressCallback& callback) {
          return RunPipeline(capture, scan, out, options, callback);
        });
        return py::dict(py::arg("features") = result.metrics.features,
                        py::arg("selected") = result.metrics.selected,
                        py::arg("mean_confidence") = result.metrics.mean_confidence,
                        py::arg("overlap") = result.alignment.overlap,
                        py::arg("timing") = result.metrics.timing,
                        py::arg("warnings") = result.tracks.stats.warnings);
      },
      py::arg("capture"), py::arg("scan"), py::arg("out"), py::kw_only(),
      py::arg("progress") = py::none(),
      RunDoc().c_str());

  m.def(
      "align_scan",
      [](const std::filesystem::path& capture_dir, const ArrayD& V, const ArrayI& F, int frame,
         const std::string& scan_name, const py::object& progress, const py::kwargs& kwargs) {
        const PipelineOptions options = OptionsFromKwargs(kwargs);
        const Capture capture = OpenCapture(capture_dir, {.trim = options.run.trim});
        // A frame range Track would refuse is refused here too, with Track's message.
        if (kwargs.contains("frame_range") && !kwargs["frame_range"].is_none())
          ResolveTrackRun(capture, options.run);
        const TriangleMesh scan = MakeTriangleMesh(Matrix3(V, "V"), Faces(F));
        const Alignment a = WithProgress(progress, [&](const ProgressCallback& callback) {
          return AlignScanToCapture(capture, frame, scan, options, callback, scan_name);
        });
        return py::dict(py::arg("R") = a.R, py::arg("t") = a.t, py::arg("overlap") = a.overlap,
                        py::arg("icp_rms") = a.icp_rms);
      },
      py::arg("capture"), py::arg("V"), py::arg("F"), py::kw_only(), py::arg("frame") = 0,
      py::arg("scan_name") = "the scan", py::arg("progress") = py::none(),
      "Rigid alignment of the scan (V world, F) at a capture frame: dict R, t (aligned = R V + t), "
      "overlap, icp_rms; a frame_range Track refuses is a ValueError; scan_name starts a refusal "
      "of its size");
  // Below it `meshcap run` warns that the alignment is doubtful; the add-on warns the same.
  m.attr("LOW_ALIGNMENT_OVERLAP") = kLowAlignmentOverlap;
  m.def("low_alignment_advice", &LowAlignmentAdvice, py::arg("align_none"),
        py::arg("frame_range"), "The advice of that warning, in the caller's names for the options");

  m.def(
      "held_tracks",
      [](const ArrayF& positions, const ArrayF& confidence, const std::vector<int>& chosen,
         double missing_weight, std::optional<ArrayD> references, double t_dist,
         double carry_radius) {
        if (positions.ndim() != 3) ThrowInvalid("positions must be [F, N, 3]");
        ArrayI frames(positions.shape(0));
        for (py::ssize_t f = 0; f < frames.shape(0); ++f) frames.mutable_at(f) = int(f);
        const TrackResult tracks = TracksFromArrays(positions, confidence, frames);
        const HeldTracks held = HoldTracks(
            tracks, chosen, missing_weight,
            references ? Matrix3(*references, "references") : Eigen::MatrixXd(), t_dist,
            carry_radius);
        const py::ssize_t F = frames.shape(0), H = static_cast<py::ssize_t>(chosen.size());
        py::array_t<double> p({F, H, py::ssize_t(3)}), c({F, H}), hold({F, H});
        auto pw = p.mutable_unchecked<3>();
        auto cw = c.mutable_unchecked<2>();
        auto hw = hold.mutable_unchecked<2>();
        for (py::ssize_t f = 0; f < F; ++f)
          for (py::ssize_t h = 0; h < H; ++h) {
            for (int k = 0; k < 3; ++k) pw(f, h, k) = held.positions[f](h, k);
            cw(f, h) = held.confidence[f][h];
            hw(f, h) = held.hold[f][h];
          }
        return py::make_tuple(p, c, hold);
      },
      py::arg("positions"), py::arg("confidence"), py::arg("chosen"), py::arg("missing_weight"),
      py::arg("references") = py::none(), py::arg("t_dist") = 0.0,
      py::arg("carry_radius") = 0.0,
      "What each frame of a bake constrains for the trajectories `chosen` (pipeline.h, "
      "HoldTracks): positions [F, N, 3], confidence [F, N] -> positions [F, H, 3], confidence "
      "[F, H] and hold [F, H] (the confidence of a point on a component with no weight, "
      "LaplacianDeformer.hold_unweighted); t_dist > 0 with references [H, 3]: held points "
      "with a known one within t_dist let go; carry_radius > 0: held points move with their "
      "neighbours (PipelineOptions.carry_radius)");

  m.def(
      "deform_tracks",
      [](const ArrayD& V, const ArrayI& F, const ArrayF& positions, const ArrayF& confidence,
         const ArrayI& frames, const py::object& capture_dir, const py::object& progress,
         const py::kwargs& kwargs) {
        const PipelineOptions options = OptionsFromKwargs(kwargs);
        const TrackResult tracks = TracksFromArrays(positions, confidence, frames);
        // The silhouette and contour fits need the capture's silhouettes; without a capture
        // they are skipped.
        std::optional<Capture> capture;
        std::optional<FrameSilhouettes> silhouettes;
        if (!capture_dir.is_none()) {
          capture = OpenCapture(capture_dir.cast<std::filesystem::path>(),
                                {.trim = options.run.trim});
          silhouettes.emplace(*capture, options.track.silhouettes);
        }
        const Eigen::MatrixXd Vm = Matrix3(V, "V");
        const Eigen::MatrixXi Fm = Faces(F);
        const py::ssize_t T = frames.shape(0), count = Vm.rows();
        py::array_t<float> out({T, count, static_cast<py::ssize_t>(3)});
        float* data = out.mutable_data();
        const DeformResult result = WithProgress(progress, [&](const ProgressCallback& callback) {
          return DeformToTracks(
              Vm, Fm, tracks, options,
              [&](int row, const Eigen::MatrixXd& V_t) {
                float* frame = data + static_cast<size_t>(row) * count * 3;
                for (py::ssize_t i = 0; i < count; ++i)
                  for (int k = 0; k < 3; ++k) frame[i * 3 + k] = static_cast<float>(V_t(i, k));
              },
              callback, silhouettes ? &*silhouettes : nullptr);
        });
        py::array_t<bool> selected(static_cast<py::ssize_t>(result.selected.size()));
        for (size_t n = 0; n < result.selected.size(); ++n) selected.mutable_at(n) = result.selected[n];
        return py::dict(py::arg("vertices") = out, py::arg("selected") = selected,
                        py::arg("tracks") = result.selection.tracks,
                        py::arg("target_vertices") = result.selection.target_vertices,
                        py::arg("reference_positions") = result.reference_positions,
                        py::arg("late_constraints") = result.late_constraints);
      },
      py::arg("V"), py::arg("F"), py::arg("positions"), py::arg("confidence"), py::arg("frames"),
      py::kw_only(), py::arg("capture") = py::none(), py::arg("progress") = py::none(),
      "Select constraints (T_DIST) and deform the aligned scan through every frame of the "
      "tracks (with capture=, each frame's outlines are fitted to its silhouettes when "
      "contour=True, the default, and to its visual hull when fit=True): dict vertices float32 [F, V, 3] world, selected bool [N], tracks, "
      "target_vertices, reference_positions [H, 3] (each constraint at the reference frame), "
      "late_constraints (how many of them start later)");
}

}  // namespace meshcap::python

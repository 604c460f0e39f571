#include "pipeline/pipeline.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "eval/evaluate.h"
#include "eval/surface_distance.h"
#include "io/frame_reader.h"
#include "io/npy.h"
#include "io/pc2.h"
#include "mesh/geometry.h"
#include "mesh/mesh_io.h"
#include "pipeline/run_options.h"
#include "report/report.h"
#include "silhouette/silhouette.h"
#include "util/error.h"
#include "util/output_files.h"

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
  if (!contour.Check(&why)) return *error = "contour: " + why, false;
  if (!part_fit.Check(&why)) return *error = "part fit: " + why, false;
  if (!(missing_weight >= 0 && missing_weight <= 1))
    return *error = "missing_weight must be in [0, 1]", false;
  if (!(carry_radius >= 0) || !std::isfinite(carry_radius))
    return *error = "carry_radius must be >= 0 (metres)", false;
  if (late_window < 1) return *error = "late_window must be >= 1 frame", false;
  if (late_rounds < 1 || late_rounds > 10) return *error = "late_rounds must be in 1..10", false;
  if (!(late_max_distance > 0)) return *error = "late_max_distance must be > 0 metres", false;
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

// A matrix as a JSON list of its rows.
nlohmann::json RowsJson(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(std::move(row));
  }
  return rows;
}

void CheckOptions(const PipelineOptions& options) {
  std::string error;
  if (!options.Check(&error)) ThrowInvalid("options: ", error);
}

}  // namespace

void CheckScan(const TriangleMesh& scan, const std::string& name) {
  int usable = 0;
  for (int f = 0; f < static_cast<int>(scan.F.rows()); ++f)
    usable += IsDegenerateTriangle(scan.V, scan.F, f) ? 0 : 1;
  const auto count = [](Eigen::Index n, const char* one, const char* many) {
    return Concat(n, " ", n == 1 ? one : many);
  };
  if (scan.V.rows() < 4 || usable < 4)
    ThrowInvalid(name, ": ", count(scan.V.rows(), "vertex", "vertices"), " and ",
                 count(scan.F.rows(), "triangle", "triangles"), " (", usable,
                 " not degenerate); the alignment and the deformation need a surface of at least "
                 "4 vertices and 4 triangles that are not degenerate",
                 scan.F.rows() == 0 ? " (this scan has no faces: a point cloud?)" : "");
}

namespace {

// RMS distance of a surface (triangle centroids weighted by area) from its centroid [m].
double SurfaceRadius(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  double area = 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::MatrixXd centres(F.rows(), 3);
  Eigen::VectorXd areas(F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    centres.row(f) = (a + b + c) / 3.0;
    areas[f] = 0.5 * (b - a).cross(c - a).norm();
    area += areas[f];
    centroid += areas[f] * centres.row(f).transpose();
  }
  if (!(area > 0)) return 0;
  centroid /= area;
  double sum = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    sum += areas[f] * (centres.row(f).transpose() - centroid).squaredNorm();
  return std::sqrt(sum / area);
}

// Refuses a scan whose size is off the subject's (the hull's) by more than kMaxScanScaleRatio,
// suggesting the units it is probably in.
// "; it is probably in millimetres: scale it by 0.001 ..." for a scan `ratio` times the
// subject's size.
std::string UnitAdvice(double ratio) {
  struct Unit {
    const char* name;
    double per_metre;
  };
  // Ratios between 1/3 and 3 pass, so feet (3.28) are the nearest unit that can be caught.
  const Unit units[] = {{"millimetres", 1000}, {"centimetres", 100}, {"inches", 1 / 0.0254},
                        {"decimetres", 10}, {"feet", 1 / 0.3048}};
  std::string guess;
  double closest = std::log(1.25);  // within 25 % of a unit's factor
  for (const Unit& unit : units)
    if (std::abs(std::log(ratio / unit.per_metre)) < closest) {
      closest = std::abs(std::log(ratio / unit.per_metre));
      guess = Concat("; it is probably in ", unit.name, ": scale it by ", 1 / unit.per_metre,
                     " to metres (world units are metres)");
    }
  if (guess.empty())
    guess = Concat("; world units are metres: scale it by ", 1 / ratio,
                   " if it is the subject in other units, or give the subject's scan");
  return guess;
}

void CheckScanScale(const TriangleMesh& scan, const VisualHull& hull, int frame,
                    const std::string& name, double limit) {
  const double scan_radius = SurfaceRadius(scan.V, scan.F);
  const double hull_radius = SurfaceRadius(hull.V, hull.F);
  if (!(hull_radius > 0) || !(scan_radius > 0)) return;  // the alignment says what is wrong
  const double ratio = scan_radius / hull_radius;
  if (ratio >= 1 / limit && ratio <= limit) return;
  ThrowInvalid(name, ": the scan is ", ratio, " times the size of the subject (RMS radius ",
               scan_radius, " m against ", hull_radius, " m for the visual hull at frame ", frame,
               "), outside 1/", limit, "..", limit, UnitAdvice(ratio));
}

// AlignScanToCapture, and with carve_hull also when not aligning: the hull of the frame is
// carved anyway (the silhouette fit carves each frame's, with the same voxel budget). With
// check_scale, a scan left where it is (--align none) has its size checked too, before the
// tracking: a scan in millimetres was otherwise refused only after it (CheckScanOnTracks). Its
// place is not checked here (the trajectories are not known yet), only its size.
Alignment AlignAtFrame(const Capture& capture, int frame, const TriangleMesh& scan,
                       const PipelineOptions& options, const ProgressCallback& progress,
                       const std::string& scan_name, bool carve_hull, bool check_scale) {
  CheckOptions(options);
  CheckScan(scan, scan_name);
  if (frame < 0 || frame >= capture.frame_count)
    ThrowInvalid(capture.root.string(), ": frame ", frame, " is outside the capture's ",
                 capture.frame_count, " frames");
  FrameSilhouettes frame_silhouettes(capture, options.track.silhouettes);
  const std::vector<cv::Mat>& silhouettes = frame_silhouettes.At(frame);
  const bool aligning = options.align.mode != AlignMode::kNone;
  Eigen::MatrixXd hull_points;
  if (aligning || carve_hull) {
    const VisualHull hull =
        CarveVisualHull(capture.calibration.cameras, silhouettes, options.hull, progress);
    if (aligning || check_scale)
      CheckScanScale(scan, hull, frame, scan_name,
                     aligning ? kMaxScanScaleRatio : kMaxUnalignedScaleRatio);
    hull_points = hull.V;
  } else if (check_scale) {
    // Only for the size: at 1 cm at most (0.3 s on the sample), and a hull that cannot be
    // carved (its voxel budget, silhouettes that do not intersect) leaves the scan unchecked,
    // as nothing else of this run needs it.
    VisualHullOptions coarse = options.hull;
    coarse.voxel_size = std::max(coarse.voxel_size, kScaleCheckVoxel);
    std::optional<VisualHull> hull;
    try {
      hull = CarveVisualHull(capture.calibration.cameras, silhouettes, coarse, progress);
    } catch (const Cancelled&) {
      throw;
    } catch (const std::invalid_argument&) {
    } catch (const Error&) {
    }
    if (hull) CheckScanScale(scan, *hull, frame, scan_name, kMaxUnalignedScaleRatio);
  }
  return AlignScanToHull(scan.V, scan.F, hull_points, capture.calibration.cameras, silhouettes,
                         options.align);
}

}  // namespace

std::string LowAlignmentAdvice(const std::string& align_none, const std::string& frame_range) {
  return Concat("(a good alignment scores about 0.9): the scan may be in another pose than the "
                "subject there, of another size, or placed wrongly (", align_none, "); start the ",
                frame_range, " where the subject stands as in the scan");
}

Alignment AlignScanToCapture(const Capture& capture, int frame, const TriangleMesh& scan,
                             const PipelineOptions& options, const ProgressCallback& progress,
                             const std::string& scan_name) {
  return AlignAtFrame(capture, frame, scan, options, progress, scan_name, false, false);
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

namespace {

// A fixed constraint set: trajectory ids, their target vertices and reference positions.
struct Constraints {
  std::vector<int> tracks, vertices;
  Eigen::MatrixXd reference;  // H x 3
};

// Reads TrackResult's flat arrays.
struct TrackView {
  const TrackResult& tracks;
  int N;
  Eigen::Vector3d Position(int row, int n) const {
    const float* p = tracks.positions.data() + (static_cast<size_t>(row) * N + n) * 3;
    return Eigen::Vector3d(p[0], p[1], p[2]);
  }
  double Confidence(int row, int n) const {
    return static_cast<double>(tracks.confidence[static_cast<size_t>(row) * N + n]);
  }
  bool Known(int row, int n) const { return Position(row, n).allFinite() && Confidence(row, n) > 0; }
  int FirstKnown(int n) const {  // -1 = never
    for (int row = 0; row < static_cast<int>(tracks.frames.size()); ++row)
      if (Known(row, n)) return row;
    return -1;
  }
};

// Solves every frame with one constraint set, constrained as HoldTracks says.
// `on_frame(row, V_t)`; progress fractions run over [begin, end].
void SolvePass(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const TrackView& view,
               const PipelineOptions& options, const Constraints& set, bool fit,
               bool contour_fit, bool part_fit, FrameSilhouettes* silhouettes,
               const std::function<void(int, const Eigen::MatrixXd&)>& on_frame,
               ProgressReporter& reporter, double begin, double end) {
  const int frames = static_cast<int>(view.tracks.frames.size());
  LaplacianDeformer deformer(options.deform);
  deformer.Precompute(V, F, set.vertices, set.reference);
  std::unique_ptr<SilhouetteFitter> fitter;
  if (fit && silhouettes)
    fitter = std::make_unique<SilhouetteFitter>(V, F, set.vertices, options.fit, options.deform);
  std::unique_ptr<ContourFitter> contour;
  if (contour_fit && silhouettes)
    contour = std::make_unique<ContourFitter>(V, F, set.vertices, options.contour,
                                              options.deform.weld_distance);
  std::unique_ptr<PartFitter> parts;
  if (part_fit && silhouettes) {
    parts = std::make_unique<PartFitter>(V, F, set.vertices, options.part_fit,
                                         options.deform.weld_distance);
    if (parts->empty()) parts.reset();  // a scan in one piece: nothing to do
  }
  const HeldTracks held =
      HoldTracks(view.tracks, set.tracks, options.missing_weight, set.reference,
                 options.select_over_time ? options.selection.t_dist : 0.0,
                 options.carry_radius);
  for (int row = 0; row < frames; ++row) {
    const Eigen::VectorXd confidence =
        deformer.HoldUnweighted(held.confidence[row], held.hold[row]);
    Eigen::MatrixXd V_t = deformer.Solve(held.positions[row], confidence);
    if (fitter) {
      const VisualHull hull = CarveVisualHull(
          silhouettes->cameras(), silhouettes->At(view.tracks.frames[row]), options.hull);
      V_t = fitter->Fit(V_t, hull);
    }
    if (contour) {
      V_t = contour->Fit(V_t, silhouettes->cameras(), silhouettes->At(view.tracks.frames[row]));
      // The fit moves the outlines, and with them the volume the solve's scale restored.
      V_t = deformer.RestoreVolume(V_t);
    }
    // After the contour fit and the volume scale, which would otherwise move the fitted parts
    // again (robot: 46.6 mm after, 62.8 before; docs/second_subject.md).
    if (parts)
      V_t = parts->Fit(V_t, silhouettes->cameras(), silhouettes->At(view.tracks.frames[row]));
    on_frame(row, V_t);
    reporter.Report({"deform", "", view.tracks.frames[row],
                     begin + (end - begin) * (row + 1.0) / frames});
  }
}

// Chooses the vertex of a late trajectory: among the vertices of the first pass nearest to it
// at its first frame, the one with the least mean distance over its first `window` known
// frames, and its offset at the first frame.
class LateAssociation {
 public:
  static constexpr int kCandidates = 16;
  LateAssociation(const TrackView& view, int window) : view_(view), window_(window) {
    first_.resize(view.N);
    for (int n = 0; n < view.N; ++n) first_[n] = view.FirstKnown(n);
    state_.resize(view.N);
  }
  void Reset() { state_.assign(view_.N, State()); }
  bool IsLate(int n) const { return first_[n] > 0; }
  bool AnyLate() const {
    for (int f : first_)
      if (f > 0) return true;
    return false;
  }
  // Feeds the first pass's vertices at `row`.
  void Observe(int row, const Eigen::MatrixXd& V_t) {
    for (int n = 0; n < view_.N; ++n) {
      if (!IsLate(n) || row < first_[n] || !view_.Known(row, n)) continue;
      State& s = state_[n];
      if (s.frames >= window_) continue;
      const Eigen::RowVector3d p = view_.Position(row, n).transpose();
      if (s.frames == 0) {
        const Eigen::VectorXd d2 = (V_t.rowwise() - p).rowwise().squaredNorm();
        std::vector<int> ids(d2.size());
        for (int i = 0; i < static_cast<int>(ids.size()); ++i) ids[i] = i;
        const int k = std::min<int>(kCandidates, static_cast<int>(ids.size()));
        std::partial_sort(ids.begin(), ids.begin() + k, ids.end(),
                          [&](int a, int b) { return d2[a] < d2[b]; });
        ids.resize(k);
        s.candidates = ids;
        s.cost.assign(k, 0.0);
        s.offsets.resize(k, 3);
        for (int c = 0; c < k; ++c) s.offsets.row(c) = p - V_t.row(ids[c]);
      }
      for (size_t c = 0; c < s.candidates.size(); ++c)
        s.cost[c] += (V_t.row(s.candidates[c]) - p).norm();
      ++s.frames;
    }
  }
  // Vertex (-1 = none) and offset of trajectory n.
  int Vertex(int n, double max_distance, Eigen::RowVector3d* offset) const {
    const State& s = state_[n];
    if (s.candidates.empty()) return -1;
    const size_t best = std::min_element(s.cost.begin(), s.cost.end()) - s.cost.begin();
    if (s.cost[best] > max_distance * s.frames) return -1;
    *offset = s.offsets.row(best);
    return s.candidates[best];
  }
  int first(int n) const { return first_[n]; }

 private:
  struct State {
    std::vector<int> candidates;
    std::vector<double> cost;
    Eigen::MatrixXd offsets;
    int frames = 0;
  };
  const TrackView& view_;
  int window_;
  std::vector<int> first_;
  std::vector<State> state_;
};

// The constraint selection of DeformToTracks: at the reference frame only (the paper), or frame
// by frame among the trajectories known there, the earlier choices kept (select_over_time).
ConstraintSelection Select(const TrackView& view, const Eigen::MatrixXd& reference,
                           const Eigen::VectorXd& reference_confidence, const Eigen::MatrixXd& V,
                           const PipelineOptions& options, std::vector<int> known_vertices) {
  if (!options.select_over_time)
    return SelectConstraints(reference, reference_confidence, V, options.selection,
                             known_vertices);
  const int N = view.N, frames = static_cast<int>(view.tracks.frames.size());
  // Closest vertices once, not per frame.
  known_vertices.resize(N, -1);
  for (int n = 0; n < N; ++n) {
    if (known_vertices[n] >= 0 || !reference.row(n).allFinite()) continue;
    Eigen::Index vertex = 0;
    (V.rowwise() - reference.row(n)).rowwise().squaredNorm().minCoeff(&vertex);
    known_vertices[n] = static_cast<int>(vertex);
  }
  // Two trajectories known at different frames may sit on the two copies of a seam vertex,
  // which the deformer welds into one: a vertex counts as used by its welded id.
  std::vector<int> representatives;
  const std::vector<int> welded =
      WeldVertices(V, options.deform.weld_distance, &representatives);
  ConstraintSelection all;
  std::vector<char> chosen(N, 0), vertex_used(representatives.size(), 0);
  for (int row = 0; row < frames; ++row) {
    Eigen::VectorXd confidence = reference_confidence;
    std::vector<int> live_chosen;
    for (int n = 0; n < N; ++n) {
      if (!view.Known(row, n)) confidence[n] = 0;
      else if (chosen[n] && confidence[n] > 0) live_chosen.push_back(n);
    }
    const ConstraintSelection at =
        SelectConstraints(reference, confidence, V, options.selection, known_vertices, live_chosen);
    for (size_t k = 0; k < at.tracks.size(); ++k) {
      const int n = at.tracks[k], vertex = at.target_vertices[k];
      if (chosen[n]) continue;
      if (vertex_used[welded[vertex]]) {
        ++all.dropped_shared_vertex;
        continue;
      }
      chosen[n] = 1, vertex_used[welded[vertex]] = 1;
      all.tracks.push_back(n);
      all.target_vertices.push_back(vertex);
      all.vertex_distances.push_back(at.vertex_distances[k]);
    }
    if (row == 0) all.dropped_far = at.dropped_far;
  }
  return all;
}

Constraints Chosen(const ConstraintSelection& selection, const Eigen::MatrixXd& reference) {
  Constraints set{selection.tracks, selection.target_vertices,
                  Eigen::MatrixXd(selection.tracks.size(), 3)};
  for (size_t h = 0; h < set.tracks.size(); ++h) set.reference.row(h) = reference.row(set.tracks[h]);
  return set;
}

}  // namespace

namespace {

// Where constraint h, last seen at row `last`, has gone by `row`: carried by the rigid motion
// (last -> row) of the constraints known at both that were within `radius` of it at `last`:
// the best rotation and translation of the nearest 3, or the nearest one's translation when
// fewer or on a line; where it was when none is.
Eigen::Vector3d CarriedPosition(const TrackView& view, const std::vector<int>& chosen, int h,
                                int last, int row, double radius) {
  constexpr int kPoints = 3;
  // Their second spread (singular value) below this share of the first: on a line.
  constexpr double kMinSpread = 0.1;
  const Eigen::Vector3d p = view.Position(last, chosen[h]);
  std::vector<std::pair<double, int>> near;
  for (int g = 0; g < static_cast<int>(chosen.size()); ++g)
    if (g != h && view.Known(row, chosen[g]) && view.Known(last, chosen[g])) {
      const double d = (view.Position(last, chosen[g]) - p).norm();
      if (d <= radius) near.emplace_back(d, g);
    }
  if (near.empty()) return p;
  std::sort(near.begin(), near.end());
  if (near.size() < kPoints) {
    const int g = chosen[near[0].second];
    return p + view.Position(row, g) - view.Position(last, g);
  }
  Eigen::Matrix3d before, after;  // one point a column
  for (int i = 0; i < kPoints; ++i) {
    before.col(i) = view.Position(last, chosen[near[i].second]);
    after.col(i) = view.Position(row, chosen[near[i].second]);
  }
  const Eigen::Vector3d from = before.rowwise().mean(), to = after.rowwise().mean();
  // Neighbours on a line (or at one point) leave the spin about it free: the SVD then picks
  // any, and a still limb's constraint flipped to its other side. The translation instead.
  const Eigen::Vector3d spread =
      Eigen::JacobiSVD<Eigen::Matrix3d>(before.colwise() - from).singularValues();
  // A tight cluster far from p: its rotation's noise grows by the lever arm; the same.
  if (!(spread[1] > kMinSpread * std::max(spread[0], (p - from).norm()))) {
    const int g = chosen[near[0].second];
    return p + view.Position(row, g) - view.Position(last, g);
  }
  const Eigen::Matrix3d S = (before.colwise() - from) * (after.colwise() - to).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d V = svd.matrixV();
  if ((V * svd.matrixU().transpose()).determinant() < 0) V.col(2) *= -1;  // no reflection
  return V * svd.matrixU().transpose() * (p - from) + to;
}

// Refuses to deform a scan that is not on the subject: its surface a median of more than
// kMaxTrackToScan from the trajectories known at the reference frame (which lie on the
// subject's surface: a few centimetres from an aligned scan). A scan in millimetres, or one
// never aligned, would be bent towards points it cannot reach and scored as a result.
void CheckScanOnTracks(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                       const Eigen::MatrixXd& reference, const Eigen::VectorXd& confidence,
                       int frame) {
  std::vector<Eigen::RowVector3d> points;
  for (Eigen::Index n = 0; n < reference.rows(); ++n)
    if (reference.row(n).allFinite() && confidence[n] > 0) points.push_back(reference.row(n));
  if (points.empty() || V.rows() == 0) return;  // the selection says what is wrong
  // A spread-out subset is enough for a median, and keeps a dense scan's check short.
  auto median_over = [&](size_t most, const auto& distance) {
    std::vector<double> d;
    for (size_t k = 0; k < points.size(); k += std::max<size_t>(1, points.size() / most))
      d.push_back(distance(points[k]));
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    return d[d.size() / 2];
  };
  // The nearest vertex first (an upper bound, cheap); the triangles only when that is far, as
  // a coarse mesh (a box prop, a low-poly proxy) has faces far from its vertices.
  double median = median_over(500, [&](const Eigen::RowVector3d& p) {
    return std::sqrt((V.rowwise() - p).rowwise().squaredNorm().minCoeff());
  });
  if (median > kMaxTrackToScan && F.rows() > 0)
    median = median_over(100, [&](const Eigen::RowVector3d& p) {
      double nearest = INFINITY;
      for (Eigen::Index f = 0; f < F.rows(); ++f)
        nearest = std::min(nearest, (ClosestPointOnTriangle(p.transpose(), V.row(F(f, 0)),
                                                            V.row(F(f, 1)), V.row(F(f, 2))) -
                                     p.transpose()).squaredNorm());
      return std::sqrt(nearest);
    });
  if (median <= kMaxTrackToScan) return;
  Eigen::RowVector3d centroid = Eigen::RowVector3d::Zero();
  for (const Eigen::RowVector3d& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  double spread = 0;
  for (const Eigen::RowVector3d& p : points) spread += (p - centroid).squaredNorm();
  spread = std::sqrt(spread / static_cast<double>(points.size()));
  const double scan_radius = SurfaceRadius(V, F);
  const double ratio = spread > 0 ? scan_radius / spread : 0;
  // The points may cover a part of the subject only: a size is blamed when far off (a unit).
  constexpr double kUnitRatio = 10;
  const bool sized = ratio >= 1 / kUnitRatio && ratio <= kUnitRatio;
  ThrowInvalid(
      "deformation: the scan is not on the subject: the trajectories at frame ", frame,
      " lie a median ", median, " m from its surface (an aligned scan: a few centimetres)",
      sized || !(ratio > 0)
          ? std::string("; align it (Align Scan in Blender, --align auto with meshcap run), or "
                        "start the frame range where the subject stands as in the scan")
          : Concat("; it is ", ratio, " times their spread (RMS radius ", scan_radius,
                   " m against ", spread, " m)", UnitAdvice(ratio), ", then align it"));
}

}  // namespace

HeldTracks HoldTracks(const TrackResult& tracks, const std::vector<int>& chosen,
                      double missing_weight, const Eigen::MatrixXd& references, double t_dist,
                      double carry_radius) {
  const TrackView view{tracks, tracks.trajectory_count};
  const int frames = static_cast<int>(tracks.frames.size());
  const int H = static_cast<int>(chosen.size());
  if (tracks.positions.size() != static_cast<size_t>(frames) * view.N * 3 ||
      tracks.confidence.size() != static_cast<size_t>(frames) * view.N)
    ThrowInvalid("HoldTracks: ", frames, " frames of ", view.N, " trajectories need ",
                 frames * view.N, " positions and confidences");
  for (int n : chosen)
    if (n < 0 || n >= view.N) ThrowInvalid("HoldTracks: no trajectory ", n, " of ", view.N);
  const bool let_go = t_dist > 0;
  if ((let_go || references.size()) && (references.rows() != H || references.cols() != 3))
    ThrowInvalid("HoldTracks: references must be ", H, " x 3");
  // With constraints chosen over time, a held constraint with a live one within t_dist has been
  // taken over and lets go (its stale position would turn the live one's tree edges).
  std::vector<std::vector<int>> taken_over_by(H);
  if (let_go)
    for (int h = 0; h < H; ++h)
      for (int g = 0; g < H; ++g)
        if (g != h && (references.row(g) - references.row(h)).norm() <= t_dist)
          taken_over_by[h].push_back(g);
  // Before its first known row a point is at its first known position (never known: at its
  // reference, or unknown).
  std::vector<int> first(H);
  Eigen::MatrixXd held(H, 3);
  for (int h = 0; h < H; ++h) {
    first[h] = view.FirstKnown(chosen[h]);
    held.row(h) = first[h] >= 0   ? Eigen::RowVector3d(view.Position(first[h], chosen[h]))
                  : references.size() ? Eigen::RowVector3d(references.row(h))
                                      : Eigen::RowVector3d::Constant(NAN);
  }
  Eigen::VectorXd held_confidence = Eigen::VectorXd::Zero(H);
  // A part with no weighted point holds at some weight even when unknown points keep none
  // (missing_weight 0): else it has no solution.
  constexpr double kHoldShareAtZero = 0.05;
  const double hold_share = missing_weight > 0 ? missing_weight : kHoldShareAtZero;
  std::vector<int> last(H, -1);  // last known row
  HeldTracks out;
  out.positions.resize(frames);
  out.confidence.assign(frames, Eigen::VectorXd(H));
  out.hold.assign(frames, Eigen::VectorXd(H));
  for (int row = 0; row < frames; ++row) {
    Eigen::VectorXd& confidence = out.confidence[row];
    for (int h = 0; h < H; ++h) {
      const int n = chosen[h];
      if (view.Known(row, n)) {
        held.row(h) = view.Position(row, n);
        confidence[h] = held_confidence[h] = view.Confidence(row, n);
        last[h] = row;
      } else {
        confidence[h] = missing_weight * held_confidence[h];
        if (carry_radius > 0 && last[h] >= 0)
          held.row(h) = CarriedPosition(view, chosen, h, last[h], row, carry_radius).transpose();
      }
      out.hold[row][h] = first[h] > row ? hold_share * view.Confidence(first[h], n)
                                        : hold_share * held_confidence[h];
    }
    for (int h = 0; h < H; ++h)
      if (!view.Known(row, chosen[h]))
        for (int g : taken_over_by[h])
          if (view.Known(row, chosen[g])) {
            confidence[h] = 0;
            break;
          }
    out.positions[row] = held;
  }
  return out;
}

DeformResult DeformToTracks(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                            const TrackResult& tracks, const PipelineOptions& options,
                            const std::function<void(int, const Eigen::MatrixXd&)>& on_frame,
                            const ProgressCallback& progress, FrameSilhouettes* silhouettes) {
  CheckOptions(options);
  const int frames = static_cast<int>(tracks.frames.size());
  const int N = tracks.trajectory_count;
  if (frames == 0 || N == 0) throw Error("deformation: there are no tracks to follow");
  const TrackView view{tracks, N};

  Eigen::MatrixXd reference(N, 3);
  Eigen::VectorXd reference_confidence(N);
  for (int n = 0; n < N; ++n) {
    reference.row(n) = view.Position(0, n);
    reference_confidence[n] = view.Confidence(0, n);
  }
  CheckScanOnTracks(V, F, reference, reference_confidence, tracks.frames.front());
  DeformResult result;
  result.selection = Select(view, reference, reference_confidence, V, options, {});
  if (result.selection.tracks.empty())
    throw Error(Concat("deformation: none of the ", N, " trajectories is known at the first "
                       "processed frame (", tracks.frames.front(), "); start the frame range where "
                       "the subject is seen", N < 20 ? ", or relax --t-conf: few passed it" : ""));

  ProgressReporter reporter(progress);
  LateAssociation late(view, options.late_window);
  if (options.late_tracks && late.AnyLate()) {
    // Each association round solves with the current constraints and re-attaches every late
    // trajectory to that pose (without the part fit: parts it moves catch late trajectories
    // that slide, and are then held by them; robot 46.6 -> 67.0 mm with it). The pose is
    // refined by the contour fit when it is on (a late trajectory inherits the pose's error at
    // its first frame, and the outlines correct the lagging legs most), else by the hull fit,
    // whatever `fit` says; with `fit` on, by both.
    const int rounds = options.late_rounds;
    const bool pass_contour = options.contour.enabled;
    const bool pass_fit = options.fit.enabled || !pass_contour;
    for (int round = 0; round < rounds; ++round) {
      late.Reset();
      SolvePass(V, F, view, options, Chosen(result.selection, reference), pass_fit, pass_contour,
                false, silhouettes,
                [&](int row, const Eigen::MatrixXd& V_t) { late.Observe(row, V_t); }, reporter,
                round / (rounds + 1.0), (round + 1) / (rounds + 1.0));
      std::vector<int> known_vertices(N, -1);
      for (int n = 0; n < N; ++n) {
        if (!late.IsLate(n)) continue;
        Eigen::RowVector3d offset;
        const int vertex = late.Vertex(n, options.late_max_distance, &offset);
        reference_confidence[n] = 0;  // not a candidate unless attached this round
        if (vertex < 0) continue;
        known_vertices[n] = vertex;
        reference.row(n) = V.row(vertex) + offset;
        reference_confidence[n] = view.Confidence(late.first(n), n);
      }
      result.selection =
          Select(view, reference, reference_confidence, V, options, known_vertices);
    }
    const Constraints set = Chosen(result.selection, reference);
    for (int n : set.tracks) result.late_constraints += late.IsLate(n) ? 1 : 0;
    result.reference_positions = set.reference;
    SolvePass(V, F, view, options, set, options.fit.enabled, options.contour.enabled,
              options.part_fit.enabled, silhouettes, on_frame, reporter, rounds / (rounds + 1.0), 1);
  } else {
    const Constraints set = Chosen(result.selection, reference);
    result.reference_positions = set.reference;
    SolvePass(V, F, view, options, set, options.fit.enabled, options.contour.enabled,
              options.part_fit.enabled, silhouettes, on_frame, reporter, 0, 1);
  }
  result.selected.assign(N, false);
  for (int n : result.selection.tracks) result.selected[n] = true;
  return result;
}

namespace {

RunResult RunStaged(const Capture& capture, const fs::path& capture_dir, MeshReadResult scan,
                    const fs::path& scan_path, const fs::path& out_dir, StagedOutputs& stage,
                    const TrackRunOptions& run_options, const PipelineOptions& options,
                    const ProgressCallback& progress) {
  const fs::path staged = stage.dir();
  RunResult result;
  Stopwatch clock;

  // What the scan's reader skipped and what its solver works around, first among the warnings.
  std::vector<std::string> warnings = scan.warnings;  // they name the file
  const MeshReport& defects = scan.report;
  if (defects.degenerate_triangles || defects.non_manifold_edges || defects.isolated_vertices)
    warnings.push_back(Concat(
        scan_path.string(), ": ", defects.degenerate_triangles, " degenerate triangles, ",
        defects.non_manifold_edges, " non-manifold edges, ", defects.isolated_vertices,
        " isolated vertices (handled: degenerate triangles add nothing to the Laplacian nor to "
        "the quality metrics; isolated vertices are bridged to the nearest part and move with "
        "it)"));

  // The reference frame is the first processed one. Its hull is carved even without alignment
  // when the deformation will carve hulls (the silhouette fit; the late tracks' first pass
  // without the contour fit), so a voxel budget they exceed is found now.
  const int reference_frame = run_options.frame_begin;
  const bool deform_carves =
      options.fit.enabled || (options.late_tracks && !options.contour.enabled);
  // With --align none too, the scan's size is checked against that hull (a scan in millimetres).
  result.alignment = AlignAtFrame(capture, reference_frame, scan.mesh, options, progress,
                                  scan_path.string(), deform_carves, true);
  if (result.alignment.overlap < kLowAlignmentOverlap)
    warnings.push_back(Concat(
        "alignment: the aligned scan's silhouette overlap at frame ", reference_frame, " is ",
        result.alignment.overlap, ", below ", kLowAlignmentOverlap, " ",
        LowAlignmentAdvice("--align none", "frame range")));
  result.metrics.timing["align"] = clock.Lap();

  result.tracks = TrackCapture(capture_dir, options.track, run_options, progress);
  result.metrics.timing["track"] = clock.Lap();
  auto& all_warnings = result.tracks.stats.warnings;
  all_warnings.insert(all_warnings.begin(), warnings.begin(), warnings.end());
  if (result.tracks.frames.empty() || result.tracks.frames.front() != reference_frame)
    throw Error(Concat("tracking did not start at frame ", reference_frame));
  const Eigen::MatrixXd V = result.alignment.Apply(scan.mesh.V);

  // Frames stream to the point cache; metrics need the silhouettes of the same frame.
  FrameSilhouettes silhouettes(capture, options.track.silhouettes);
  Pc2Writer pc2(staged / "anim.pc2", static_cast<int>(V.rows()),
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
  WriteNpz(staged / "tracks.npz",
           {{"positions", NpyArray::Float32({F, N, 3}, tracks.positions.data())},
            {"confidence", NpyArray::Float32({F, N}, tracks.confidence.data())},
            {"frames", NpyArray::Int32({F}, frames.data())},
            {"selected", NpyArray::Bool({N}, selected.get())}});

  result.metrics.features = tracks.trajectory_count;
  result.metrics.selected = static_cast<int>(result.deform.selection.tracks.size());
  result.metrics.mean_confidence = tracks.stats.mean_confidence;
  result.metrics.scan_volume = SignedVolume(V, scan.mesh.F);
  result.metrics.scan_triangle_quality = MeanTriangleQuality(V, scan.mesh.F);
  WriteMetricsJson(result.metrics, staged / "metrics.json");

  // The capture's ground truth belongs to another scan or frame count (a scan converted with
  // its vertices split or welded): said as a warning, not only in a sentence of the report.
  const fs::path truth = capture_dir / "ground_truth";
  if (fs::exists(truth / "vertices.npy")) {
    const std::string mismatch =
        GroundTruthMismatch(truth, static_cast<int>(scan.mesh.V.rows()), capture.frame_count,
                            scan_path.string(), capture_dir.string());
    if (!mismatch.empty())
      result.tracks.stats.warnings.push_back(Concat("ground_truth/ not used for this scan: ", mismatch));
  }

  nlohmann::json run;
  run["format"] = "meshcap.run.v1";
  run["capture"] = fs::absolute(capture_dir).string();
  run["capture_frames"] = capture.frame_count;  // eval checks the ground truth's against it
  run["scan"] = fs::absolute(scan_path).string();
  run["frames"] = frames;
  run["alignment"] = {{"R", RowsJson(result.alignment.R)},
                      {"t", {result.alignment.t.x(), result.alignment.t.y(), result.alignment.t.z()}},
                      {"overlap", result.alignment.overlap},
                      {"icp_rms", result.alignment.icp_rms}};
  run["selected_tracks"] = result.deform.selection.tracks;
  run["target_vertices"] = result.deform.selection.target_vertices;
  run["reference_positions"] = RowsJson(result.deform.reference_positions);
  run["late_constraints"] = result.deform.late_constraints;
  run["warnings"] = tracks.stats.warnings;
  run["options"] = RunOptionsJson(options);  // to compare runs made with other settings
  WriteFileAtomically(staged / "run.json", run.dump(2) + "\n");
  result.written = {"tracks.npz", "anim.pc2", "metrics.json", "run.json"};

  bool report_written = false;
  if (options.report) {
    // Built from the files just written, as `meshcap report OUT` does (its "output" line names
    // OUT, where they are going); its time goes into metrics.json afterwards. The outputs above
    // stand even when the page cannot be made.
    Stopwatch report_clock;
    try {
      ReportData data = LoadReportData(staged);
      data.out_dir = out_dir;
      data.ground_truth_note = stage.Named(data.ground_truth_note);
      WriteReport(data, staged / "report.html");
      report_written = true;
    } catch (const std::exception& e) {
      result.tracks.stats.warnings.push_back(
          Concat("report.html not written (a previous run's is removed): ",
                 stage.Named(e.what())));
      run["warnings"] = result.tracks.stats.warnings;
      WriteFileAtomically(staged / "run.json", run.dump(2) + "\n");
    }
    result.metrics.timing["report"] = report_clock.Lap();
    WriteMetricsJson(result.metrics, staged / "metrics.json");
  }
  if (report_written) result.written.push_back("report.html");
  // A previous run's page and a previous `meshcap eval`'s eval.json would describe other
  // outputs than the ones now beside them: they go with the old set.
  std::vector<std::string> superseded = {"eval.json"};
  if (!report_written) superseded.push_back("report.html");
  stage.Commit(result.written, superseded);
  return result;
}

}  // namespace

RunResult RunPipeline(const fs::path& capture_dir, const fs::path& scan_path,
                      const fs::path& out_dir, const PipelineOptions& options,
                      const ProgressCallback& progress) {
  // What can be checked is checked before the long tracking: options, capture, the scan, the
  // output folder, frame range and cache folder, then the alignment (its hull's voxel budget,
  // the scan's size, also with --align none).
  CheckOptions(options);
  const Capture capture = OpenCapture(capture_dir, {.trim = options.run.trim});
  MeshReadResult scan = ReadMesh(scan_path);
  CheckScan(scan.mesh, scan_path.string());
  // Blender keeps vertex positions in float32: rounding here makes a bake in Blender start from
  // exactly the numbers the CLI uses, so both give the same animation.
  scan.mesh.V = scan.mesh.V.cast<float>().cast<double>();
  PrepareOutputFolder(out_dir, "output folder");
  const TrackRunOptions run_options = ResolveTrackRun(capture, options.run);  // checks the cache
  StagedOutputs stage(out_dir);  // every output goes here first; removed unless committed
  try {
    return RunStaged(capture, capture_dir, std::move(scan), scan_path, out_dir, stage,
                     run_options, options, progress);
  } catch (const std::invalid_argument& e) {
    // A file that could not be written is named where it was going, not in the stage.
    const std::string named = stage.Named(e.what());
    if (named != e.what()) throw std::invalid_argument(named);
    throw;
  }
}

}  // namespace meshcap

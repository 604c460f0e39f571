#include "pipeline/part_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <opencv2/imgproc.hpp>

#include "camera/rasterize.h"
#include "mesh/geometry.h"
#include "silhouette/visual_hull.h"
#include "util/error.h"

namespace meshcap {

bool PartFitOptions::Check(std::string* error) const {
  auto fail = [&](const char* message) {
    if (error) *error = message;
    return false;
  };
  if (!(rotation_step > 0 && min_rotation_step > 0 && min_rotation_step <= rotation_step))
    return fail("part fit rotation steps must be > 0, the last <= the first");
  if (!(translation_step > 0 && min_translation_step > 0 &&
        min_translation_step <= translation_step))
    return fail("part fit translation steps must be > 0, the last <= the first");
  if (max_evaluations < 1) return fail("part fit max_evaluations must be >= 1");
  if (max_parts < 0) return fail("part fit max_parts must be >= 0");
  if (!(bridge_weight >= 0) || !std::isfinite(bridge_weight) || !(bridge_tolerance > 0))
    return fail("part fit bridge weight must be >= 0 and its tolerance > 0");
  if (!(prior_weight >= 0) || !std::isfinite(prior_weight))
    return fail("part fit prior weight must be >= 0");
  if (min_pixels < 0) return fail("part fit min_pixels must be >= 0");
  return true;
}

namespace {

// Pixel values of the score (a pixel of uncovered silhouette is worth +1).
constexpr float kUncovered = 1.0f;
// Silhouette already covered: by a constrained part, or by another loose part. Small, since a
// limb in front of the body covers such pixels rightly in some views.
constexpr float kCoveredByFixed = -0.25f;
constexpr float kCoveredByLoose = -0.5f;
// Outside the silhouette: -1, less this per pixel of distance to the uncovered silhouette (up
// to kMaxDistance), so a part wholly outside is drawn towards where a limb is missing.
constexpr float kDistanceLoss = 0.1f;
constexpr float kMaxDistance = 40.0f;
// The prior's scales.
constexpr double kPriorAngle = 0.5, kPriorShift = 0.1;

// Most vertices of one loose part tried as its bridge (all of the robot's, up to 270).
constexpr size_t kLinkVertices = 512;
// The parent's vertices whose motion carries a part from frame to frame: those within this
// fraction of the part's extent (from its bridge vertex) of the bridge, at least the 16 nearest,
// at most the 512 nearest, so the joint is the same size on a coarse or a dense scan. A shin cut
// loose from the Cesium sample's body was lost at frame 3 (376 mm) when carried by the whole
// body's motion; with half its length, 69 mm mean over 24 frames (116 before; 0.35: 70, 0.7:
// lost again); the robot, whose parents are small rigid parts, 46.6 -> 46.3 mm.
constexpr double kJointReach = 0.5;
constexpr size_t kMinJointVertices = 16, kMaxJointVertices = 512;

// The rows `ids` of V.
Eigen::MatrixXd Rows(const Eigen::MatrixXd& V, const std::vector<int>& ids) {
  Eigen::MatrixXd out(ids.size(), 3);
  for (size_t i = 0; i < ids.size(); ++i) out.row(i) = V.row(ids[i]);
  return out;
}

Eigen::Matrix3d RotationOf(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle == 0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

}  // namespace

// Per camera, the value of each pixel for the part being fitted, and the pixels of a pose.
class PartFitter::Scorer {
 public:
  Scorer(const std::vector<Camera>& cameras, const std::vector<cv::Mat>& silhouettes,
         const Eigen::MatrixXd& V_t, const Eigen::MatrixXi& fixed_faces)
      : cameras_(cameras) {
    CheckSilhouettes("part fit", cameras, silhouettes, true);
    for (size_t c = 0; c < cameras.size(); ++c) {
      const Camera& camera = cameras[c];
      const cv::Mat& silhouette = silhouettes[c];
      // A camera without a silhouette abstains, as in the hull and the contour fit: its
      // distance transform has no zero to measure from, and every pixel would repel the part.
      abstains_.push_back(silhouette.empty() || cv::countNonZero(silhouette) == 0);
      if (abstains_.back()) {
        values_.emplace_back(), loose_.emplace_back(), stamp_.emplace_back();
        continue;
      }
      const cv::Mat fixed = RasterizeSilhouette(camera, V_t, fixed_faces);
      const cv::Mat uncovered = (silhouette != 0) & (fixed == 0);
      cv::Mat distance;
      cv::distanceTransform(uncovered == 0, distance, cv::DIST_L2, 3);
      cv::Mat value(camera.height, camera.width, CV_32F);
      for (int y = 0; y < camera.height; ++y) {
        const uint8_t* s = silhouette.ptr<uint8_t>(y);
        const uint8_t* u = uncovered.ptr<uint8_t>(y);
        const float* d = distance.ptr<float>(y);
        float* v = value.ptr<float>(y);
        for (int x = 0; x < camera.width; ++x)
          v[x] = u[x] ? kUncovered
                 : s[x] ? kCoveredByFixed
                        : -1.0f - kDistanceLoss * std::min(d[x], kMaxDistance);
      }
      values_.push_back(value);
      loose_.push_back(cv::Mat::zeros(camera.height, camera.width, CV_16U));
      stamp_.push_back(cv::Mat::zeros(camera.height, camera.width, CV_32S));
    }
    pixels_.resize(cameras.size());
  }

  // Sum of the pixel values under the part at positions P (#part vertices x 3, triangles F);
  // *area = the pixels it covers. With `record`, its pixels are kept for Add / Remove.
  double Score(const Eigen::MatrixXd& P, const Eigen::MatrixXi& F, int* area,
               bool record = false) {
    double sum = 0;
    int count = 0;
    projected_.resize(P.rows());
    visible_.resize(P.rows());
    for (size_t c = 0; c < cameras_.size(); ++c) {
      const Camera& camera = cameras_[c];
      ++generation_;
      if (record) pixels_[c].clear();
      if (abstains_[c]) continue;
      for (Eigen::Index i = 0; i < P.rows(); ++i)
        visible_[i] = camera.Project(P.row(i).transpose(), &projected_[i]) &&
                      projected_[i].allFinite();
      const float* value_data = values_[c].ptr<float>();
      const uint16_t* loose_data = loose_[c].ptr<uint16_t>();
      int* stamp_data = stamp_[c].ptr<int>();
      for (Eigen::Index f = 0; f < F.rows(); ++f) {
        if (!visible_[F(f, 0)] || !visible_[F(f, 1)] || !visible_[F(f, 2)]) continue;
        ForPixels(projected_[F(f, 0)], projected_[F(f, 1)], projected_[F(f, 2)], camera,
                  [&](int x, int y) {
                    const int at = y * camera.width + x;
                    int& s = stamp_data[at];
                    if (s == generation_) return;
                    s = generation_;
                    float v = value_data[at];
                    if (v == kUncovered && loose_data[at] > 0) v = kCoveredByLoose;
                    sum += v;
                    ++count;
                    if (record) pixels_[c].push_back(at);
                  });
      }
    }
    if (area) *area = count;
    return sum;
  }
  // The pixels of the last recorded Score count as (no longer) covered by a loose part.
  void Add(int delta) {
    for (size_t c = 0; c < cameras_.size(); ++c) {
      uint16_t* loose = loose_[c].ptr<uint16_t>();
      for (int p : pixels_[c]) loose[p] = static_cast<uint16_t>(loose[p] + delta);
    }
  }
  std::vector<std::vector<int>> TakePixels() {
    return std::exchange(pixels_, std::vector<std::vector<int>>(cameras_.size()));
  }
  void SetPixels(std::vector<std::vector<int>> pixels) { pixels_ = std::move(pixels); }

 private:
  // Calls visit(x, y) for each pixel whose centre lies in the triangle (edges included, as
  // RasterizeSilhouette fills them), row by row: each edge bounds a row's span on one side.
  template <typename Visit>
  static void ForPixels(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                        const Eigen::Vector2d& c, const Camera& camera, const Visit& visit) {
    const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    if (area == 0) return;
    const double sign = area > 0 ? 1.0 : -1.0;
    // Clamped before the cast: a vertex near the camera plane projects beyond any int.
    auto inside = [](double v, int size) { return std::clamp(v, -1.0, size + 1.0); };
    const int x0 = std::max(0, static_cast<int>(std::ceil(
                                   inside(std::min({a.x(), b.x(), c.x()}), camera.width)))),
              x1 = std::min(camera.width - 1, static_cast<int>(std::floor(inside(
                                                  std::max({a.x(), b.x(), c.x()}), camera.width)))),
              y0 = std::max(0, static_cast<int>(std::ceil(
                                   inside(std::min({a.y(), b.y(), c.y()}), camera.height)))),
              y1 = std::min(camera.height - 1, static_cast<int>(std::floor(inside(
                                                   std::max({a.y(), b.y(), c.y()}), camera.height))));
    if (x0 > x1) return;
    const Eigen::Vector2d* corners[3] = {&a, &b, &c};
    constexpr double kSlack = 1e-9;  // a centre on an edge is inside
    for (int y = y0; y <= y1; ++y) {
      double lo = x0, hi = x1;
      for (int k = 0; k < 3 && lo <= hi; ++k) {
        const Eigen::Vector2d& p = *corners[k];
        const Eigen::Vector2d& q = *corners[(k + 1) % 3];
        // edge(x) = sign ((q - p).x (y - p.y) - (q - p).y (x - p.x)) = A + B x >= 0
        const double B = -sign * (q.y() - p.y());
        const double A = sign * ((q.x() - p.x()) * (y - p.y()) + (q.y() - p.y()) * p.x());
        if (B > 0) lo = std::max(lo, std::ceil(-A / B - kSlack));
        else if (B < 0) hi = std::min(hi, std::floor(-A / B + kSlack));
        else if (A < 0) hi = lo - 1;
      }
      for (int x = static_cast<int>(lo); x <= static_cast<int>(hi); ++x) visit(x, y);
    }
  }

  const std::vector<Camera>& cameras_;
  std::vector<char> abstains_;
  std::vector<cv::Mat> values_, loose_, stamp_;
  std::vector<std::vector<int>> pixels_;
  std::vector<Eigen::Vector2d> projected_;
  std::vector<char> visible_;
  int generation_ = 0;
};

PartFitter::PartFitter(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                       const std::vector<int>& held, const PartFitOptions& options,
                       double weld_distance)
    : options_(options), V_(V) {
  std::string why;
  if (!options.Check(&why)) ThrowInvalid("PartFitter: ", why);
  if (V.cols() != 3 || F.cols() != 3) ThrowInvalid("PartFitter: V and F must be n x 3");
  const int n = static_cast<int>(V.rows());
  for (int h : held)
    if (h < 0 || h >= n) ThrowInvalid("PartFitter: no vertex ", h, " of ", n);
  if (held.empty()) return;  // nothing to hang a part from
  int count = 0;
  const Eigen::VectorXi label = WeldedComponents(V, F, weld_distance, &count);
  std::vector<int> part_of(n), local(n);
  parts_.resize(count);
  for (int i = 0; i < n; ++i) {
    part_of[i] = label[i];
    local[i] = static_cast<int>(parts_[part_of[i]].vertices.size());
    parts_[part_of[i]].vertices.push_back(i);
  }
  std::vector<char> constrained(count, 0);
  for (int h : held) constrained[part_of[h]] = 1;
  std::vector<int> face_count(count, 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f) ++face_count[part_of[F(f, 0)]];
  is_loose_.assign(count, 0);
  std::vector<int> candidates;
  for (int c = 0; c < count; ++c)
    if (!constrained[c] && face_count[c] > 0) candidates.push_back(c);
  // A raw scan's thousands of debris islands would make the linking below quadratic in them:
  // the largest parts are fitted, the rest left on their bridges.
  if (static_cast<int>(candidates.size()) > options.max_parts) {
    std::stable_sort(candidates.begin(), candidates.end(),
                     [&](int a, int b) { return face_count[a] > face_count[b]; });
    candidates.resize(options.max_parts);
    std::sort(candidates.begin(), candidates.end());
  }
  for (int c : candidates) is_loose_[c] = 1;
  if (candidates.empty()) return;

  int fixed = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) fixed += constrained[part_of[F(f, 0)]];
  fixed_faces_.resize(fixed, 3);
  for (int c = 0; c < count; ++c) {
    Part& part = parts_[c];
    part.faces.resize(face_count[c], 3);
    part.rest = Rows(V, part.vertices);
  }
  std::vector<int> filled(count, 0);
  fixed = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int c = part_of[F(f, 0)];
    if (constrained[c]) fixed_faces_.row(fixed++) = F.row(f);
    for (int k = 0; k < 3; ++k) parts_[c].faces(filled[c], k) = local[F(f, k)];
    ++filled[c];
  }

  // Per loose part, its nearest vertex pair with every other part.
  struct Link {
    double distance = std::numeric_limits<double>::infinity();
    int own = -1, other = -1;
  };
  std::vector<std::vector<Link>> links(count);
  for (int p : candidates) {
    links[p].assign(count, Link());
    const Part& part = parts_[p];
    // A bridge vertex needs no more than a few hundred of a large part's vertices to pick from.
    const size_t every = std::max<size_t>(1, part.vertices.size() / kLinkVertices);
    for (size_t i = 0; i < part.vertices.size(); i += every)
      for (int j = 0; j < n; ++j) {
        const int q = part_of[j];
        if (q == p) continue;
        const double d = (V.row(part.vertices[i]) - V.row(j)).squaredNorm();
        if (d < links[p][q].distance) links[p][q] = {d, static_cast<int>(i), j};
      }
  }
  // Grown from the constrained parts, the nearest loose part first: each hangs from the part
  // it is nearest to among those already placed (a foot from its leg, not from the hips).
  std::vector<char> placed = constrained;
  std::vector<char> done(count, 0);
  for (size_t step = 0; step < candidates.size(); ++step) {
    double best = std::numeric_limits<double>::infinity();
    int best_p = -1, best_q = -1;
    for (int p : candidates) {
      if (done[p]) continue;
      for (int q = 0; q < count; ++q)
        if (placed[q] && links[p][q].distance < best) {
          best = links[p][q].distance;
          best_p = p, best_q = q;
        }
    }
    if (best_p < 0) break;  // only when no part is placed: held is not empty, so never
    Part& part = parts_[best_p];
    part.parent = best_q;
    part.bridge = links[best_p][best_q].own;
    part.parent_vertex = links[best_p][best_q].other;
    part.bridge_length = std::sqrt(best);
    // The parent's motion that carries the part is taken where it hangs (kJointReach): a shin
    // loose from a body in one piece turns with the thigh, not with the whole body.
    const Part& parent = parts_[best_q];
    std::vector<std::pair<double, int>> near;
    for (int j : parent.vertices)
      near.emplace_back((V.row(j) - V.row(part.parent_vertex)).squaredNorm(), j);
    double extent = 0;  // of the part, from its bridge vertex
    for (int i : part.vertices)
      extent = std::max(extent, (V.row(i) - V.row(part.vertices[part.bridge])).norm());
    const double radius2 = (kJointReach * extent) * (kJointReach * extent);
    std::sort(near.begin(), near.end());
    size_t keep = 0;
    while (keep < near.size() && (keep < kMinJointVertices ||
                                  (keep < kMaxJointVertices && near[keep].first <= radius2)))
      ++keep;
    for (size_t i = 0; i < keep; ++i) part.joint.push_back(near[i].second);
    placed[best_p] = done[best_p] = 1;
    loose_.push_back(best_p);
  }
  previous_.resize(count);
}

Eigen::MatrixXd PartFitter::Fit(const Eigen::MatrixXd& V_t, const std::vector<Camera>& cameras,
                                const std::vector<cv::Mat>& silhouettes) {
  last_evaluations_ = 0;
  if (loose_.empty()) return V_t;
  if (V_t.rows() != V_.rows() || V_t.cols() != 3)
    ThrowInvalid("PartFitter::Fit: V_t must be ", V_.rows(), " x 3");
  auto positions = [](const Part& part, const Eigen::MatrixXd& V) {
    return Rows(V, part.vertices);
  };
  auto place = [](const Part& part, const Pose& pose) {
    return Eigen::MatrixXd((part.rest * pose.R.transpose()).rowwise() + pose.t.transpose());
  };
  auto put = [](const Part& part, const Eigen::MatrixXd& P, Eigen::MatrixXd* V) {
    for (size_t i = 0; i < part.vertices.size(); ++i) V->row(part.vertices[i]) = P.row(i);
  };
  // The last frame's pose of part p carried by its parent's motion since then (parent at V).
  const bool has_previous = previous_V_.rows() == V_.rows();
  auto carried = [&](int p, const Eigen::MatrixXd& V) {
    Pose motion;
    RigidMotion(Rows(previous_V_, parts_[p].joint), Rows(V, parts_[p].joint), &motion.R,
                &motion.t);
    const Pose& last = previous_[p];
    return Pose{motion.R * last.R, motion.R * last.t + motion.t};
  };
  // The loose parts where they will most likely be (carried on, else the solve's) cover their
  // pixels until each is fitted in turn.
  Eigen::MatrixXd out = V_t;
  if (has_previous)
    for (int p : loose_) put(parts_[p], place(parts_[p], carried(p, out)), &out);
  Scorer scorer(cameras, silhouettes, V_t, fixed_faces_);
  std::vector<std::vector<std::vector<int>>> pixels(parts_.size());
  for (int p : loose_) {
    scorer.Score(positions(parts_[p], out), parts_[p].faces, nullptr, true);
    scorer.Add(+1);
    pixels[p] = scorer.TakePixels();
  }

  using Vector6d = Eigen::Matrix<double, 6, 1>;
  for (int p : loose_) {
    const Part& part = parts_[p];
    scorer.SetPixels(std::move(pixels[p]));
    scorer.Add(-1);
    // Starts: the solve's pose, and the last frame's fitted pose carried by the parent's motion.
    std::vector<Pose> starts(1);
    RigidMotion(part.rest, positions(part, V_t), &starts[0].R, &starts[0].t);
    if (has_previous) starts.push_back(carried(p, out));
    const Eigen::Vector3d anchor = out.row(part.parent_vertex).transpose();
    auto bridge_penalty = [&](const Pose& q) {
      const Eigen::Vector3d bridge = q.R * part.rest.row(part.bridge).transpose() + q.t;
      const double change =
          ((bridge - anchor).norm() - part.bridge_length) / options_.bridge_tolerance;
      return options_.bridge_weight * change * change;
    };
    int area = 0;
    double best_start = -std::numeric_limits<double>::infinity();
    Pose start = starts.back();
    for (const Pose& s : starts) {
      int a = 0;
      const double score =
          scorer.Score(place(part, s), part.faces, &a) / std::max(a, 1) - bridge_penalty(s);
      ++last_evaluations_;
      if (score > best_start) best_start = score, start = s, area = a;
    }

    Pose pose = start;
    if (area >= options_.min_pixels) {
      const Eigen::Vector3d pivot = start.R * part.rest.row(part.bridge).transpose() + start.t;
      const double scale = 1.0 / area;
      auto pose_of = [&](const Vector6d& x) {
        const Eigen::Matrix3d R = RotationOf(x.head<3>());
        return Pose{R * start.R, R * (start.t - pivot) + pivot + x.tail<3>()};
      };
      auto objective = [&](const Vector6d& x) {
        const Pose q = pose_of(x);
        const double angle = x.head<3>().norm() / kPriorAngle;
        const double shift = x.tail<3>().norm() / kPriorShift;
        ++last_evaluations_;
        return scorer.Score(place(part, q), part.faces, nullptr) * scale - bridge_penalty(q) -
               options_.prior_weight * (angle * angle + shift * shift);
      };
      Vector6d x = Vector6d::Zero();
      double best = objective(x);
      double rotation = options_.rotation_step, translation = options_.translation_step;
      for (int evaluations = 1; evaluations < options_.max_evaluations;) {
        const bool rotate = rotation >= options_.min_rotation_step;
        const bool shift = translation >= options_.min_translation_step;
        if (!rotate && !shift) break;
        bool improved = false;
        for (int k = 0; k < 6 && evaluations < options_.max_evaluations; ++k) {
          if (k < 3 ? !rotate : !shift) continue;
          for (double sign : {1.0, -1.0}) {
            Vector6d y = x;
            y[k] += sign * (k < 3 ? rotation : translation);
            const double value = objective(y);
            ++evaluations;
            if (value > best) {
              best = value, x = y, improved = true;
              break;
            }
          }
        }
        if (!improved) rotation *= 0.5, translation *= 0.5;
      }
      pose = pose_of(x);
    }
    const Eigen::MatrixXd P = place(part, pose);
    put(part, P, &out);
    previous_[p] = pose;
    scorer.Score(P, part.faces, nullptr, true);
    scorer.Add(+1);
  }
  previous_V_ = out;
  return out;
}

void PartFitter::Continue(const Eigen::MatrixXd& previous) {
  if (previous.rows() == 0) {
    previous_V_.resize(0, 3);
    return;
  }
  if (previous.rows() != V_.rows() || previous.cols() != 3)
    ThrowInvalid("PartFitter::Continue: previous must be ", V_.rows(), " x 3");
  for (int p : loose_)
    RigidMotion(parts_[p].rest, Rows(previous, parts_[p].vertices), &previous_[p].R,
                &previous_[p].t);
  previous_V_ = previous;
}

}  // namespace meshcap

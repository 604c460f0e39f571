#include "feature/matching.h"

#include <Eigen/Dense>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/core/hal/hal.hpp>

#include "util/error.h"

namespace meshcap {

bool MatchOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = "MatchOptions." + message;
    return false;
  };
  if (!(ratio > 0 && ratio <= 1)) return fail("ratio (T_MATCH) must be in (0, 1]");
  if (!(max_epipolar_px > 0 && std::isfinite(max_epipolar_px)))
    return fail("max_epipolar_px must be > 0");
  if (!(max_pair_angle_deg > 0 && max_pair_angle_deg <= 180))
    return fail("max_pair_angle_deg must be in (0, 180]");
  return true;
}

Eigen::Vector2d IdealPixel(const Camera& camera, const Eigen::Vector2d& pixel) {
  if (!camera.HasDistortion()) return pixel;
  const double yd = (pixel.y() - camera.K(1, 2)) / camera.K(1, 1);
  const Eigen::Vector2d distorted((pixel.x() - camera.K(0, 2) - camera.K(0, 1) * yd) /
                                      camera.K(0, 0),
                                  yd);
  const Eigen::Vector2d n = camera.Undistort(distorted);
  return {camera.K(0, 0) * n.x() + camera.K(0, 1) * n.y() + camera.K(0, 2),
          camera.K(1, 1) * n.y() + camera.K(1, 2)};
}

Eigen::Matrix3d FundamentalMatrix(const Camera& a, const Camera& b) {
  // b_from_a: x_b = R x_a + t.
  const Eigen::Matrix3d R = b.R * a.R.transpose();
  const Eigen::Vector3d t = b.t - R * a.t;
  if (t.norm() < 1e-12) ThrowInvalid("cameras '", a.name, "' and '", b.name,
                                     "' have the same centre: no epipolar geometry");
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  return b.K.inverse().transpose() * tx * R * a.K.inverse();
}

double EpipolarDistance(const Eigen::Matrix3d& F_ba, const Eigen::Vector2d& ideal_a,
                        const Eigen::Vector2d& ideal_b) {
  const Eigen::Vector3d xa(ideal_a.x(), ideal_a.y(), 1.0), xb(ideal_b.x(), ideal_b.y(), 1.0);
  const Eigen::Vector3d lb = F_ba * xa, la = F_ba.transpose() * xb;
  const double residual = std::abs(xb.dot(lb));
  const double db = residual / std::max(lb.head<2>().norm(), 1e-300);
  const double da = residual / std::max(la.head<2>().norm(), 1e-300);
  return std::max(da, db);
}

Eigen::Vector3d RigFocus(const std::vector<Camera>& cameras) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero(), centres = Eigen::Vector3d::Zero(),
                  axes = Eigen::Vector3d::Zero();
  for (const Camera& camera : cameras) {
    const Eigen::Vector3d c = camera.Center();
    const Eigen::Vector3d d = camera.R.row(2).transpose().normalized();  // optical axis in world
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - d * d.transpose();
    A += P;
    rhs += P * c;
    centres += c;
    axes += d;
  }
  const double n = static_cast<double>(cameras.size());
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(A);
  const Eigen::Vector3d s = svd.singularValues();
  if (cameras.size() < 2 || s(2) < 1e-3 * s(0))
    return centres / n + (axes.norm() > 0 ? axes.normalized() : Eigen::Vector3d::UnitZ());
  return A.ldlt().solve(rhs);
}

std::vector<std::pair<int, int>> MatchingPairs(const std::vector<Camera>& cameras,
                                               const MatchOptions& options) {
  const Eigen::Vector3d focus = RigFocus(cameras);
  const double cos_limit = std::cos(options.max_pair_angle_deg * M_PI / 180.0);
  std::vector<std::pair<int, int>> pairs;
  for (size_t a = 0; a < cameras.size(); ++a) {
    for (size_t b = a + 1; b < cameras.size(); ++b) {
      if (cameras[a].PointInCamera(focus).z() <= 0 || cameras[b].PointInCamera(focus).z() <= 0)
        continue;
      const Eigen::Vector3d da = (focus - cameras[a].Center()).normalized();
      const Eigen::Vector3d db = (focus - cameras[b].Center()).normalized();
      if (da.dot(db) >= cos_limit - 1e-12)
        pairs.emplace_back(static_cast<int>(a), static_cast<int>(b));
    }
  }
  return pairs;
}

namespace {

float SquaredDistance(const cv::Mat& a, int i, const cv::Mat& b, int j) {
  return cv::hal::normL2Sqr_(a.ptr<float>(i), b.ptr<float>(j), a.cols);
}

// Guided mode: the epipolar band decides who competes. Descriptor distances are computed only
// for the pairs on the band (a few per keypoint instead of all #a x #b: at 1004 px with
// corners the full matrix was ~70% of tracking), and a keypoint's whole row only when it has
// a single candidate on the band (its second nearest is then the nearest off the band).
std::vector<FeatureMatch> MatchGuided(const Features& a, const Camera& camera_a,
                                      const Features& b, const Camera& camera_b,
                                      const MatchOptions& options) {
  const Eigen::Matrix3d F = FundamentalMatrix(camera_a, camera_b);
  std::vector<Eigen::Vector3d> xa(a.size()), xb(b.size());
  std::vector<double> inv_la(b.size()), inv_lb(a.size());  // 1 / |line normal|
  for (int i = 0; i < a.size(); ++i) {
    const Eigen::Vector2d p = IdealPixel(camera_a, a.points[i].cast<double>());
    xa[i] = Eigen::Vector3d(p.x(), p.y(), 1.0);
    inv_lb[i] = 1.0 / std::max((F * xa[i]).head<2>().norm(), 1e-300);
  }
  for (int j = 0; j < b.size(); ++j) {
    const Eigen::Vector2d p = IdealPixel(camera_b, b.points[j].cast<double>());
    xb[j] = Eigen::Vector3d(p.x(), p.y(), 1.0);
    inv_la[j] = 1.0 / std::max((F.transpose() * xb[j]).head<2>().norm(), 1e-300);
  }
  struct Best {
    int index = -1;
    float first = INFINITY, second = INFINITY;  // squared distances on the band
    float epipolar = 0;
  };
  std::vector<Best> ab(a.size());
  std::vector<float> off_band(a.size(), INFINITY);  // nearest off the band, per keypoint of a
  std::vector<int> best_in_a(b.size(), -1);
  std::vector<float> best_in_a_distance(b.size(), INFINITY);
  const double limit = options.max_epipolar_px;
  std::vector<double> epipolar(b.size());  // of keypoint i of a to each keypoint of b [px]
  for (int i = 0; i < a.size(); ++i) {
    const Eigen::RowVector3d lb = (F * xa[i]).transpose();
    Best& n = ab[i];
    int candidates = 0;
    for (int j = 0; j < b.size(); ++j) {
      epipolar[j] = std::abs(lb * xb[j]) * std::max(inv_lb[i], inv_la[j]);
      candidates += epipolar[j] <= limit;
    }
    for (int j = 0; j < b.size(); ++j) {
      if (!(epipolar[j] <= limit)) {
        if (candidates == 1)
          off_band[i] = std::min(off_band[i], SquaredDistance(a.descriptors, i, b.descriptors, j));
        continue;
      }
      const float d = SquaredDistance(a.descriptors, i, b.descriptors, j);
      if (d < n.first) {
        n.second = n.first, n.first = d, n.index = j, n.epipolar = static_cast<float>(epipolar[j]);
      } else if (d < n.second) {
        n.second = d;
      }
      if (d < best_in_a_distance[j]) best_in_a_distance[j] = d, best_in_a[j] = i;
    }
  }
  std::vector<FeatureMatch> matches;
  std::vector<int> used_b(b.size(), -1);
  for (int ia = 0; ia < a.size(); ++ia) {
    const Best& n = ab[ia];
    if (n.index < 0) continue;
    const float second = std::isfinite(n.second) ? n.second : off_band[ia];
    if (!std::isfinite(second)) continue;
    const float ratio = std::sqrt(n.first) / std::max(std::sqrt(second), 1e-12f);
    if (!(ratio < options.ratio)) continue;
    const int ib = n.index;
    if (options.mutual && best_in_a[ib] != ia) continue;
    FeatureMatch match{ia, ib, ratio, n.epipolar};
    if (used_b[ib] >= 0) {
      if (matches[used_b[ib]].ratio > ratio) matches[used_b[ib]] = match;
      continue;
    }
    used_b[ib] = static_cast<int>(matches.size());
    matches.push_back(match);
  }
  return matches;
}

}  // namespace

std::vector<FeatureMatch> MatchFeatures(const Features& a, const Camera& camera_a,
                                        const Features& b, const Camera& camera_b,
                                        const MatchOptions& options) {
  std::string problem;
  if (!options.Check(&problem)) ThrowInvalid(problem);
  std::vector<FeatureMatch> matches;
  if (a.size() < 1 || b.size() < 2) return matches;

  if (options.guided) return MatchGuided(a, camera_a, b, camera_b, options);
  // One distance matrix serves both directions (nearest two a -> b, nearest b -> a): half the
  // work of two knnMatch calls. Squared L2 compared, ratio on the square roots.
  cv::Mat distances;  // #a by #b CV_32F squared Euclidean distances
  cv::batchDistance(a.descriptors, b.descriptors, distances, CV_32F, cv::noArray(),
                    cv::NORM_L2SQR);
  struct Nearest {
    int index = -1;
    float first = INFINITY, second = INFINITY;
  };
  std::vector<Nearest> ab(a.size());
  std::vector<int> best_in_a(b.size(), -1);
  std::vector<float> best_in_a_distance(b.size(), INFINITY);
  for (int i = 0; i < a.size(); ++i) {
    const float* row = distances.ptr<float>(i);
    Nearest& n = ab[i];
    for (int j = 0; j < b.size(); ++j) {
      const float d = row[j];
      if (d < n.first) {
        n.second = n.first, n.first = d, n.index = j;
      } else if (d < n.second) {
        n.second = d;
      }
      if (d < best_in_a_distance[j]) best_in_a_distance[j] = d, best_in_a[j] = i;
    }
  }

  const Eigen::Matrix3d F = FundamentalMatrix(camera_a, camera_b);
  std::vector<int> used_b(b.size(), -1);  // b row -> index in matches
  for (int ia = 0; ia < a.size(); ++ia) {
    const Nearest& n = ab[ia];
    if (n.index < 0 || !std::isfinite(n.second)) continue;
    const float ratio = std::sqrt(n.first) / std::max(std::sqrt(n.second), 1e-12f);
    if (!(ratio < options.ratio)) continue;
    const int ib = n.index;
    if (options.mutual && best_in_a[ib] != ia) continue;
    const Eigen::Vector2d xa = IdealPixel(camera_a, a.points[ia].cast<double>());
    const Eigen::Vector2d xb = IdealPixel(camera_b, b.points[ib].cast<double>());
    const double epipolar = EpipolarDistance(F, xa, xb);
    if (!(epipolar <= options.max_epipolar_px)) continue;
    FeatureMatch match{ia, ib, ratio, static_cast<float>(epipolar)};
    if (used_b[ib] >= 0) {  // without the mutual check: keep the better of the two
      if (matches[used_b[ib]].ratio > ratio) matches[used_b[ib]] = match;
      continue;
    }
    used_b[ib] = static_cast<int>(matches.size());
    matches.push_back(match);
  }
  return matches;
}

}  // namespace meshcap

#include "pipeline/silhouette_fit.h"

#include <cmath>

#include "mesh/radius_grid.h"
#include "util/error.h"

namespace meshcap {

bool SilhouetteFitOptions::Check(std::string* error) const {
  auto fail = [&](const char* message) {
    if (error) *error = message;
    return false;
  };
  if (!(spacing > 0) || !std::isfinite(spacing)) return fail("fit spacing must be > 0 metres");
  if (iterations < 1 || iterations > 20) return fail("fit iterations must be in 1..20");
  if (!(weight > 0) || !std::isfinite(weight)) return fail("fit weight must be > 0");
  if (!(track_weight > 0) || !std::isfinite(track_weight))
    return fail("fit track_weight must be > 0");
  if (!(max_distance > 0) || !std::isfinite(max_distance))
    return fail("fit max_distance must be > 0 metres");
  if (!(tolerance >= 0) || !std::isfinite(tolerance)) return fail("fit tolerance must be >= 0");
  return true;
}

SilhouetteFitter::SilhouetteFitter(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                   const std::vector<int>& track_targets,
                                   const SilhouetteFitOptions& options,
                                   const DeformOptions& deform)
    : options_(options), track_targets_(track_targets), deformer_(deform) {
  std::string error;
  if (!options_.Check(&error)) ThrowInvalid("silhouette fit: ", error);
  // Fit vertices spaced on the scan, greedily in vertex order (deterministic); track targets
  // (and their UV-seam copies, at distance 0) block their surroundings.
  Eigen::MatrixXd taken(V.rows(), 3);
  int count = 0;
  for (int t : track_targets) taken.row(count++) = V.row(t);
  std::vector<int> targets = track_targets;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    bool free = true;
    // A fresh grid per acceptance would be quadratic; the taken set is small (hundreds), so a
    // linear scan over it is cheaper than maintaining a dynamic grid.
    for (int k = 0; k < count && free; ++k)
      free = (taken.row(k) - V.row(i)).squaredNorm() >= options_.spacing * options_.spacing;
    if (!free) continue;
    taken.row(count++) = V.row(i);
    fit_vertices_.push_back(static_cast<int>(i));
    targets.push_back(static_cast<int>(i));
  }
  deformer_.Precompute(V, F, targets);
}

namespace {
constexpr double kIdleWeight = 1e-3;  // of options.weight
}  // namespace

Eigen::MatrixXd SilhouetteFitter::Fit(const Eigen::MatrixXd& V_t, const VisualHull& hull) {
  const int T = static_cast<int>(track_targets_.size());
  const int H = T + fit_vertex_count();
  last_outside_ = 0;
  if (hull.V.rows() == 0) {
    correction_.resize(0, 3);
    return V_t;
  }
  const double near_radius = std::min(options_.max_distance, 4 * hull.voxel_size + 1e-9);
  const RadiusGrid near(hull.V, near_radius), far(hull.V, options_.max_distance);
  auto nearest_surface = [&](const Eigen::Vector3d& p, Eigen::Vector3d* s) {
    double d2 = 0;
    int i = near.Nearest(p, &d2);
    if (i < 0) i = far.Nearest(p, &d2);
    if (i < 0) return false;
    *s = hull.V.row(i).transpose();
    return true;
  };

  const Eigen::MatrixXd start =
      correction_.rows() == V_t.rows() ? Eigen::MatrixXd(V_t + correction_) : V_t;
  Eigen::MatrixXd positions(H, 3);
  Eigen::VectorXd weights = Eigen::VectorXd::Zero(H);
  for (int h = 0; h < T; ++h) {
    positions.row(h) = V_t.row(track_targets_[h]);
    weights[h] = options_.track_weight;
  }
  // A fit point once found outside keeps a target in later rounds (held where it got to when
  // back inside), so it does not spring back to the feature solve's position.
  std::vector<char> engaged(H, 0);
  Eigen::MatrixXd V = start;
  for (int round = 0; round < options_.iterations; ++round) {
    int outside = 0;
    for (int h = T; h < H; ++h) {
      const Eigen::Vector3d p = V.row(fit_vertices_[h - T]).transpose();
      Eigen::Vector3d s;
      if (!hull.Contains(p, options_.tolerance) && nearest_surface(p, &s)) {
        positions.row(h) = s.transpose();
        engaged[h] = 1;
        ++outside;
      } else if (engaged[h]) {
        positions.row(h) = p.transpose();
      } else {
        positions.row(h) = start.row(fit_vertices_[h - T]);
      }
      // An idle fit point holds the start faintly: a mesh part with no track and nothing
      // outside stays where it is instead of leaving its solve undetermined.
      weights[h] = engaged[h] ? options_.weight : kIdleWeight * options_.weight;
    }
    if (round == 0) last_outside_ = outside;
    if (outside == 0) break;
    V = deformer_.SolvePositions(start, positions, weights);
  }
  correction_ = V - V_t;
  return V;
}

}  // namespace meshcap

#include "deform/constraint_selection.h"

#include <cmath>
#include <limits>
#include <random>
#include <unordered_map>

#include "util/error.h"

namespace meshcap {

namespace {

// Points hashed into cubic cells of side t_dist, for radius queries.
class Grid {
 public:
  Grid(const Eigen::MatrixXd& points, const std::vector<int>& ids, double cell)
      : points_(points), cell_(cell) {
    for (int id : ids) cells_[Key(Cell(points.row(id)))].push_back(id);
  }
  template <typename Visit>
  void ForEachWithin(const Eigen::RowVector3d& p, double radius, Visit visit) const {
    const Eigen::Vector3i c = Cell(p);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (int id : it->second)
            if ((points_.row(id) - p).norm() <= radius) visit(id);
        }
  }

 private:
  Eigen::Vector3i Cell(const Eigen::RowVector3d& p) const {
    return Eigen::Vector3i(int(std::floor(p[0] / cell_)), int(std::floor(p[1] / cell_)),
                           int(std::floor(p[2] / cell_)));
  }
  static int64_t Key(const Eigen::Vector3i& c) {
    return (int64_t(c[0]) * 73856093) ^ (int64_t(c[1]) * 19349663) ^ (int64_t(c[2]) * 83492791);
  }
  const Eigen::MatrixXd& points_;
  double cell_;
  std::unordered_map<int64_t, std::vector<int>> cells_;
};

}  // namespace

bool ConstraintSelectionOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (!(t_dist > 0) || !std::isfinite(t_dist))
    return fail("ConstraintSelectionOptions.t_dist must be > 0 (metres)");
  if (!(max_vertex_distance >= 0)) return fail("ConstraintSelectionOptions.max_vertex_distance must be >= 0");
  return true;
}

ConstraintSelection SelectConstraints(const Eigen::MatrixXd& positions,
                                      const Eigen::VectorXd& confidence, const Eigen::MatrixXd& V,
                                      const ConstraintSelectionOptions& options,
                                      const std::vector<int>& known_vertices,
                                      const std::vector<int>& preselected) {
  std::string error;
  if (!options.Check(&error)) ThrowInvalid(error);
  if (positions.cols() != 3) ThrowInvalid("SelectConstraints: positions must be N x 3");
  if (confidence.size() != positions.rows())
    ThrowInvalid("SelectConstraints: ", confidence.size(), " confidences for ", positions.rows(),
                 " points");
  if (V.cols() != 3 || V.rows() == 0) ThrowInvalid("SelectConstraints: V must be #V x 3, #V > 0");
  if (!known_vertices.empty() && known_vertices.size() != size_t(positions.rows()))
    ThrowInvalid("SelectConstraints: ", known_vertices.size(), " known vertices for ",
                 positions.rows(), " points");
  for (int v : known_vertices)
    if (v >= V.rows()) ThrowInvalid("SelectConstraints: known vertex ", v, " of ", V.rows());

  ConstraintSelection result;
  const int n = static_cast<int>(positions.rows());
  // Closest vertex of every known point (brute force: N x #V is small next to tracking).
  std::vector<int> candidates, closest(n, -1);
  std::vector<double> closest_distance(n, 0);
  for (int i = 0; i < n; ++i) {
    if (!positions.row(i).allFinite() || !std::isfinite(confidence[i]) || !(confidence[i] > 0))
      continue;
    if (!known_vertices.empty() && known_vertices[i] >= 0) {
      closest[i] = known_vertices[i];
      closest_distance[i] = (V.row(closest[i]) - positions.row(i)).norm();
    } else {
      Eigen::Index vertex = 0;
      const double d2 = (V.rowwise() - positions.row(i)).rowwise().squaredNorm().minCoeff(&vertex);
      closest[i] = static_cast<int>(vertex);
      closest_distance[i] = std::sqrt(d2);
    }
    if (options.max_vertex_distance > 0 && closest_distance[i] > options.max_vertex_distance) {
      ++result.dropped_far;
      continue;
    }
    candidates.push_back(i);
  }

  // Seeded Fisher-Yates on the candidates (mt19937_64 output is fixed by the standard; the
  // modulo keeps the order the same on every standard library).
  std::vector<int> order = candidates;
  std::mt19937_64 rng(options.seed);
  for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[rng() % i]);

  const Grid grid(positions, candidates, options.t_dist);
  std::vector<char> available(n, 0);
  for (int i : candidates) available[i] = 1;
  std::vector<char> vertex_taken(V.rows(), 0);
  for (int p : preselected)
    if (p < 0 || p >= n || !available[p])
      ThrowInvalid("SelectConstraints: preselected point ", p, " is not a known point");
  order.insert(order.begin(), preselected.begin(), preselected.end());
  const size_t forced = preselected.size();
  for (size_t k = 0; k < order.size(); ++k) {
    const int seed_point = order[k];
    if (!available[seed_point]) continue;
    int best = seed_point;
    if (k >= forced)
      grid.ForEachWithin(positions.row(seed_point), options.t_dist, [&](int id) {
        if (available[id] && (confidence[id] > confidence[best] ||
                              (confidence[id] == confidence[best] && id < best)))
          best = id;
      });
    grid.ForEachWithin(positions.row(best), options.t_dist, [&](int id) { available[id] = 0; });
    available[best] = 0;
    if (vertex_taken[closest[best]]) {
      ++result.dropped_shared_vertex;
      continue;
    }
    vertex_taken[closest[best]] = 1;
    result.tracks.push_back(best);
    result.target_vertices.push_back(closest[best]);
    result.vertex_distances.push_back(closest_distance[best]);
  }
  return result;
}

}  // namespace meshcap

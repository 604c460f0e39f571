#include "deform/point_rotations.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

namespace meshcap {

std::vector<std::pair<int, int>> MinimumSpanningTree(const Eigen::MatrixXd& weights) {
  const int n = static_cast<int>(weights.rows());
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<std::pair<int, int>> edges;
  std::vector<char> in_tree(n, 0);
  std::vector<double> best(n, kInf);
  std::vector<int> from(n, -1);
  for (int added = 0; added < n; ++added) {
    // Next node: the cheapest connection, or a new root when nothing is reachable.
    int next = -1;
    for (int i = 0; i < n; ++i)
      if (!in_tree[i] && (next < 0 || best[i] < best[next])) next = i;
    in_tree[next] = 1;
    if (from[next] >= 0) edges.emplace_back(from[next], next);
    for (int i = 0; i < n; ++i) {
      const double w = weights(next, i);
      if (!in_tree[i] && w < best[i]) {
        best[i] = w;
        from[i] = next;
      }
    }
  }
  return edges;
}

bool SpansPlane(const Eigen::Matrix3Xd& vectors, double ratio) {
  if (vectors.cols() < 2) return false;
  const Eigen::Vector3d s = Eigen::JacobiSVD<Eigen::Matrix3d>(vectors * vectors.transpose())
                                .singularValues();  // squared singular values of `vectors`
  return s[0] > 0 && std::sqrt(s[1] / s[0]) > ratio;
}

Eigen::Quaterniond BestRotation(const Eigen::Matrix3Xd& from, const Eigen::Matrix3Xd& to) {
  if (from.cols() == 0) return Eigen::Quaterniond::Identity();
  if (SpansPlane(from) && SpansPlane(to)) {
    const Eigen::Matrix3d cov = to * from.transpose();  // sum_k to_k from_k^T
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d fix = Eigen::Matrix3d::Identity();
    fix(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
    const Eigen::Matrix3d R = svd.matrixU() * fix * svd.matrixV().transpose();
    return Eigen::Quaterniond(R).normalized();
  }
  int longest = 0;
  for (int k = 1; k < from.cols(); ++k)
    if (from.col(k).squaredNorm() > from.col(longest).squaredNorm()) longest = k;
  if (from.col(longest).squaredNorm() == 0 || to.col(longest).squaredNorm() == 0)
    return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond::FromTwoVectors(from.col(longest), to.col(longest));
}

Eigen::Quaterniond DampedTwistRotation(const Eigen::Matrix3Xd& from, const Eigen::Matrix3Xd& to,
                                       double planarity_floor) {
  const Eigen::Quaterniond best = BestRotation(from, to);
  if (planarity_floor <= 0 || from.cols() < 2) return best;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(from * from.transpose());
  const Eigen::Vector3d s2 = eigen.eigenvalues().cwiseMax(0.0);  // ascending, squared
  if (!(s2[2] > 0)) return best;
  const double planarity = std::sqrt(s2[1] / s2[2]);
  const double fraction =
      std::clamp((planarity - planarity_floor) / (1.0 - planarity_floor), 0.0, 1.0);
  if (fraction >= 1.0) return best;
  // The principal direction, signed per edge so opposite edges add up.
  const Eigen::Vector3d axis = eigen.eigenvectors().col(2);
  const Eigen::VectorXd along = from.transpose() * axis;
  const Eigen::Vector3d a = from * along, b = to * along;
  if (!(a.squaredNorm() > 0) || !(b.squaredNorm() > 0)) return best;
  const Eigen::Quaterniond swing = Eigen::Quaterniond::FromTwoVectors(a, b);
  const Eigen::Quaterniond twist = best * swing.conjugate();
  return (Eigen::Quaterniond::Identity().slerp(fraction, twist) * swing).normalized();
}

std::vector<std::vector<int>> RotationNeighbourhoods(const std::vector<std::pair<int, int>>& tree,
                                                     const Eigen::MatrixXd& reference,
                                                     int max_hops) {
  const int n = static_cast<int>(reference.rows());
  std::vector<std::vector<int>> adjacent(n);
  for (const auto& [a, b] : tree) {
    adjacent[a].push_back(b);
    adjacent[b].push_back(a);
  }
  std::vector<std::vector<int>> result(n);
  std::vector<int> hops(n, -1);
  for (int h = 0; h < n; ++h) {
    // Breadth-first, one ring at a time.
    std::vector<int> ring = {h}, visited = {h};
    hops[h] = 0;
    for (int hop = 1; hop <= std::max(1, max_hops); ++hop) {
      std::vector<int> next;
      for (int u : ring)
        for (int w : adjacent[u])
          if (hops[w] < 0) {
            hops[w] = hop;
            next.push_back(w);
            visited.push_back(w);
            result[h].push_back(w);
          }
      if (next.empty()) break;
      ring = std::move(next);
      Eigen::Matrix3Xd vectors(3, result[h].size());
      for (size_t k = 0; k < result[h].size(); ++k)
        vectors.col(k) = (reference.row(result[h][k]) - reference.row(h)).transpose();
      if (SpansPlane(vectors)) break;
    }
    for (int v : visited) hops[v] = -1;
  }
  return result;
}

void TreeOrder(int count, const std::vector<std::pair<int, int>>& tree, std::vector<int>* order,
               std::vector<int>* parent) {
  std::vector<std::vector<int>> adjacent(count);
  for (const auto& [a, b] : tree) {
    adjacent[a].push_back(b);
    adjacent[b].push_back(a);
  }
  order->clear();
  parent->assign(count, -1);
  std::vector<char> seen(count, 0);
  for (int root = 0; root < count; ++root) {
    if (seen[root]) continue;
    seen[root] = 1;
    std::deque<int> queue = {root};
    while (!queue.empty()) {
      const int u = queue.front();
      queue.pop_front();
      order->push_back(u);
      for (int w : adjacent[u])
        if (!seen[w]) {
          seen[w] = 1;
          (*parent)[w] = u;
          queue.push_back(w);
        }
    }
  }
}

}  // namespace meshcap

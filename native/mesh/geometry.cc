#include "mesh/geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <queue>
#include <unordered_map>
#include <utility>

#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace meshcap {

namespace {

Eigen::Vector3d Corner(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, int f, int c) {
  return V.row(F(f, c)).transpose();
}

bool RepeatsIndex(const Eigen::MatrixXi& F, int f) {
  return F(f, 0) == F(f, 1) || F(f, 1) == F(f, 2) || F(f, 2) == F(f, 0);
}

// Union-find with path halving.
int Find(std::vector<int>& parent, int x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

Eigen::VectorXi Labels(std::vector<int>& parent, int* count) {
  const int n = static_cast<int>(parent.size());
  Eigen::VectorXi labels(n);
  std::vector<int> label_of_root(n, -1);
  int next = 0;
  for (int i = 0; i < n; ++i) {
    const int root = Find(parent, i);
    if (label_of_root[root] < 0) label_of_root[root] = next++;
    labels[i] = label_of_root[root];
  }
  if (count) *count = next;
  return labels;
}

}  // namespace

bool IsDegenerateTriangle(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, int f) {
  if (RepeatsIndex(F, f)) return true;
  const Eigen::Vector3d a = Corner(V, F, f, 0), b = Corner(V, F, f, 1), c = Corner(V, F, f, 2);
  const double sum_sq = (b - a).squaredNorm() + (c - b).squaredNorm() + (a - c).squaredNorm();
  const double area = 0.5 * (b - a).cross(c - a).norm();
  return !(area > kDegenerateAreaRatio * sum_sq);  // also true for sum_sq == 0
}

Eigen::SparseMatrix<double> CotangentLaplacian(const Eigen::MatrixXd& V,
                                               const Eigen::MatrixXi& F) {
  const int n = static_cast<int>(V.rows());
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(F.rows() * 12);
  for (int f = 0; f < F.rows(); ++f) {
    // A degenerate triangle has no sensible stiffness: with its area clamped its element stays
    // PSD but of rank 1 for collinear corners, which leaves a vertex only such triangles use
    // undetermined in a solve. Left out, that vertex is isolated (the solvers bridge it).
    if (IsDegenerateTriangle(V, F, f)) continue;
    const Eigen::Vector3d p[3] = {Corner(V, F, f, 0), Corner(V, F, f, 1), Corner(V, F, f, 2)};
    const double twice_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    for (int c = 0; c < 3; ++c) {
      const int j = (c + 1) % 3, k = (c + 2) % 3;
      const double cot = (p[j] - p[c]).dot(p[k] - p[c]) / twice_area;
      const double w = 0.5 * cot;
      const int vj = F(f, j), vk = F(f, k);
      triplets.emplace_back(vj, vk, -w);
      triplets.emplace_back(vk, vj, -w);
      triplets.emplace_back(vj, vj, w);
      triplets.emplace_back(vk, vk, w);
    }
  }
  Eigen::SparseMatrix<double> L(n, n);
  L.setFromTriplets(triplets.begin(), triplets.end());
  return L;
}

Eigen::VectorXd TriangleAreas(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  Eigen::VectorXd areas(F.rows());
  for (int f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = Corner(V, F, f, 0), b = Corner(V, F, f, 1), c = Corner(V, F, f, 2);
    areas[f] = 0.5 * (b - a).cross(c - a).norm();
  }
  return areas;
}

Eigen::SparseMatrix<double> MassMatrix(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  const Eigen::VectorXd areas = TriangleAreas(V, F);
  Eigen::VectorXd diagonal = Eigen::VectorXd::Zero(V.rows());
  for (int f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) diagonal[F(f, c)] += areas[f] / 3.0;
  Eigen::SparseMatrix<double> M(V.rows(), V.rows());
  std::vector<Eigen::Triplet<double>> triplets;
  for (int i = 0; i < V.rows(); ++i) triplets.emplace_back(i, i, diagonal[i]);
  M.setFromTriplets(triplets.begin(), triplets.end());
  return M;
}

double SignedVolume(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  double volume = 0;
  for (int f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = Corner(V, F, f, 0), b = Corner(V, F, f, 1), c = Corner(V, F, f, 2);
    volume += a.dot(b.cross(c));
  }
  return volume / 6.0;
}

Eigen::VectorXd TriangleQuality(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  Eigen::VectorXd quality(F.rows());
  for (int f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = Corner(V, F, f, 0), b = Corner(V, F, f, 1), c = Corner(V, F, f, 2);
    const double sum_sq = (b - a).squaredNorm() + (c - b).squaredNorm() + (a - c).squaredNorm();
    const double area = 0.5 * (b - a).cross(c - a).norm();
    quality[f] = IsDegenerateTriangle(V, F, f) ? std::numeric_limits<double>::infinity()
                                               : sum_sq / (4.0 * std::sqrt(3.0) * area) - 1.0;
  }
  return quality;
}

double MeanTriangleQuality(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  const Eigen::VectorXd quality = TriangleQuality(V, F);
  double sum = 0;
  int count = 0;
  for (int f = 0; f < quality.size(); ++f) {
    if (std::isfinite(quality[f])) {
      sum += quality[f];
      ++count;
    }
  }
  return count ? sum / count : 0.0;
}

double DegenerateTriangleQuality() {
  // At area = kDegenerateAreaRatio * S: S / (4 sqrt(3) A) - 1.
  return 1.0 / (4.0 * std::sqrt(3.0) * kDegenerateAreaRatio) - 1.0;
}

double MeanTriangleQuality(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                           const Eigen::MatrixXd& V_scan) {
  const Eigen::VectorXd quality = TriangleQuality(V, F), scan = TriangleQuality(V_scan, F);
  double sum = 0;
  int count = 0;
  for (int f = 0; f < quality.size(); ++f) {
    if (!std::isfinite(scan[f])) continue;
    sum += std::min(quality[f], DegenerateTriangleQuality());
    ++count;
  }
  return count ? sum / count : 0.0;
}

void RigidMotion(const Eigen::MatrixXd& from, const Eigen::MatrixXd& to, Eigen::Matrix3d* R,
                 Eigen::Vector3d* t) {
  const Eigen::Vector3d cf = from.colwise().mean(), ct = to.colwise().mean();
  const Eigen::Matrix3d H = (from.rowwise() - cf.transpose()).transpose() *
                            (to.rowwise() - ct.transpose());
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  *R = svd.matrixV() * D * svd.matrixU().transpose();
  *t = ct - *R * cf;
}

Eigen::VectorXi ConnectedComponents(int vertex_count, const Eigen::MatrixXi& F, int* count) {
  std::vector<int> parent(vertex_count);
  std::iota(parent.begin(), parent.end(), 0);
  for (int f = 0; f < F.rows(); ++f)
    for (int c = 1; c < 3; ++c) parent[Find(parent, F(f, c))] = Find(parent, F(f, 0));
  return Labels(parent, count);
}

Eigen::VectorXi WeldedComponents(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                 double weld_distance, int* count) {
  std::vector<int> representatives;
  const std::vector<int> weld = WeldVertices(V, weld_distance, &representatives);
  Eigen::MatrixXi F_welded(F.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) F_welded(f, k) = weld[F(f, k)];
  const Eigen::VectorXi label =
      ConnectedComponents(static_cast<int>(representatives.size()), F_welded, count);
  Eigen::VectorXi out(V.rows());
  for (Eigen::Index i = 0; i < V.rows(); ++i) out[i] = label[weld[i]];
  return out;
}

Eigen::VectorXi MatrixComponents(const Eigen::SparseMatrix<double>& A, int* count) {
  std::vector<int> parent(A.rows());
  std::iota(parent.begin(), parent.end(), 0);
  for (int col = 0; col < A.outerSize(); ++col)
    for (Eigen::SparseMatrix<double>::InnerIterator it(A, col); it; ++it)
      if (it.row() != it.col() && it.value() != 0)
        parent[Find(parent, static_cast<int>(it.row()))] = Find(parent, static_cast<int>(it.col()));
  return Labels(parent, count);
}

Eigen::MatrixXd EdgeGraphDistances(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                   const std::vector<int>& sources,
                                   const std::vector<int>& targets) {
  const int n = static_cast<int>(V.rows());
  // Adjacency in CSR form; duplicate edges are harmless for Dijkstra.
  std::vector<int> degree(n + 1, 0);
  for (int f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      ++degree[F(f, c)];
      ++degree[F(f, (c + 1) % 3)];
    }
  std::vector<int> offset(n + 1, 0);
  for (int i = 0; i < n; ++i) offset[i + 1] = offset[i] + degree[i];
  std::vector<int> fill(offset.begin(), offset.end() - 1), neighbour(offset[n]);
  for (int f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int a = F(f, c), b = F(f, (c + 1) % 3);
      neighbour[fill[a]++] = b;
      neighbour[fill[b]++] = a;
    }

  constexpr double kInf = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd result(sources.size(), targets.size());
  std::vector<double> dist(n);
  std::vector<char> is_target(n, 0);
  for (int t : targets) is_target[t] = 1;
  using Item = std::pair<double, int>;
  for (size_t s = 0; s < sources.size(); ++s) {
    std::fill(dist.begin(), dist.end(), kInf);
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
    dist[sources[s]] = 0;
    queue.emplace(0.0, sources[s]);
    size_t targets_left = targets.size();
    std::vector<char> settled_target(n, 0);
    while (!queue.empty() && targets_left > 0) {
      const auto [d, v] = queue.top();
      queue.pop();
      if (d > dist[v]) continue;
      if (is_target[v] && !settled_target[v]) {
        settled_target[v] = 1;
        // A vertex listed several times in targets counts several times.
        for (int t : targets) targets_left -= (t == v) ? 1 : 0;
      }
      for (int e = offset[v]; e < offset[v + 1]; ++e) {
        const int w = neighbour[e];
        const double nd = d + (V.row(v) - V.row(w)).norm();
        if (nd < dist[w]) {
          dist[w] = nd;
          queue.emplace(nd, w);
        }
      }
    }
    for (size_t t = 0; t < targets.size(); ++t) result(s, t) = dist[targets[t]];
  }
  return result;
}

void MidpointSubdivide(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, Eigen::MatrixXd* V_out,
                       Eigen::MatrixXi* F_out) {
  std::map<std::pair<int, int>, int> midpoint;
  std::vector<Eigen::RowVector3d> points;
  for (int i = 0; i < V.rows(); ++i) points.push_back(V.row(i));
  auto mid = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    auto it = midpoint.find(key);
    if (it != midpoint.end()) return it->second;
    const int index = static_cast<int>(points.size());
    points.push_back(0.5 * (V.row(a) + V.row(b)));
    midpoint.emplace(key, index);
    return index;
  };
  Eigen::MatrixXi out(F.rows() * 4, 3);
  for (int f = 0; f < F.rows(); ++f) {
    const int a = F(f, 0), b = F(f, 1), c = F(f, 2);
    const int ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
    out.row(4 * f + 0) << a, ab, ca;
    out.row(4 * f + 1) << ab, b, bc;
    out.row(4 * f + 2) << ca, bc, c;
    out.row(4 * f + 3) << ab, bc, ca;
  }
  V_out->resize(points.size(), 3);
  for (size_t i = 0; i < points.size(); ++i) V_out->row(i) = points[i];
  *F_out = std::move(out);
}

std::vector<int> WeldVertices(const Eigen::MatrixXd& V, double distance,
                              std::vector<int>* representatives) {
  const int n = static_cast<int>(V.rows());
  std::vector<int> weld(n);
  representatives->clear();
  if (!(distance > 0)) {
    for (int i = 0; i < n; ++i) weld[i] = i;
    representatives->assign(weld.begin(), weld.end());
    return weld;
  }
  // A hash grid of cell size `distance`: each vertex joins the first earlier representative
  // within the distance.
  auto key = [](int64_t x, int64_t y, int64_t z) {
    return (x * 73856093) ^ (y * 19349663) ^ (z * 83492791);
  };
  std::unordered_map<int64_t, std::vector<int>> grid;
  for (int i = 0; i < n; ++i) {
    const int64_t cx = int64_t(std::floor(V(i, 0) / distance)),
                  cy = int64_t(std::floor(V(i, 1) / distance)),
                  cz = int64_t(std::floor(V(i, 2) / distance));
    int found = -1;
    for (int dx = -1; dx <= 1 && found < 0; ++dx)
      for (int dy = -1; dy <= 1 && found < 0; ++dy)
        for (int dz = -1; dz <= 1 && found < 0; ++dz) {
          const auto it = grid.find(key(cx + dx, cy + dy, cz + dz));
          if (it == grid.end()) continue;
          for (int r : it->second)
            if ((V.row(i) - V.row((*representatives)[r])).norm() <= distance) {
              found = r;
              break;
            }
        }
    if (found >= 0) {
      weld[i] = found;
    } else {
      weld[i] = static_cast<int>(representatives->size());
      grid[key(cx, cy, cz)].push_back(weld[i]);
      representatives->push_back(i);
    }
  }
  return weld;
}

}  // namespace meshcap

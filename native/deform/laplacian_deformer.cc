#include "deform/laplacian_deformer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <thread>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include "deform/dense_kernels.h"
#include "deform/point_rotations.h"
#include "mesh/geometry.h"
#include "mesh/triangle_mesh.h"
#include "util/error.h"

namespace meshcap {

namespace {

// Added to the Euclidean distance between points on different components, so the MST joins
// components only where it must.
constexpr double kDisconnectedPenalty = 1e3;  // [m]

// Solver vertices from which the per-frame work is split over two threads.
constexpr int kThreadedVertices = 8192;

// Iterations of the polar rotation fit per vertex and rigid round (warm-started: it changes little
// between rounds).
constexpr int kPolarSteps = 2;
// Weight of a vertex's current rotation in its rigid fit, relative to its edge fan's.
constexpr double kRotationPrior = 0.01;

// Rotates v by the unit quaternion (w, x, y, z): v + 2w (u x v) + 2 u x (u x v).
inline Eigen::Vector3d Rotate(const Eigen::Vector4d& q, const Eigen::Vector3d& v) {
  const Eigen::Vector3d u(q[1], q[2], q[3]);
  const Eigen::Vector3d uv = u.cross(v);
  return v + 2.0 * (q[0] * uv + u.cross(uv));
}

}  // namespace

bool DeformOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (!(weight > 0) || !std::isfinite(weight)) return fail("DeformOptions.weight must be > 0");
  if (!(confidence_scale >= 0) || !std::isfinite(confidence_scale))
    return fail("DeformOptions.confidence_scale must be >= 0 (0 = per-frame mean)");
  if (rotation_hops < 1 || rotation_hops > 16)
    return fail("DeformOptions.rotation_hops must be in 1..16");
  if (!(twist_planarity >= 0 && twist_planarity < 1))
    return fail("DeformOptions.twist_planarity must be in [0, 1)");
  if (!(bridge_weight > 0) || !std::isfinite(bridge_weight))
    return fail("DeformOptions.bridge_weight must be > 0");
  if (rigid_iterations < 0 || rigid_iterations > 100)
    return fail("DeformOptions.rigid_iterations must be in 0..100");
  if (threads < 0 || threads > 2) return fail("DeformOptions.threads must be 0 (automatic), 1 or 2");
  if (!(weld_distance >= 0) || !std::isfinite(weld_distance))
    return fail("DeformOptions.weld_distance must be >= 0 metres");
  return true;
}

LaplacianDeformer::LaplacianDeformer(DeformOptions options) : options_(options) {
  std::string error;
  if (!options_.Check(&error)) ThrowInvalid(error);
}

void LaplacianDeformer::Precompute(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                   const std::vector<int>& targets,
                                   const Eigen::MatrixXd& reference_positions) {
  precomputed_ = false;
  volume_a_.resize(0, 3);  // RestoreVolume needs a Solve of this precomputation
  ValidateMesh(V, F, "LaplacianDeformer: scan");
  const int n = static_cast<int>(V.rows());
  const int h_count = static_cast<int>(targets.size());
  if (h_count == 0) ThrowInvalid("LaplacianDeformer: no target vertices");
  std::vector<char> is_target(n, 0);
  for (int t : targets) {
    if (t < 0 || t >= n) ThrowInvalid("LaplacianDeformer: target vertex ", t, " outside 0..", n - 1);
    if (is_target[t]) ThrowInvalid("LaplacianDeformer: target vertex ", t, " listed twice");
    is_target[t] = 1;
  }
  // Weld coincident vertices (UV-seam duplicates) for the solver.
  input_vertex_count_ = n;
  input_targets_ = targets;
  std::vector<int> representatives;
  weld_ = WeldVertices(V, options_.weld_distance, &representatives);
  Eigen::MatrixXd V_welded(representatives.size(), 3);
  for (size_t r = 0; r < representatives.size(); ++r) V_welded.row(r) = V.row(representatives[r]);
  Eigen::MatrixXi F_welded(F.rows(), 3);
  for (int f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) F_welded(f, c) = weld_[F(f, c)];
  std::vector<int> targets_welded(h_count);
  std::vector<int> target_of(representatives.size(), -1);
  for (int h = 0; h < h_count; ++h) {
    targets_welded[h] = weld_[targets[h]];
    if (target_of[targets_welded[h]] >= 0)
      ThrowInvalid("LaplacianDeformer: target vertices ", targets[target_of[targets_welded[h]]],
                   " and ", targets[h], " coincide (closer than weld_distance)");
    target_of[targets_welded[h]] = h;
  }
  PrecomputeWelded(V_welded, F_welded, targets_welded, reference_positions);
}

void LaplacianDeformer::PrecomputeWelded(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                         const std::vector<int>& targets,
                                         const Eigen::MatrixXd& reference_positions) {
  const int n = static_cast<int>(V.rows());
  const int h_count = static_cast<int>(targets.size());
  V_ = V;
  F_ = F;
  rest_edges_.clear();  // built by the first rigid round
  // About the vertices' centroid: the same as SignedVolume on a closed scan, and on an open one
  // (boundary edges) still unchanged by moving or turning it.
  rest_volume_ = SignedVolume(V.rowwise() - V.colwise().mean(), F);
  targets_ = targets;
  if (reference_positions.size() == 0) {
    reference_.resize(h_count, 3);
    for (int h = 0; h < h_count; ++h) reference_.row(h) = V.row(targets[h]);
  } else {
    if (reference_positions.rows() != h_count || reference_positions.cols() != 3)
      ThrowInvalid("LaplacianDeformer: reference_positions must be ", h_count, " x 3, got ",
                   reference_positions.rows(), " x ", reference_positions.cols());
    if (!reference_positions.allFinite())
      ThrowInvalid("LaplacianDeformer: reference_positions are not finite");
    reference_ = reference_positions;
  }
  offsets_.resize(h_count, 3);
  for (int h = 0; h < h_count; ++h) offsets_.row(h) = V.row(targets[h]) - reference_.row(h);

  // Laplacian with bridges so that every component holds a target.
  L_ = CotangentLaplacian(V, F);
  int component_count = 0;
  const Eigen::VectorXi component = MatrixComponents(L_, &component_count);
  std::vector<char> anchored(component_count, 0);
  for (int t : targets) anchored[component[t]] = 1;
  std::vector<int> anchored_vertices;
  std::vector<std::vector<int>> members(component_count);
  for (int i = 0; i < n; ++i) {
    members[component[i]].push_back(i);
    if (anchored[component[i]]) anchored_vertices.push_back(i);
  }
  std::vector<Eigen::Triplet<double>> bridge_triplets;
  bridges_ = 0;
  for (int c = 0; c < component_count; ++c) {
    if (anchored[c]) continue;
    double best = std::numeric_limits<double>::infinity();
    int best_a = -1, best_b = -1;
    for (int a : members[c])
      for (int b : anchored_vertices) {
        const double d = (V.row(a) - V.row(b)).squaredNorm();
        if (d < best) {
          best = d;
          best_a = a;
          best_b = b;
        }
      }
    const double w = options_.bridge_weight;
    bridge_triplets.emplace_back(best_a, best_a, w);
    bridge_triplets.emplace_back(best_b, best_b, w);
    bridge_triplets.emplace_back(best_a, best_b, -w);
    bridge_triplets.emplace_back(best_b, best_a, -w);
    ++bridges_;
  }
  if (bridges_ > 0) {
    Eigen::SparseMatrix<double> bridge(n, n);
    bridge.setFromTriplets(bridge_triplets.begin(), bridge_triplets.end());
    L_ += bridge;
  }
  const Eigen::VectorXi bridged = MatrixComponents(L_, &components_);
  target_component_.resize(h_count);
  for (int h = 0; h < h_count; ++h) target_component_[h] = bridged[targets[h]];

  d_ = L_ * V;
  harmonic_.Precompute(L_, targets_);

  // K = L + delta e_k e_k^T at one vertex per component: positive definite, and for x with zero
  // component sums K^-1 x solves L y = x with y_k = 0.
  vertex_component_ = bridged;
  component_size_ = Eigen::VectorXd::Zero(components_);
  for (int i = 0; i < n; ++i) component_size_[bridged[i]] += 1;
  {
    const double delta = std::max(L_.diagonal().mean(), 1e-12);
    std::vector<char> pinned(components_, 0);
    std::vector<Eigen::Triplet<double>> pins;
    for (int i = 0; i < n; ++i)
      if (!pinned[bridged[i]]) {
        pinned[bridged[i]] = 1;
        pins.emplace_back(i, i, delta);
      }
    Eigen::SparseMatrix<double> K(n, n);
    K.setFromTriplets(pins.begin(), pins.end());
    K += L_;
    factor_.Compute(K);
  }
  Eigen::MatrixXd NS = Eigen::MatrixXd::Zero(n, h_count);
  for (int h = 0; h < h_count; ++h) NS(targets[h], h) = 1.0;
  ApplyPseudoInverse(&NS);
  ApplyPseudoInverse(&NS);  // now N^2 S
  G_.resize(h_count, h_count);
  for (int h = 0; h < h_count; ++h) G_.row(h) = NS.row(targets[h]);
  Y_ = PackPanels(NS);
  basis_ = PackPanels(harmonic_.basis());
  planes_.resize(PanelRows(n), 4);
  const bool two = options_.threads == 2 ||
                   (options_.threads == 0 && n >= kThreadedVertices &&
                    std::thread::hardware_concurrency() >= 2);
  if (two) {
    if (!threads_) threads_ = std::make_unique<ThreadPair>();
  } else {
    threads_.reset();
  }

  // MST over the points with edge-graph distances between their target vertices.
  Eigen::MatrixXd weights = EdgeGraphDistances(V, F, targets, targets);
  for (int a = 0; a < h_count; ++a) {
    weights(a, a) = std::numeric_limits<double>::infinity();
    for (int b = 0; b < a; ++b) {
      double w = std::min(weights(a, b), weights(b, a));
      if (!std::isfinite(w))
        w = kDisconnectedPenalty + (reference_.row(a) - reference_.row(b)).norm();
      weights(a, b) = weights(b, a) = w;
    }
  }
  tree_ = MinimumSpanningTree(weights);
  adjacent_.assign(h_count, {});
  for (const auto& [a, b] : tree_) {
    adjacent_[a].push_back(b);
    adjacent_[b].push_back(a);
  }
  TreeOrder(h_count, tree_, &tree_order_, &tree_parent_);
  point_rotations_.resize(h_count, 4);
  precomputed_ = true;
}

void LaplacianDeformer::EstimatePointRotations(const Eigen::MatrixXd& positions,
                                               const std::vector<char>& valid) {
  const int h_count = target_count();
  std::vector<char> known(h_count, 0);
  std::vector<int> hops(h_count);
  for (int h = 0; h < h_count; ++h) {
    if (!valid[h]) continue;
    // Valid tree nodes ring by ring; missing nodes are passed through without costing a hop,
    // as if their neighbours were joined.
    std::vector<int> used;
    std::fill(hops.begin(), hops.end(), -1);
    std::deque<int> queue = {h};
    hops[h] = 0;
    int ring = 1;
    for (; ring <= options_.rotation_hops; ++ring) {
      std::vector<int> next;
      std::deque<int> frontier = std::move(queue);
      queue.clear();
      while (!frontier.empty()) {
        const int u = frontier.front();
        frontier.pop_front();
        for (int w : adjacent_[u]) {
          if (hops[w] >= 0) continue;
          hops[w] = ring;
          if (valid[w]) {
            used.push_back(w);
            next.push_back(w);
          } else {
            frontier.push_back(w);  // same ring
          }
        }
      }
      queue.assign(next.begin(), next.end());
      if (queue.empty()) break;
      Eigen::Matrix3Xd vectors(3, used.size());
      for (size_t k = 0; k < used.size(); ++k)
        vectors.col(k) = (reference_.row(used[k]) - reference_.row(h)).transpose();
      if (SpansPlane(vectors)) break;
    }
    if (used.empty()) continue;
    Eigen::Matrix3Xd from(3, used.size()), to(3, used.size());
    for (size_t k = 0; k < used.size(); ++k) {
      from.col(k) = (reference_.row(used[k]) - reference_.row(h)).transpose();
      to.col(k) = (positions.row(used[k]) - positions.row(h)).transpose();
    }
    const Eigen::Quaterniond q = DampedTwistRotation(from, to, options_.twist_planarity);
    point_rotations_.row(h) << q.w(), q.x(), q.y(), q.z();
    known[h] = 1;
  }
  // Points without an estimate take the one of the nearest estimated point along the tree.
  for (int h = 0; h < h_count; ++h) {
    if (known[h]) continue;
    std::vector<char> seen(h_count, 0);
    std::deque<int> queue = {h};
    seen[h] = 1;
    int found = -1;
    while (!queue.empty() && found < 0) {
      const int u = queue.front();
      queue.pop_front();
      for (int w : adjacent_[u]) {
        if (seen[w]) continue;
        if (known[w]) {
          found = w;
          break;
        }
        seen[w] = 1;
        queue.push_back(w);
      }
    }
    if (found >= 0) point_rotations_.row(h) = point_rotations_.row(found);
    else point_rotations_.row(h) << 1, 0, 0, 0;
  }
  // q and -q are the same rotation: flip along the tree so neighbours agree before blending.
  const int first_root = tree_order_.empty() ? -1 : tree_order_.front();
  for (int u : tree_order_) {
    const int reference = tree_parent_[u] >= 0 ? tree_parent_[u] : first_root;
    if (reference >= 0 && reference != u &&
        point_rotations_.row(u).dot(point_rotations_.row(reference)) < 0)
      point_rotations_.row(u) *= -1.0;
  }
}

void LaplacianDeformer::CheckFrame(const Eigen::MatrixXd& positions, Eigen::Index values,
                                   const char* what) const {
  if (!precomputed_) throw Error("LaplacianDeformer::Solve before Precompute");
  const int h_count = target_count();
  if (positions.rows() != h_count || positions.cols() != 3)
    ThrowInvalid("LaplacianDeformer: positions must be ", h_count, " x 3, got ", positions.rows(),
                 " x ", positions.cols());
  if (values != h_count)
    ThrowInvalid("LaplacianDeformer: ", values, " ", what, " for ", h_count, " points");
}

Eigen::VectorXd LaplacianDeformer::Weights(const Eigen::MatrixXd& positions,
                                           const Eigen::VectorXd& confidence) const {
  CheckFrame(positions, confidence.size(), "confidences");
  const int h_count = target_count();
  std::vector<char> valid(h_count, 0);
  double confidence_sum = 0;
  int valid_count = 0;
  for (int h = 0; h < h_count; ++h) {
    valid[h] = positions.row(h).allFinite() && std::isfinite(confidence[h]) && confidence[h] > 0;
    if (valid[h]) {
      confidence_sum += confidence[h];
      ++valid_count;
    }
  }
  const double scale = options_.confidence_scale > 0 ? options_.confidence_scale
                       : valid_count > 0             ? confidence_sum / valid_count
                                                     : 1.0;
  Eigen::VectorXd w = Eigen::VectorXd::Zero(h_count);
  for (int h = 0; h < h_count; ++h)
    if (valid[h])
      w[h] = options_.weighting == ConfidenceWeighting::kUniform
                 ? options_.weight
                 : options_.weight * confidence[h] / scale;
  return w;
}

Eigen::VectorXd LaplacianDeformer::HoldUnweighted(const Eigen::VectorXd& confidence,
                                                  const Eigen::VectorXd& hold,
                                                  const Eigen::VectorXd& weighted) const {
  if (!precomputed_) throw Error("LaplacianDeformer::HoldUnweighted before Precompute");
  const int h_count = target_count();
  const Eigen::VectorXd& w = weighted.size() ? weighted : confidence;
  if (confidence.size() != h_count || hold.size() != h_count || w.size() != h_count)
    ThrowInvalid("LaplacianDeformer: HoldUnweighted needs ", h_count,
                 " confidences, hold confidences and weights, got ", confidence.size(), ", ",
                 hold.size(), " and ", w.size());
  std::vector<char> weighted_component(components_, 0);
  for (int h = 0; h < h_count; ++h)
    if (std::isfinite(w[h]) && w[h] > 0) weighted_component[target_component_[h]] = 1;
  Eigen::VectorXd out = confidence;
  for (int h = 0; h < h_count; ++h)
    if (!weighted_component[target_component_[h]]) out[h] = hold[h];
  return out;
}

Eigen::MatrixXd LaplacianDeformer::Solve(const Eigen::MatrixXd& positions,
                                         const Eigen::VectorXd& confidence) {
  return SolveWeighted(positions, Weights(positions, confidence));
}

Eigen::MatrixXd LaplacianDeformer::SolveWeighted(const Eigen::MatrixXd& positions,
                                                 const Eigen::VectorXd& weights,
                                                 const std::vector<char>& pinned) {
  CheckFrame(positions, weights.size(), "weights");
  volume_a_.resize(0, 3);  // set again by this solve's volume scale, if it completes
  const int n = static_cast<int>(V_.rows());
  const int h_count = target_count();
  if (!pinned.empty() && static_cast<int>(pinned.size()) != h_count)
    ThrowInvalid("LaplacianDeformer: ", pinned.size(), " pinned flags for ", h_count, " points");
  std::vector<char> valid(h_count, 0);
  Eigen::VectorXd w2(h_count);
  std::vector<double> component_weight(components_, 0.0);
  for (int h = 0; h < h_count; ++h) {
    valid[h] = positions.row(h).allFinite() && std::isfinite(weights[h]) && weights[h] > 0;
    const double w = valid[h] ? weights[h] : 0.0;
    w2[h] = w * w;
    component_weight[target_component_[h]] += w2[h];
  }
  for (int h = 0; h < h_count; ++h)
    if (!(component_weight[target_component_[h]] > 0))
      throw Error(Concat("deform: no valid constraint point on the mesh component of target vertex ",
                         targets_[h], " in this frame"));

  // (a, b) point rotations; (c) harmonic quaternion field, normalised.
  using Clock = std::chrono::steady_clock;
  auto seconds = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };
  const auto t0 = Clock::now();
  EstimatePointRotations(positions, valid);
  const auto t1 = Clock::now();
  // q_i = sum_j basis_ij Q_j (float), then per vertex normalise and rotate d_i.
  Eigen::Matrix<float, 4, Eigen::Dynamic> Qt = point_rotations_.transpose().cast<float>();
  rotations_.resize(n, 4);
  rotated_d_.resize(n, 3);
  ForRows(n, [&](int begin, int end) {
    Product4(basis_.data(), h_count, Qt.data(), begin, PanelRows(end), planes_.data(),
             planes_.rows());
    for (int i = begin; i < end; ++i) {
      Eigen::Vector4d q(planes_(i, 0), planes_(i, 1), planes_(i, 2), planes_(i, 3));
      const double norm = q.norm();
      q = norm > 1e-12 ? Eigen::Vector4d(q / norm) : Eigen::Vector4d(1, 0, 0, 0);
      rotations_.row(i) = q.transpose();
      // (d) rotated differential coordinates.
      rotated_d_.row(i) = Rotate(q, d_.row(i).transpose()).transpose();
    }
  });
  const auto t2 = Clock::now();
  // (e) a = N d'.
  solution_ = rotated_d_;
  ApplyPseudoInverse(&solution_);
  const auto t3 = Clock::now();
  Eigen::MatrixXd p = positions;
  for (int h = 0; h < h_count; ++h)
    if (valid[h] && options_.keep_offsets && (pinned.empty() || !pinned[h]))
      p.row(h) += Rotate(point_rotations_.row(h).transpose(), offsets_.row(h).transpose()).transpose();
  MeetPoints(p, w2);
  const auto t4 = Clock::now();
  for (int round = 0; round < options_.rigid_iterations; ++round) {
    FitLocalRotations();
    solution_ = rotated_d_;
    ApplyPseudoInverse(&solution_);
    MeetPoints(p, w2);
  }
  if (options_.preserve_volume) ScaleToRestVolume(p, w2);
  const auto t5 = Clock::now();
  timings_ = {seconds(t0, t1), seconds(t1, t2), seconds(t2, t3), seconds(t3, t4), seconds(t4, t5)};
  return Expand(solution_);
}

namespace {

// The scale s, from `start`, at which the triangles F over s a + b (both about their
// centroids) enclose 6 volume = target6: 6 volume(s) = sum over triangles of
// det(s a_0 + b_0, s a_1 + b_1, s a_2 + b_2), a cubic c[3] s^3 + .. + c[0], summed in one pass.
// Newton, kept within [0.5, 2] and only if it lowers the volume's error; else `start`.
double VolumeScale(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const Eigen::MatrixXi& F,
                   double target6, double start) {
  auto det = [](const Eigen::Vector3d& x, const Eigen::Vector3d& y, const Eigen::Vector3d& z) {
    return x.dot(y.cross(z));
  };
  double c[4] = {0, 0, 0, 0};
  for (int f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a0 = a.row(F(f, 0)), a1 = a.row(F(f, 1)), a2 = a.row(F(f, 2));
    const Eigen::Vector3d b0 = b.row(F(f, 0)), b1 = b.row(F(f, 1)), b2 = b.row(F(f, 2));
    c[3] += det(a0, a1, a2);
    c[2] += det(b0, a1, a2) + det(a0, b1, a2) + det(a0, a1, b2);
    c[1] += det(a0, b1, b2) + det(b0, a1, b2) + det(b0, b1, a2);
    c[0] += det(b0, b1, b2);
  }
  auto residual = [&](double s) { return ((c[3] * s + c[2]) * s + c[1]) * s + c[0] - target6; };
  auto slope = [&](double s) { return (3 * c[3] * s + 2 * c[2]) * s + c[1]; };
  double scale = start;
  for (int step = 0; step < 20; ++step) {
    const double d = slope(scale);
    if (!(std::abs(d) > 0)) break;
    const double next = std::clamp(scale - residual(scale) / d, 0.5, 2.0);
    if (std::abs(next - scale) < 1e-12) break;
    scale = next;
  }
  return std::abs(residual(scale)) < std::abs(residual(start)) ? scale : start;
}

}  // namespace

void LaplacianDeformer::ScaleToRestVolume(const Eigen::MatrixXd& p, const Eigen::VectorXd& w2) {
  // The solve is linear in the coordinates: v(s) = s a + b, with b the solution for d' = 0.
  const Eigen::MatrixXd full = solution_;
  solution_.setZero();
  MeetPoints(p, w2);
  // Both parts about their centroids (as rest_volume_): the centroid is linear in s too.
  const Eigen::MatrixXd coordinates = full - solution_;
  volume_a_mean_ = coordinates.colwise().mean();
  volume_b_mean_ = solution_.colwise().mean();
  volume_a_ = coordinates.rowwise() - volume_a_mean_;
  volume_b_ = solution_.rowwise() - volume_b_mean_;
  volume_scale_ = VolumeScale(volume_a_, volume_b_, F_, 6.0 * rest_volume_, 1.0);
  solution_ = (volume_scale_ * volume_a_ + volume_b_).rowwise() +
              (volume_b_mean_ + volume_scale_ * volume_a_mean_);
}

Eigen::MatrixXd LaplacianDeformer::RestoreVolume(const Eigen::MatrixXd& refined) const {
  if (!options_.preserve_volume || volume_a_.rows() != V_.rows()) return refined;
  if (refined.rows() != input_vertex_count_ || refined.cols() != 3)
    throw std::invalid_argument(Concat("RestoreVolume: refined must be ", input_vertex_count_,
                                       " x 3, got ", refined.rows(), " x ", refined.cols()));
  // u in solver rows (welded copies move alike), then v(s) = s a + (b + u) about its centroid.
  Eigen::MatrixXd u(V_.rows(), 3);
  for (int i = input_vertex_count_ - 1; i >= 0; --i) u.row(weld_[i]) = refined.row(i);
  u -= solution_;
  const Eigen::RowVector3d u_mean = u.colwise().mean();
  const Eigen::MatrixXd b = volume_b_ + (u.rowwise() - u_mean);
  const double scale = VolumeScale(volume_a_, b, F_, 6.0 * rest_volume_, volume_scale_);
  return Expand((scale * volume_a_ + b).rowwise() +
                (volume_b_mean_ + u_mean + scale * volume_a_mean_));
}

void LaplacianDeformer::FitLocalRotations() {
  const int n = static_cast<int>(V_.rows());
  // L is symmetric: column i holds -w_ij for every neighbour j (bridges included). Its rest
  // edges are kept in L's own order, and the frame is read row-major: the loops below visit
  // each vertex's neighbours, which column-major #V x 3 matrices scatter over three far rows.
  if (rest_edges_.empty()) {
    L_.makeCompressed();  // the edges are indexed by the position of L's values
    rest_edges_.resize(L_.nonZeros());
    for (int i = 0; i < n; ++i)
      for (Eigen::SparseMatrix<double>::InnerIterator it(L_, i); it; ++it)
        rest_edges_[&it.value() - L_.valuePtr()] = (V_.row(i) - V_.row(it.row())).transpose();
  }
  const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> now = solution_;
  local_rotations_.resize(n);
  ForRows(n, [&](int begin, int end) {
    for (int i = begin; i < end; ++i) {
      // A = sum_j w_ij e_ij(now) e_ij(rest)^T; the rotation R minimising
      // sum_j w_ij |e_ij(now) - R e_ij(rest)|^2 is the one nearest A. Found by the iteration of
      // Mueller et al. 2016 ("A robust method to extract the rotational part of deformations")
      // from the vertex's current rotation: a few cross products instead of a 3 x 3 SVD.
      // Negative (obtuse) cotangent weights are left out of the fit, and the vertex's current
      // rotation is added with 1% of the fan's weight: a one-ring that is flat, collinear or
      // degenerate leaves A rank-deficient, its nearest rotation undetermined, and without the
      // prior rounding (1e-7 m) turned such vertices by arbitrary angles (mm to cm on the sample).
      Eigen::Quaterniond q(rotations_(i, 0), rotations_(i, 1), rotations_(i, 2), rotations_(i, 3));
      Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
      double fan = 0;
      for (Eigen::SparseMatrix<double>::InnerIterator it(L_, i); it; ++it) {
        if (it.row() == i || !(it.value() < 0)) continue;
        const Eigen::Vector3d& rest = rest_edges_[&it.value() - L_.valuePtr()];
        const Eigen::Vector3d edge = (now.row(i) - now.row(it.row())).transpose();
        A.noalias() -= it.value() * edge * rest.transpose();
        fan -= it.value() * rest.squaredNorm();
      }
      A += kRotationPrior * fan * q.toRotationMatrix();
      for (int step = 0; step < kPolarSteps; ++step) {
        const Eigen::Matrix3d R = q.toRotationMatrix();
        const Eigen::Vector3d torque =
            R.col(0).cross(A.col(0)) + R.col(1).cross(A.col(1)) + R.col(2).cross(A.col(2));
        const double stiffness =
            std::abs(R.col(0).dot(A.col(0)) + R.col(1).dot(A.col(1)) + R.col(2).dot(A.col(2)));
        const Eigen::Vector3d omega = torque / (stiffness + 1e-9 * fan);
        const double angle = omega.norm();
        if (!(angle > 1e-9)) break;
        // At most a quarter turn per step: far from the optimum the step is a direction only.
        q = Eigen::Quaterniond(Eigen::AngleAxisd(std::min(angle, M_PI / 2), omega / angle)) * q;
        q.normalize();
      }
      local_rotations_[i] = q.toRotationMatrix();
      rotations_.row(i) << q.w(), q.x(), q.y(), q.z();
    }
  });
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> d(n, 3);
  ForRows(n, [&](int begin, int end) {
    for (int i = begin; i < end; ++i) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (Eigen::SparseMatrix<double>::InnerIterator it(L_, i); it; ++it)
        if (it.row() != i)
          sum.noalias() -= 0.5 * it.value() * ((local_rotations_[i] + local_rotations_[it.row()]) *
                                               rest_edges_[&it.value() - L_.valuePtr()]);
      d.row(i) = sum.transpose();
    }
  });
  rotated_d_ = d;
}

void LaplacianDeformer::MeetPoints(const Eigen::MatrixXd& p, const Eigen::VectorXd& w2) {
  // The small system for r (H x 3) and alpha (#components x 3). Points of weight 0 have r = 0
  // exactly, so only the weighted ones enter it.
  const int n = static_cast<int>(V_.rows());
  const int h_count = target_count();
  std::vector<int> active;
  for (int h = 0; h < h_count; ++h)
    if (w2[h] > 0) active.push_back(h);
  const int a_count = static_cast<int>(active.size());
  const int m = a_count + components_;
  Eigen::MatrixXd system = Eigen::MatrixXd::Zero(m, m);
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(m, 3);
  for (int a = 0; a < a_count; ++a) {
    const int h = active[a];
    for (int b = 0; b < a_count; ++b) system(a, b) = w2[h] * G_(h, active[b]);
    system(a, a) += 1.0;
    system(a, a_count + target_component_[h]) = -w2[h];
    system(a_count + target_component_[h], a) = 1.0;
    rhs.row(a) = w2[h] * (solution_.row(targets_[h]) - p.row(h));
  }
  const Eigen::MatrixXd x = system.partialPivLu().solve(rhs);
  // v = N d' - Y r + E alpha (r padded to 4 floats).
  Eigen::Matrix<float, 4, Eigen::Dynamic> Rt =
      Eigen::Matrix<float, 4, Eigen::Dynamic>::Zero(4, h_count);
  for (int a = 0; a < a_count; ++a) Rt.col(active[a]).head<3>() = x.row(a).transpose().cast<float>();
  ForRows(n, [&](int begin, int end) {
    Product4(Y_.data(), h_count, Rt.data(), begin, PanelRows(end), planes_.data(), planes_.rows());
    for (int i = begin; i < end; ++i)
      for (int c = 0; c < 3; ++c)
        solution_(i, c) += x(a_count + vertex_component_[i], c) - double(planes_(i, c));
  });
}

template <typename Part>
void LaplacianDeformer::ForRows(int n, const Part& part) {
  if (!threads_) {
    part(0, n);
    return;
  }
  // Chunks claimed by whichever thread is free, so a late worker delays nothing.
  constexpr int kChunks = 8;
  const int chunk = static_cast<int>(PanelRows((n + kChunks - 1) / kChunks));
  threads_->Run(kChunks, [&](int k) {
    const int begin = std::min(n, k * chunk), end = std::min(n, (k + 1) * chunk);
    if (begin < end) part(begin, end);
  });
}

Eigen::MatrixXd LaplacianDeformer::SolvePositions(const Eigen::MatrixXd& rest,
                                                  const Eigen::MatrixXd& positions,
                                                  const Eigen::VectorXd& weights) {
  if (!precomputed_) throw Error("LaplacianDeformer::SolvePositions before Precompute");
  volume_a_.resize(0, 3);  // solution_ is no longer a Solve's
  const int h_count = target_count();
  if (rest.rows() != input_vertex_count_ || rest.cols() != 3 || !rest.allFinite())
    ThrowInvalid("LaplacianDeformer: rest must be finite ", input_vertex_count_, " x 3, got ",
                 rest.rows(), " x ", rest.cols());
  if (positions.rows() != h_count || positions.cols() != 3 || weights.size() != h_count)
    ThrowInvalid("LaplacianDeformer: positions must be ", h_count, " x 3 with ", h_count,
                 " weights");
  Eigen::VectorXd w2 = Eigen::VectorXd::Zero(h_count);
  std::vector<double> component_weight(components_, 0.0);
  for (int h = 0; h < h_count; ++h) {
    if (positions.row(h).allFinite() && std::isfinite(weights[h]) && weights[h] > 0)
      w2[h] = weights[h] * weights[h];
    component_weight[target_component_[h]] += w2[h];
  }
  for (int c = 0; c < components_; ++c)
    if (!(component_weight[c] > 0))
      throw Error(Concat("deform: a mesh component has no weighted point (component ", c, ")"));
  Eigen::MatrixXd rest_welded(V_.rows(), 3);
  for (int i = 0; i < input_vertex_count_; ++i) rest_welded.row(weld_[i]) = rest.row(i);
  solution_ = L_ * rest_welded;
  ApplyPseudoInverse(&solution_);
  MeetPoints(positions, w2);
  return Expand(solution_);
}

Eigen::MatrixXd LaplacianDeformer::Expand(const Eigen::MatrixXd& welded) const {
  if (welded.rows() == input_vertex_count_) return welded;
  Eigen::MatrixXd out(input_vertex_count_, welded.cols());
  for (int i = 0; i < input_vertex_count_; ++i) out.row(i) = welded.row(weld_[i]);
  return out;
}

void LaplacianDeformer::RemoveComponentMeans(Eigen::MatrixXd* X) const {
  Eigen::MatrixXd sums = Eigen::MatrixXd::Zero(components_, X->cols());
  for (int i = 0; i < X->rows(); ++i) sums.row(vertex_component_[i]) += X->row(i);
  for (int c = 0; c < components_; ++c) sums.row(c) /= component_size_[c];
  for (int i = 0; i < X->rows(); ++i) X->row(i) -= sums.row(vertex_component_[i]);
}

void LaplacianDeformer::ApplyPseudoInverse(Eigen::MatrixXd* X) {
  RemoveComponentMeans(X);
  Eigen::MatrixXd Y;
  factor_.Solve(*X, &Y, threads_.get());
  RemoveComponentMeans(&Y);
  *X = std::move(Y);
}

std::vector<Eigen::MatrixXd> LaplacianDeformer::SolveSequence(
    const std::vector<Eigen::MatrixXd>& positions, const std::vector<Eigen::VectorXd>& confidence,
    const ProgressCallback& progress) {
  if (positions.size() != confidence.size())
    ThrowInvalid("LaplacianDeformer: ", positions.size(), " frames of positions but ",
                 confidence.size(), " of confidences");
  ProgressReporter reporter(progress);
  std::vector<Eigen::MatrixXd> result;
  result.reserve(positions.size());
  for (size_t t = 0; t < positions.size(); ++t) {
    if (progress)
      reporter.Report({.stage = "deform", .camera = "", .frame = static_cast<int>(t),
                       .fraction = double(t) / double(positions.size())});
    try {
      result.push_back(Solve(positions[t], confidence[t]));
    } catch (const std::invalid_argument& e) {
      ThrowInvalid("frame ", t, ": ", e.what());
    } catch (const Cancelled&) {
      throw;
    } catch (const Error& e) {
      throw Error(Concat("frame ", t, ": ", e.what()));
    }
  }
  if (progress) reporter.Report({.stage = "deform", .camera = "", .frame = -1, .fraction = 1.0});
  return result;
}

}  // namespace meshcap

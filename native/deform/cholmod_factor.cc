#include "deform/cholmod_factor.h"

#include <cholmod.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <queue>
#include <vector>

#include "deform/thread_pair.h"
#include "util/error.h"

namespace meshcap {

namespace {

// A copy of a simplicial factor P A P^T = L D L^T (or L L^T) for 3-column solves: the strictly
// lower L by rows (forward) and by columns (back-substitution), the diagonal scalings, and the
// columns split into two disjoint sets of elimination subtrees plus their ancestors ("top").
struct TriangularSolver {
  int n = 0;
  std::vector<int> perm;                    // row k of P A P^T = row perm[k] of A
  std::vector<int> col_ptr, col_row;        // CSC of strictly lower L
  std::vector<double> col_val;
  std::vector<double> pre, post;            // x_j = (y_j pre_j - sum) post_j; forward scale post
  std::vector<double> forward_scale;
  // Parts: disjoint sets of subtrees, tasks that either thread claims (more parts than threads,
  // so a thread that starts late on a shared machine takes fewer).
  static constexpr int kParts = 6;
  std::vector<int> part[kParts], top;       // increasing column order
  std::vector<int> part_groups[kParts], top_groups;
  std::vector<int> col_split;               // per column: its entries from here on are top rows
  std::vector<int> top_position;            // per row: index in top, or -1
  std::vector<double> top_sums[kParts];     // per part: 3 x top.size() partial sums
  double parallel_fraction = 0;
  std::vector<double> work;                 // n x 3 interleaved

  void Build(const cholmod_factor* f);
  // groups: (first column, column count) pairs in increasing column order.
  void Forward(const std::vector<int>& groups, double* top_sums);
  void Backward(const std::vector<int>& groups);
  template <int G> void ForwardGroup(int c, double* top_sums);
  template <int G> void BackwardGroup(int c);
  std::vector<int> Groups(const std::vector<int>& cols, const std::vector<int>& parent) const;
  void Split(const std::vector<double>& weight, const std::vector<int>& parent);
};

void TriangularSolver::Build(const cholmod_factor* f) {
  n = static_cast<int>(f->n);
  const int* Lp = static_cast<const int*>(f->p);
  const int* Li = static_cast<const int*>(f->i);
  const int* Lnz = static_cast<const int*>(f->nz);
  const double* Lx = static_cast<const double*>(f->x);
  const int* P = static_cast<const int*>(f->Perm);
  perm.resize(n);
  for (int k = 0; k < n; ++k) perm[k] = P ? P[k] : k;
  col_ptr.assign(n + 1, 0);
  pre.resize(n);
  post.resize(n);
  forward_scale.resize(n);
  std::vector<int> parent(n, -1);
  std::vector<double> weight(n);
  for (int j = 0; j < n; ++j) {
    const int p0 = Lp[j], p1 = Lp[j] + Lnz[j];
    if (Li[p0] != j) throw Error("CHOLMOD: factor column without a leading diagonal");
    const double diagonal = Lx[p0];
    if (f->is_ll) {
      pre[j] = 1.0;
      post[j] = forward_scale[j] = 1.0 / diagonal;
    } else {
      pre[j] = 1.0 / diagonal;
      post[j] = forward_scale[j] = 1.0;
    }
    col_ptr[j + 1] = col_ptr[j] + (p1 - p0 - 1);
    for (int p = p0 + 1; p < p1; ++p) {
      if (parent[j] < 0 || Li[p] < parent[j]) parent[j] = Li[p];
    }
    weight[j] = 1.0 + (p1 - p0 - 1);
  }
  col_row.resize(col_ptr[n]);
  col_val.resize(col_ptr[n]);
  for (int j = 0; j < n; ++j) {
    int q = col_ptr[j];
    for (int p = Lp[j] + 1; p < Lp[j] + Lnz[j]; ++p, ++q) {
      col_row[q] = Li[p];
      col_val[q] = Lx[p];
    }
    // Sorted rows make the top rows (the column's highest ancestors) a suffix.
    std::vector<std::pair<int, double>> entries;
    for (int p = col_ptr[j]; p < q; ++p) entries.emplace_back(col_row[p], col_val[p]);
    if (!std::is_sorted(entries.begin(), entries.end())) {
      std::sort(entries.begin(), entries.end());
      for (size_t k = 0; k < entries.size(); ++k) {
        col_row[col_ptr[j] + k] = entries[k].first;
        col_val[col_ptr[j] + k] = entries[k].second;
      }
    }
  }
  work.resize(size_t(3) * n);
  Split(weight, parent);
}

// Chooses the split minimising the critical path (top + larger half): repeatedly moves the
// heaviest subtree root of the frontier into the top and packs the frontier's subtrees into two
// halves, largest first.
void TriangularSolver::Split(const std::vector<double>& weight, const std::vector<int>& parent) {
  std::vector<double> subtree(weight);
  std::vector<std::vector<int>> children(n);
  std::vector<int> roots;
  double total = 0;
  for (int j = 0; j < n; ++j) {
    total += weight[j];
    if (parent[j] >= 0) {
      subtree[parent[j]] += subtree[j];
      children[parent[j]].push_back(j);
    } else {
      roots.push_back(j);
    }
  }
  auto lighter = [&](int a, int b) { return subtree[a] < subtree[b]; };
  auto run = [&](int steps, std::vector<char>* in_top, std::vector<int>* frontier_out) {
    std::priority_queue<int, std::vector<int>, decltype(lighter)> frontier(lighter, roots);
    double top_weight = 0, best_cost = total;
    int best_step = 0;
    for (int step = 0; !frontier.empty() && (steps < 0 || step < steps); ++step) {
      if (steps < 0) {
        // Pack the current frontier, heaviest first, into the lighter half.
        std::vector<int> nodes;
        auto copy = frontier;
        while (!copy.empty()) {
          nodes.push_back(copy.top());
          copy.pop();
        }
        double half[2] = {0, 0};
        for (int v : nodes) half[half[0] <= half[1] ? 0 : 1] += subtree[v];
        const double cost = top_weight + std::max(half[0], half[1]);
        if (cost < best_cost) {
          best_cost = cost;
          best_step = step;
        }
        if (top_weight >= best_cost) break;
      }
      const int v = frontier.top();
      frontier.pop();
      top_weight += weight[v];
      if (in_top) (*in_top)[v] = 1;
      for (int c : children[v]) frontier.push(c);
    }
    if (frontier_out) {
      while (!frontier.empty()) {
        frontier_out->push_back(frontier.top());
        frontier.pop();
      }
    }
    return best_step;
  };
  const int best_step = run(-1, nullptr, nullptr);
  std::vector<char> in_top(n, 0);
  std::vector<int> frontier;
  run(best_step, &in_top, &frontier);
  std::vector<int> owner(n, -1);
  double bins[kParts] = {};
  for (int v : frontier) {  // heaviest first, into the lightest part
    const int b = static_cast<int>(std::min_element(bins, bins + kParts) - bins);
    bins[b] += subtree[v];
    owner[v] = b;
  }
  for (int j = n - 1; j >= 0; --j)
    if (!in_top[j] && owner[j] < 0 && parent[j] >= 0) owner[j] = owner[parent[j]];
  for (auto& p : part) p.clear();
  top.clear();
  double parallel = 0;
  for (int j = 0; j < n; ++j) {
    (owner[j] < 0 ? top : part[owner[j]]).push_back(j);
    if (owner[j] >= 0) parallel += weight[j];
  }
  parallel_fraction = total > 0 ? parallel / total : 0.0;
  top_position.assign(n, -1);
  for (size_t k = 0; k < top.size(); ++k) top_position[top[k]] = static_cast<int>(k);
  col_split.resize(n);
  for (int j = 0; j < n; ++j) {
    int p = col_ptr[j];
    while (p < col_ptr[j + 1] && top_position[col_row[p]] < 0) ++p;
    col_split[j] = p;
    for (int r = p; r < col_ptr[j + 1]; ++r)
      if (top_position[col_row[r]] < 0) throw Error("CHOLMOD: unexpected factor pattern");
  }
  for (auto& sums : top_sums) sums.assign(3 * top.size(), 0.0);
  for (int b = 0; b < kParts; ++b) part_groups[b] = Groups(part[b], parent);
  top_groups = Groups(top, parent);
}

std::vector<int> TriangularSolver::Groups(const std::vector<int>& cols,
                                          const std::vector<int>& parent) const {
  std::vector<int> groups;
  for (size_t k = 0; k < cols.size();) {
    const int c = cols[k];
    int g = 1;
    // Column j+1 continues the chain when it is j's parent and j has exactly one more row.
    while (g < 4 && k + g < cols.size() && cols[k + g] == c + g && parent[c + g - 1] == c + g &&
           col_ptr[c + g] - col_ptr[c + g - 1] == col_ptr[c + g + 1] - col_ptr[c + g] + 1)
      ++g;
    groups.push_back(c);
    groups.push_back(g);
    k += g;
  }
  return groups;
}

// A group is G consecutive columns c..c+G-1 of one chain (each the parent of the previous, with
// the same rows below the group): they share one pass over those rows.
template <int G>
void TriangularSolver::ForwardGroup(int c, double* top_sums) {
  double* w = work.data();
  double y[G][3];
  for (int k = 0; k < G; ++k) {
    const int j = c + k;
    const double scale = forward_scale[j];
    for (int d = 0; d < 3; ++d) y[k][d] = w[3 * j + d] *= scale;
    for (int m = k + 1; m < G; ++m) {
      const double v = col_val[col_ptr[j] + (m - k - 1)];
      for (int d = 0; d < 3; ++d) w[3 * (c + m) + d] -= v * y[k][d];
    }
  }
  const double* vals[G];
  for (int k = 0; k < G; ++k) vals[k] = col_val.data() + col_ptr[c + k] + (G - 1 - k);
  const int last = c + G - 1;
  const int* rows = col_row.data() + col_ptr[last];
  const int count = col_ptr[last + 1] - col_ptr[last];
  const int split = top_sums ? col_split[last] - col_ptr[last] : count;
  for (int r = 0; r < split; ++r) {
    double* x = w + 3 * size_t(rows[r]);
    double s0 = 0, s1 = 0, s2 = 0;
    for (int k = 0; k < G; ++k) {
      s0 += vals[k][r] * y[k][0];
      s1 += vals[k][r] * y[k][1];
      s2 += vals[k][r] * y[k][2];
    }
    x[0] -= s0;
    x[1] -= s1;
    x[2] -= s2;
  }
  for (int r = split; r < count; ++r) {
    double* x = top_sums + 3 * size_t(top_position[rows[r]]);
    for (int k = 0; k < G; ++k) {
      x[0] += vals[k][r] * y[k][0];
      x[1] += vals[k][r] * y[k][1];
      x[2] += vals[k][r] * y[k][2];
    }
  }
}

template <int G>
void TriangularSolver::BackwardGroup(int c) {
  double* w = work.data();
  const double* vals[G];
  for (int k = 0; k < G; ++k) vals[k] = col_val.data() + col_ptr[c + k] + (G - 1 - k);
  const int last = c + G - 1;
  const int* rows = col_row.data() + col_ptr[last];
  const int count = col_ptr[last + 1] - col_ptr[last];
  double s[G][3] = {};
  for (int r = 0; r < count; ++r) {
    const double* x = w + 3 * size_t(rows[r]);
    for (int k = 0; k < G; ++k) {
      s[k][0] += vals[k][r] * x[0];
      s[k][1] += vals[k][r] * x[1];
      s[k][2] += vals[k][r] * x[2];
    }
  }
  for (int k = G - 1; k >= 0; --k) {
    const int j = c + k;
    for (int m = k + 1; m < G; ++m) {
      const double v = col_val[col_ptr[j] + (m - k - 1)];
      for (int d = 0; d < 3; ++d) s[k][d] += v * w[3 * (c + m) + d];
    }
    for (int d = 0; d < 3; ++d) w[3 * j + d] = (w[3 * j + d] * pre[j] - s[k][d]) * post[j];
  }
}

void TriangularSolver::Forward(const std::vector<int>& groups, double* top_sums) {
  for (size_t g = 0; g < groups.size(); g += 2) {
    switch (groups[g + 1]) {
      case 1: ForwardGroup<1>(groups[g], top_sums); break;
      case 2: ForwardGroup<2>(groups[g], top_sums); break;
      case 3: ForwardGroup<3>(groups[g], top_sums); break;
      default: ForwardGroup<4>(groups[g], top_sums); break;
    }
  }
}

void TriangularSolver::Backward(const std::vector<int>& groups) {
  for (size_t g = groups.size(); g >= 2; g -= 2) {
    switch (groups[g - 1]) {
      case 1: BackwardGroup<1>(groups[g - 2]); break;
      case 2: BackwardGroup<2>(groups[g - 2]); break;
      case 3: BackwardGroup<3>(groups[g - 2]); break;
      default: BackwardGroup<4>(groups[g - 2]); break;
    }
  }
}

// A view of Eigen's compressed-column storage; stype = 1 reads the upper triangle.
cholmod_sparse View(Eigen::SparseMatrix<double>& A) {
  cholmod_sparse view{};
  view.nrow = A.rows();
  view.ncol = A.cols();
  view.nzmax = A.nonZeros();
  view.p = A.outerIndexPtr();
  view.i = A.innerIndexPtr();
  view.x = A.valuePtr();
  view.stype = 1;
  view.itype = CHOLMOD_INT;
  view.xtype = CHOLMOD_REAL;
  view.dtype = CHOLMOD_DOUBLE;
  view.sorted = 1;
  view.packed = 1;
  return view;
}

}  // namespace

struct CholmodFactor::Impl {
  cholmod_common common;
  TriangularSolver triangular;  // empty for a supernodal factor
  cholmod_factor* factor = nullptr;
  // Reused by cholmod_solve2 between calls.
  cholmod_dense* x = nullptr;
  cholmod_dense* y = nullptr;
  cholmod_dense* e = nullptr;
  // The analysed pattern (Refactor checks against it).
  std::vector<int> outer, inner;

  Impl() {
    cholmod_start(&common);
    // Simplicial LDL^T: with Debian's reference BLAS, supernodal back-substitution with 3
    // right-hand sides measured 2-3x slower on 30k-40k-vertex Laplacians (deform_bench).
    // Default ordering (AMD, METIS tried when AMD fills badly); forcing METIS saved 13% of the
    // factor but not measurably time.
    common.supernodal = CHOLMOD_SIMPLICIAL;
    common.print = 0;
    common.error_handler = nullptr;
  }
  // The numeric factorisation into `factor`; on failure everything is released, so that no
  // solve uses the previous matrix's factor.
  void Factorize(cholmod_sparse& view) {
    triangular = TriangularSolver();  // rebuilt by the first 3-column solve
    cholmod_factorize(&view, factor, &common);
    const char* error = nullptr;
    if (common.status == CHOLMOD_NOT_POSDEF || factor->minor < factor->n)
      error = "CHOLMOD: matrix is not positive definite";
    else if (common.status != CHOLMOD_OK)
      error = "CHOLMOD: factorisation failed";
    if (error) {
      Release();
      outer.clear();
      inner.clear();
      throw Error(error);
    }
  }
  // The triangular copy, built on first use (single-column solves never need it).
  TriangularSolver& Triangular() {
    if (triangular.n == 0 && factor && !factor->is_super) {
      try {
        triangular.Build(factor);
      } catch (...) {
        triangular = TriangularSolver();
        throw;
      }
    }
    return triangular;
  }
  ~Impl() {
    Release();
    cholmod_finish(&common);
  }
  void Release() {
    if (factor) cholmod_free_factor(&factor, &common);
    if (x) cholmod_free_dense(&x, &common);
    if (y) cholmod_free_dense(&y, &common);
    if (e) cholmod_free_dense(&e, &common);
  }
};

CholmodFactor::CholmodFactor() : impl_(std::make_unique<Impl>()) {}
CholmodFactor::~CholmodFactor() = default;
CholmodFactor::CholmodFactor(CholmodFactor&&) noexcept = default;
CholmodFactor& CholmodFactor::operator=(CholmodFactor&&) noexcept = default;

void CholmodFactor::Compute(const Eigen::SparseMatrix<double>& A_in) {
  if (A_in.rows() != A_in.cols()) ThrowInvalid("CholmodFactor: matrix is not square");
  Eigen::SparseMatrix<double> A = A_in;
  A.makeCompressed();
  impl_->Release();
  rows_ = 0;
  cholmod_sparse view = View(A);
  impl_->factor = cholmod_analyze(&view, &impl_->common);
  if (!impl_->factor) throw Error("CHOLMOD: analysis failed");
  impl_->outer.assign(A.outerIndexPtr(), A.outerIndexPtr() + A.outerSize() + 1);
  impl_->inner.assign(A.innerIndexPtr(), A.innerIndexPtr() + A.nonZeros());
  impl_->Factorize(view);
  rows_ = static_cast<int>(A.rows());
}

void CholmodFactor::Refactor(const Eigen::SparseMatrix<double>& A_in) {
  if (!impl_->factor) return Compute(A_in);
  Eigen::SparseMatrix<double> A = A_in;
  A.makeCompressed();
  if (A.rows() != rows_ || A.cols() != rows_ ||
      !std::equal(impl_->outer.begin(), impl_->outer.end(), A.outerIndexPtr()) ||
      static_cast<size_t>(A.nonZeros()) != impl_->inner.size() ||
      !std::equal(impl_->inner.begin(), impl_->inner.end(), A.innerIndexPtr()))
    ThrowInvalid("CholmodFactor::Refactor: the matrix's pattern is not the analysed one");
  cholmod_sparse view = View(A);
  try {
    impl_->Factorize(view);
  } catch (...) {
    rows_ = 0;
    throw;
  }
}

double CholmodFactor::parallel_fraction() const { return impl_->Triangular().parallel_fraction; }

void CholmodFactor::Solve(const Eigen::MatrixXd& B, Eigen::MatrixXd* X, ThreadPair* threads) {
  if (!impl_->factor) throw Error("CholmodFactor::Solve before Compute");
  if (B.rows() != rows_) ThrowInvalid("CholmodFactor::Solve: B has ", B.rows(), " rows, not ", rows_);
  if (B.cols() == 3 && rows_ > 0 && impl_->Triangular().n == rows_) {
    TriangularSolver& t = impl_->triangular;
    double* w = t.work.data();
    for (int k = 0; k < rows_; ++k)
      for (int c = 0; c < 3; ++c) w[3 * k + c] = B(t.perm[k], c);
    if (threads && t.parallel_fraction > 0.2) {
      constexpr int kParts = TriangularSolver::kParts;
      threads->Run(kParts, [&](int b) {
        std::fill(t.top_sums[b].begin(), t.top_sums[b].end(), 0.0);
        t.Forward(t.part_groups[b], t.top_sums[b].data());
      });
      for (size_t k = 0; k < t.top.size(); ++k)
        for (int c = 0; c < 3; ++c) {
          double sum = 0;
          for (int b = 0; b < kParts; ++b) sum += t.top_sums[b][3 * k + c];
          w[3 * size_t(t.top[k]) + c] -= sum;
        }
      t.Forward(t.top_groups, nullptr);
      t.Backward(t.top_groups);
      threads->Run(kParts, [&](int b) { t.Backward(t.part_groups[b]); });
    } else {
      // One thread: the same three sets in a dependency-respecting order.
      for (const auto& groups : t.part_groups) t.Forward(groups, nullptr);
      t.Forward(t.top_groups, nullptr);
      t.Backward(t.top_groups);
      for (const auto& groups : t.part_groups) t.Backward(groups);
    }
    X->resize(B.rows(), 3);
    for (int k = 0; k < rows_; ++k)
      for (int c = 0; c < 3; ++c) (*X)(t.perm[k], c) = w[3 * k + c];
    return;
  }
  cholmod_dense b{};
  b.nrow = B.rows();
  b.ncol = B.cols();
  b.nzmax = B.size();
  b.d = B.rows();
  b.x = const_cast<double*>(B.data());
  b.xtype = CHOLMOD_REAL;
  b.dtype = CHOLMOD_DOUBLE;
  if (!cholmod_solve2(CHOLMOD_A, impl_->factor, &b, nullptr, &impl_->x, nullptr, &impl_->y,
                      &impl_->e, &impl_->common))
    throw Error("CHOLMOD: solve failed");
  X->resize(B.rows(), B.cols());
  std::memcpy(X->data(), impl_->x->x, sizeof(double) * B.size());
}

double CholmodFactor::factor_nonzeros() const {
  if (!impl_->factor) return 0;
  cholmod_factor* f = impl_->factor;
  if (f->is_super) {
    // Supernodal: sum over supernodes of (rows x columns).
    double count = 0;
    const int* super = static_cast<const int*>(f->super);
    const int* pi = static_cast<const int*>(f->pi);
    for (size_t s = 0; s < f->nsuper; ++s)
      count += double(pi[s + 1] - pi[s]) * double(super[s + 1] - super[s]);
    return count;
  }
  return static_cast<double>(f->nzmax);
}

}  // namespace meshcap

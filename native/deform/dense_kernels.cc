#include "deform/dense_kernels.h"

#include <immintrin.h>

namespace meshcap {

namespace {

void Product4Portable(const float* panels, int h, const float* Q, int64_t begin, int64_t end,
                      float* out, int64_t ld) {
  for (int64_t i0 = begin; i0 < end; i0 += kPanelRows) {
    const float* panel = panels + (i0 / kPanelRows) * kPanelRows * h;
    float acc[4][kPanelRows] = {};
    for (int j = 0; j < h; ++j) {
      const float* col = panel + j * kPanelRows;
      for (int c = 0; c < 4; ++c)
        for (int r = 0; r < kPanelRows; ++r) acc[c][r] += col[r] * Q[4 * j + c];
    }
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < kPanelRows; ++r) out[c * ld + i0 + r] = acc[c][r];
  }
}

__attribute__((target("avx2,fma"))) void Product4Avx2(const float* panels, int h, const float* Q,
                                                      int64_t begin, int64_t end, float* out,
                                                      int64_t ld) {
  for (int64_t i = begin; i < end; i += kPanelRows) {
    // 8 accumulators (2 vectors of 8 rows x 4 outputs), one load per 4 FMAs.
    __m256 a0 = _mm256_setzero_ps(), a1 = a0, a2 = a0, a3 = a0;
    __m256 b0 = a0, b1 = a0, b2 = a0, b3 = a0;
    const float* col = panels + (i / kPanelRows) * kPanelRows * h;
    for (int j = 0; j < h; ++j, col += kPanelRows) {
      const __m256 m0 = _mm256_loadu_ps(col), m1 = _mm256_loadu_ps(col + 8);
      const __m256 q0 = _mm256_broadcast_ss(Q + 4 * j), q1 = _mm256_broadcast_ss(Q + 4 * j + 1),
                   q2 = _mm256_broadcast_ss(Q + 4 * j + 2), q3 = _mm256_broadcast_ss(Q + 4 * j + 3);
      a0 = _mm256_fmadd_ps(m0, q0, a0);
      a1 = _mm256_fmadd_ps(m0, q1, a1);
      a2 = _mm256_fmadd_ps(m0, q2, a2);
      a3 = _mm256_fmadd_ps(m0, q3, a3);
      b0 = _mm256_fmadd_ps(m1, q0, b0);
      b1 = _mm256_fmadd_ps(m1, q1, b1);
      b2 = _mm256_fmadd_ps(m1, q2, b2);
      b3 = _mm256_fmadd_ps(m1, q3, b3);
    }
    _mm256_storeu_ps(out + i, a0);
    _mm256_storeu_ps(out + i + 8, b0);
    _mm256_storeu_ps(out + ld + i, a1);
    _mm256_storeu_ps(out + ld + i + 8, b1);
    _mm256_storeu_ps(out + 2 * ld + i, a2);
    _mm256_storeu_ps(out + 2 * ld + i + 8, b2);
    _mm256_storeu_ps(out + 3 * ld + i, a3);
    _mm256_storeu_ps(out + 3 * ld + i + 8, b3);
  }
  // Clean upper halves before returning to SSE code (CHOLMOD, Eigen): with a dirty state every
  // later SSE instruction waits on them (measured: the back-substitution ran 2.5x slower).
  _mm256_zeroupper();
}

bool HasAvx2() {
  static const bool has = [] {
    __builtin_cpu_init();  // may run before libgcc's own initialiser
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  }();
  return has;
}

}  // namespace

std::vector<float> PackPanels(const Eigen::MatrixXd& M) {
  const int64_t n = M.rows(), h = M.cols();
  std::vector<float> panels(PanelRows(n) * h, 0.0f);
  for (int64_t i = 0; i < n; ++i)
    for (int64_t j = 0; j < h; ++j)
      panels[(i / kPanelRows) * kPanelRows * h + j * kPanelRows + i % kPanelRows] =
          static_cast<float>(M(i, j));
  return panels;
}

void Product4(const float* panels, int h, const float* Q, int64_t begin, int64_t end, float* out,
              int64_t ld) {
  if (HasAvx2()) Product4Avx2(panels, h, Q, begin, end, out, ld);
  else Product4Portable(panels, h, Q, begin, end, out, ld);
}

bool Product4UsesAvx2() { return HasAvx2(); }

}  // namespace meshcap

// Brox et al. (ECCV 2004) variational flow: coarse-to-fine warping, nested fixed-point
// iterations, red-black SOR. Layout: every per-pixel quantity is its own float plane with a
// one-pixel zero border (Plane), so the stencils run over contiguous rows without bounds checks
// and the compiler can vectorise them. Rows are split over the OpenCV worker threads.
//
// Linearised energy at one warp (du, dv = increment on top of the current flow u, v):
//   E = sum_p Psi(r_d(p)^2) + gamma Psi(r_g(p)^2) + sum_edges w_e Psi(|grad(u+du, v+dv)|^2)
// with the residuals written as quadratic forms of (du, dv, 1) in motion tensors J (grey value)
// and G (gradient), summed (averaged) over the colour channels. Psi'(s^2) = 1/sqrt(s^2+eps^2)
// (the common factor 1/2 cancels).
#include "flow/brox.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <atomic>
#include <exception>
#include <thread>
#include <functional>
#include <opencv2/imgproc.hpp>
#include <unordered_map>
#include <vector>

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#endif

#include "util/error.h"

namespace meshcap::flow_internal {

namespace {

// Float buffers kept between calls on one thread. Flow runs for every frame pair; allocating
// fresh images each call made the kernel fault in new pages for a third of the run time.
// Buffers grow to the largest image seen and are not shrunk.
class Workspace {
 public:
  std::vector<float>& Buffer(int key) { return buffers_[key]; }
  // An h x w CV_32F header on buffer `key` (contents undefined).
  cv::Mat Image(int key, int h, int w) {
    std::vector<float>& buffer = buffers_[key];
    const size_t n = static_cast<size_t>(h) * w;
    if (buffer.size() < n) buffer.resize(n);
    return cv::Mat(h, w, CV_32F, buffer.data());
  }

 private:
  std::unordered_map<int, std::vector<float>> buffers_;
};

Workspace& ThreadWorkspace() {
  thread_local Workspace workspace;
  return workspace;
}

// Workspace keys.
enum Key : int {
  kPlanes = 0,      // + index of the solver's planes (< 64)
  kScratch = 64,    // + 4 * role + channel (BuildTensors)
  kFlowPrev = 256,  // + 0 (u), 1 (v): the previous level's flow
  kLevels = 1024,   // + 64 * level + 4 * role + channel (pyramid images)
};

// A float plane with a (at least) one-pixel zero border, on a workspace buffer. Rows start on
// 64-byte boundaries: the SOR kernels' full-width loads then do not straddle cache lines.
class Plane {
 public:
  void Bind(std::vector<float>* storage) { data_ = storage; }
  void Reset(int width, int height) {
    width_ = width;
    height_ = height;
    // kPad floats before each row (its left border is the last), the right border after it.
    stride_ = (width + kPad + 1 + kAlign - 1) / kAlign * kAlign;
    const size_t n = static_cast<size_t>(height + 2) * stride_ + kAlign;
    if (data_->size() < n) data_->resize(n);
    const uintptr_t address = reinterpret_cast<uintptr_t>(data_->data());
    offset_ = ((address + 4 * kAlign - 1) / (4 * kAlign) * (4 * kAlign) - address) / 4;
    ZeroBorder();
  }
  // Every kernel writes the whole interior before reading it; only the border must be zero.
  void ZeroBorder() {
    std::fill_n(row(-1) - 1, width_ + 2, 0.0f);
    std::fill_n(row(height_) - 1, width_ + 2, 0.0f);
    for (int y = 0; y < height_; ++y) {
      row(y)[-1] = 0.0f;
      row(y)[width_] = 0.0f;
    }
  }
  void Zero() {
    for (int y = -1; y <= height_; ++y) std::fill_n(row(y) - 1, width_ + 2, 0.0f);
  }
  float* row(int y) {
    return data_->data() + offset_ + static_cast<size_t>(y + 1) * stride_ + kPad;
  }
  const float* row(int y) const {
    return data_->data() + offset_ + static_cast<size_t>(y + 1) * stride_ + kPad;
  }
  // Rows [first, first + rows) as a plane of their own (shares the data; read only: its
  // border rows are the neighbouring rows, so only kernels that weigh them by 0 may read them).
  Plane View(int first, int rows) const {
    Plane view = *this;
    view.offset_ += static_cast<size_t>(first) * stride_;
    view.height_ = rows;
    return view;
  }
  // Header on the interior (shares the data).
  cv::Mat mat() { return cv::Mat(height_, width_, CV_32F, row(0), stride_ * sizeof(float)); }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  static constexpr int kAlign = 16, kPad = 16;  // floats
  int width_ = 0, height_ = 0, stride_ = 0;
  size_t offset_ = 0;  // of row -1's start, in floats
  std::vector<float>* data_ = nullptr;
};

// Runs body(y0, y1) over row blocks on the OpenCV threads; small images stay on this thread,
// where the thread hand-off would cost more than the work.
// True on a thread that solves one row band of a split level (SolveSplit): it has the band to
// itself, so its passes run serially.
thread_local bool t_serial_rows = false;

// True when ForRows runs its body once over all rows on this thread.
inline bool SerialRows(int height, int width) {
  return t_serial_rows || cv::getNumThreads() <= 1 || static_cast<long>(width) * height < 12000;
}

template <typename Body>
void ForRows(int height, int width, const Body& body) {
  const int threads = std::max(1, cv::getNumThreads());
  if (SerialRows(height, width)) {
    body(0, height);
    return;
  }
  cv::parallel_for_(
      cv::Range(0, height), [&](const cv::Range& range) { body(range.start, range.end); }, threads);
}

// Keys' cubic convolution weights (a = -0.5) of the samples at -1, 0, 1, 2 for an offset t in
// [0, 1].
inline void CubicWeights(float t, float* w) {
  const float t2 = t * t, t3 = t2 * t;
  w[0] = -0.5f * t3 + t2 - 0.5f * t;
  w[1] = 1.5f * t3 - 2.5f * t2 + 1.0f;
  w[2] = -1.5f * t3 + 2.0f * t2 + 0.5f * t;
  w[3] = 0.5f * t3 - 0.5f * t2;
}

// ---- Row kernels: contiguous float rows, no bounds checks (the planes have a zero border),
// compiled for x86-64-v3 (AVX2, FMA) and baseline x86-64, picked at load time by ISA level
// ("arch=haswell" would be picked only on that exact CPU model).
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
#define MESHCAP_ROW_KERNEL __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define MESHCAP_ROW_KERNEL
#endif

// 1/sqrt(x) for x > 0 to float precision (bit-level guess + two Newton steps): unlike std::sqrt
// under the default math-errno it vectorises.
inline float InvSqrt(float x) {
  float y = std::bit_cast<float>(0x5f375a86 - (std::bit_cast<int32_t>(x) >> 1));
  y = y * (1.5f - 0.5f * x * y * y);
  y = y * (1.5f - 0.5f * x * y * y);
  return y;
}

// 5-point central differences (1, -8, 0, 8, -1) / 12 along x of row c and along y from rows
// m2, m1, (c), p1, p2; borders replicate. dx or dy may be null.
MESHCAP_ROW_KERNEL void DiffRow(int w, const float* __restrict m2, const float* __restrict m1,
                                const float* __restrict c, const float* __restrict p1,
                                const float* __restrict p2, float* __restrict dx,
                                float* __restrict dy) {
  constexpr float k1 = 8.0f / 12, k2 = 1.0f / 12;
  if (dy) {
    for (int x = 0; x < w; ++x) dy[x] = k1 * (p1[x] - m1[x]) - k2 * (p2[x] - m2[x]);
  }
  if (!dx) return;
  auto at = [&](int x) { return c[std::clamp(x, 0, w - 1)]; };
  const int lo = std::min(2, w), hi = std::max(lo, w - 2);
  for (int x = 0; x < lo; ++x) dx[x] = k1 * (at(x + 1) - at(x - 1)) - k2 * (at(x + 2) - at(x - 2));
  for (int x = lo; x < hi; ++x) dx[x] = k1 * (c[x + 1] - c[x - 1]) - k2 * (c[x + 2] - c[x - 2]);
  for (int x = hi; x < w; ++x) dx[x] = k1 * (at(x + 1) - at(x - 1)) - k2 * (at(x + 2) - at(x - 2));
}

// Derivatives of a CV_32F image into dx, dy (either may be null; allocated if needed).
void Derivatives(const cv::Mat& image, cv::Mat* dx, cv::Mat* dy) {
  const int w = image.cols, h = image.rows;
  if (dx) dx->create(h, w, CV_32F);
  if (dy) dy->create(h, w, CV_32F);
  ForRows(h, w, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      auto row = [&](int r) { return image.ptr<float>(std::clamp(r, 0, h - 1)); };
      DiffRow(w, row(y - 2), row(y - 1), row(y), row(y + 1), row(y + 2),
              dx ? dx->ptr<float>(y) : nullptr, dy ? dy->ptr<float>(y) : nullptr);
    }
  });
}

constexpr int kMaxChannels = 3;

// One row of the bicubic warp of the planes (c channels, row step `step` floats) to
// (x + u, y + v), clamped to the image; weight = inv_c inside the image, 0 outside.
MESHCAP_ROW_KERNEL void WarpRow(int w, int h, int y, int c, float inv_c, const float* __restrict u,
                                const float* __restrict v, const float* const* planes, size_t step,
                                float* __restrict weight, float* const* out, int x0, int x1) {
  const float max_x = float(w - 1), max_y = float(h - 1);
  const int top_x = std::max(w - 2, 0), top_y = std::max(h - 2, 0);
  for (int x = x0; x < x1; ++x) {
    const float px = x + u[x], py = y + v[x];
    weight[x] = px >= 0 && px <= max_x && py >= 0 && py <= max_y ? inv_c : 0.0f;
    const float cx = std::clamp(px, 0.0f, max_x), cy = std::clamp(py, 0.0f, max_y);
    const int ix = std::min(int(cx), top_x), iy = std::min(int(cy), top_y);
    float wx[4], wy[4];
    CubicWeights(cx - ix, wx);
    CubicWeights(cy - iy, wy);
    if (ix >= 1 && iy >= 1 && ix + 2 < w && iy + 2 < h) {
      // All 16 taps inside: no clamping.
      const size_t offset = (iy - 1) * step + (ix - 1);
      for (int ch = 0; ch < c; ++ch) {
        const float* p = planes[ch] + offset;
        float sum = 0.0f;
        for (int r = 0; r < 4; ++r, p += step) {
          sum += wy[r] * (wx[0] * p[0] + wx[1] * p[1] + wx[2] * p[2] + wx[3] * p[3]);
        }
        out[ch][x] = sum;
      }
      continue;
    }
    int cols[4];
    size_t rows[4];
    for (int k = 0; k < 4; ++k) {
      cols[k] = std::clamp(ix + k - 1, 0, w - 1);
      rows[k] = std::clamp(iy + k - 1, 0, h - 1) * step;
    }
    for (int ch = 0; ch < c; ++ch) {
      float sum = 0.0f;
      for (int r = 0; r < 4; ++r) {
        const float* p = planes[ch] + rows[r];
        sum += wy[r] * (wx[0] * p[cols[0]] + wx[1] * p[cols[1]] + wx[2] * p[cols[2]] +
                        wx[3] * p[cols[3]]);
      }
      out[ch][x] = sum;
    }
  }
}

// Red-black SOR on one row from column `begin`: the pixels x >= begin with x % 2 == first are
// updated; their four neighbours all have the other colour, which this half-sweep leaves
// untouched. (begin > 0: the tail of a vector kernel's row.)
MESHCAP_ROW_KERNEL void SorRowFrom(int begin, int w, int first, float omega,
                                   const float* __restrict wx, const float* __restrict wy,
                                   const float* __restrict wyu, const float* __restrict r1,
                                   const float* __restrict r2, const float* __restrict a12,
                                   const float* __restrict i1, const float* __restrict i2,
                                   float* __restrict du, const float* __restrict duu,
                                   const float* __restrict dud, float* __restrict dv,
                                   const float* __restrict dvu, const float* __restrict dvd) {
  for (int x = begin + ((begin + first) & 1); x < w; x += 2) {
    const float wl = wx[x - 1], wr = wx[x], wup = wyu[x], wdn = wy[x];
    const float nu = r1[x] + wl * du[x - 1] + wr * du[x + 1] + wup * duu[x] + wdn * dud[x];
    const float nv = r2[x] + wl * dv[x - 1] + wr * dv[x + 1] + wup * dvu[x] + wdn * dvd[x];
    const float du_old = du[x], dv_old = dv[x];
    const float du_new = du_old + omega * (i1[x] * (nu - a12[x] * dv_old) - du_old);
    du[x] = du_new;
    dv[x] = dv_old + omega * (i2[x] * (nv - a12[x] * du_new) - dv_old);
  }
}

void SorRow(int w, int first, float omega, const float* wx, const float* wy, const float* wyu,
            const float* r1, const float* r2, const float* a12, const float* i1, const float* i2,
            float* du, const float* duu, const float* dud, float* dv, const float* dvu,
            const float* dvd) {
  SorRowFrom(0, w, first, omega, wx, wy, wyu, r1, r2, a12, i1, i2, du, duu, dud, dv, dvu, dvd);
}

#if defined(__GNUC__) && defined(__x86_64__)
#define MESHCAP_HAVE_AVX2_WARP 1
// Cubic weights of CubicWeights for 8 offsets at once.
__attribute__((target("avx2,fma"))) inline void CubicWeights8(__m256 t, __m256* k) {
  const __m256 t2 = _mm256_mul_ps(t, t), t3 = _mm256_mul_ps(t2, t);
  const __m256 half = _mm256_set1_ps(0.5f);
  k[0] = _mm256_sub_ps(_mm256_fmadd_ps(_mm256_set1_ps(-0.5f), t3, t2), _mm256_mul_ps(half, t));
  k[1] = _mm256_fmadd_ps(_mm256_set1_ps(1.5f), t3,
                         _mm256_fmadd_ps(_mm256_set1_ps(-2.5f), t2, _mm256_set1_ps(1.0f)));
  k[2] = _mm256_fmadd_ps(_mm256_set1_ps(-1.5f), t3,
                         _mm256_fmadd_ps(_mm256_set1_ps(2.0f), t2, _mm256_mul_ps(half, t)));
  k[3] = _mm256_mul_ps(half, _mm256_sub_ps(t3, t2));
}

// WarpRow for one channel, 8 pixels at a time with gathers where all 16 taps of the 8 are
// inside the image (the scalar WarpRow does the rest). Same arithmetic as the scalar path up
// to rounding.
__attribute__((target("avx2,fma"))) void WarpRowGrey8(int w, int h, int y, float inv_c,
                                                      const float* __restrict u,
                                                      const float* __restrict v,
                                                      const float* plane, size_t step,
                                                      float* __restrict weight,
                                                      float* __restrict out) {
  const __m256 max_x = _mm256_set1_ps(float(w - 1)), max_y = _mm256_set1_ps(float(h - 1));
  const __m256 zero = _mm256_setzero_ps(), in_weight = _mm256_set1_ps(inv_c);
  const __m256i one = _mm256_set1_epi32(1), lim_x = _mm256_set1_epi32(w - 3),
                lim_y = _mm256_set1_epi32(h - 3), istep = _mm256_set1_epi32(int(step));
  const __m256 lane = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7), fy0 = _mm256_set1_ps(float(y));
  const float* const row_p = plane;
  float* const out_row = out;
  int x = 0;
  for (; x + 8 <= w; x += 8) {
    const __m256 px = _mm256_add_ps(_mm256_add_ps(_mm256_set1_ps(float(x)), lane),
                                    _mm256_loadu_ps(u + x));
    const __m256 py = _mm256_add_ps(fy0, _mm256_loadu_ps(v + x));
    const __m256 inside =
        _mm256_and_ps(_mm256_and_ps(_mm256_cmp_ps(px, zero, _CMP_GE_OQ),
                                    _mm256_cmp_ps(px, max_x, _CMP_LE_OQ)),
                      _mm256_and_ps(_mm256_cmp_ps(py, zero, _CMP_GE_OQ),
                                    _mm256_cmp_ps(py, max_y, _CMP_LE_OQ)));
    const __m256 cx = _mm256_min_ps(_mm256_max_ps(px, zero), max_x);
    const __m256 cy = _mm256_min_ps(_mm256_max_ps(py, zero), max_y);
    const __m256i ix = _mm256_cvttps_epi32(cx), iy = _mm256_cvttps_epi32(cy);
    // Interior: 1 <= ix <= w - 3 and 1 <= iy <= h - 3 (then ix <= w - 2 needs no clamp).
    const __m256i bad = _mm256_or_si256(
        _mm256_or_si256(_mm256_cmpgt_epi32(one, ix), _mm256_cmpgt_epi32(ix, lim_x)),
        _mm256_or_si256(_mm256_cmpgt_epi32(one, iy), _mm256_cmpgt_epi32(iy, lim_y)));
    if (!_mm256_testz_si256(bad, bad)) {
      WarpRow(w, h, y, 1, inv_c, u, v, &row_p, step, weight, &out_row, x, x + 8);
      continue;
    }
    _mm256_storeu_ps(weight + x, _mm256_and_ps(inside, in_weight));
    __m256 kx[4], ky[4];
    CubicWeights8(_mm256_sub_ps(cx, _mm256_cvtepi32_ps(ix)), kx);
    CubicWeights8(_mm256_sub_ps(cy, _mm256_cvtepi32_ps(iy)), ky);
    const __m256i base = _mm256_add_epi32(_mm256_mullo_epi32(_mm256_sub_epi32(iy, one), istep),
                                    _mm256_sub_epi32(ix, one));
    // The 4 taps of a row are contiguous: one 4-float load per pixel and row, transposed to
    // one vector per tap (gathers of single floats cost several times more).
    alignas(32) int32_t offsets[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(offsets), base);
    __m256 sum = zero;
    for (int r = 0; r < 4; ++r) {
      const float* p = plane + static_cast<size_t>(r) * step;
      const __m256 t0 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p + offsets[0])),
                                             _mm_loadu_ps(p + offsets[4]), 1);
      const __m256 t1 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p + offsets[1])),
                                             _mm_loadu_ps(p + offsets[5]), 1);
      const __m256 t2 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p + offsets[2])),
                                             _mm_loadu_ps(p + offsets[6]), 1);
      const __m256 t3 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p + offsets[3])),
                                             _mm_loadu_ps(p + offsets[7]), 1);
      const __m256 u0 = _mm256_unpacklo_ps(t0, t1), u1 = _mm256_unpackhi_ps(t0, t1);
      const __m256 u2 = _mm256_unpacklo_ps(t2, t3), u3 = _mm256_unpackhi_ps(t2, t3);
      __m256 row = _mm256_mul_ps(kx[0], _mm256_shuffle_ps(u0, u2, _MM_SHUFFLE(1, 0, 1, 0)));
      row = _mm256_fmadd_ps(kx[1], _mm256_shuffle_ps(u0, u2, _MM_SHUFFLE(3, 2, 3, 2)), row);
      row = _mm256_fmadd_ps(kx[2], _mm256_shuffle_ps(u1, u3, _MM_SHUFFLE(1, 0, 1, 0)), row);
      row = _mm256_fmadd_ps(kx[3], _mm256_shuffle_ps(u1, u3, _MM_SHUFFLE(3, 2, 3, 2)), row);
      sum = _mm256_fmadd_ps(ky[r], row, sum);
    }
    _mm256_storeu_ps(out + x, sum);
  }
  if (x < w) WarpRow(w, h, y, 1, inv_c, u, v, &row_p, step, weight, &out_row, x, w);
}

// SorRow8 with 16 lanes (AVX-512F; masked stores, so no blends).
__attribute__((target("avx512f"))) void SorRow16(
    int w, int first, float omega, const float* __restrict wx, const float* __restrict wy,
    const float* __restrict wyu, const float* __restrict r1, const float* __restrict r2,
    const float* __restrict a12, const float* __restrict i1, const float* __restrict i2,
    float* du, const float* __restrict duu, const float* __restrict dud, float* dv,
    const float* __restrict dvu, const float* __restrict dvd) {
  const __m512 om = _mm512_set1_ps(omega);
  const __mmask16 update = first == 0 ? 0x5555 : 0xAAAA;
  const __m512i shift =
      _mm512_setr_epi32(15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30);
  __m512 du_prev = _mm512_set1_ps(du[-1]), dv_prev = _mm512_set1_ps(dv[-1]);
  int x = 0;
  for (; x + 16 <= w; x += 16) {
    const __m512 du_old = _mm512_loadu_ps(du + x), dv_old = _mm512_loadu_ps(dv + x);
    const __m512 wl = _mm512_loadu_ps(wx + x - 1), wr = _mm512_loadu_ps(wx + x);
    const __m512 wup = _mm512_loadu_ps(wyu + x), wdn = _mm512_loadu_ps(wy + x);
    // [prev[15], cur[0..14]], as ShiftInLeft.
    const __m512 du_left = _mm512_permutex2var_ps(du_prev, shift, du_old);
    const __m512 dv_left = _mm512_permutex2var_ps(dv_prev, shift, dv_old);
    __m512 nu = _mm512_fmadd_ps(wl, du_left, _mm512_loadu_ps(r1 + x));
    nu = _mm512_fmadd_ps(wr, _mm512_loadu_ps(du + x + 1), nu);
    nu = _mm512_fmadd_ps(wup, _mm512_loadu_ps(duu + x), nu);
    nu = _mm512_fmadd_ps(wdn, _mm512_loadu_ps(dud + x), nu);
    __m512 nv = _mm512_fmadd_ps(wl, dv_left, _mm512_loadu_ps(r2 + x));
    nv = _mm512_fmadd_ps(wr, _mm512_loadu_ps(dv + x + 1), nv);
    nv = _mm512_fmadd_ps(wup, _mm512_loadu_ps(dvu + x), nv);
    nv = _mm512_fmadd_ps(wdn, _mm512_loadu_ps(dvd + x), nv);
    const __m512 c = _mm512_loadu_ps(a12 + x);
    const __m512 du_new = _mm512_fmadd_ps(
        om, _mm512_fmsub_ps(_mm512_loadu_ps(i1 + x), _mm512_fnmadd_ps(c, dv_old, nu), du_old),
        du_old);
    const __m512 du_out = _mm512_mask_blend_ps(update, du_old, du_new);
    const __m512 dv_new = _mm512_fmadd_ps(
        om, _mm512_fmsub_ps(_mm512_loadu_ps(i2 + x), _mm512_fnmadd_ps(c, du_out, nv), dv_old),
        dv_old);
    _mm512_mask_storeu_ps(du + x, update, du_new);
    _mm512_mask_storeu_ps(dv + x, update, dv_new);
    du_prev = du_old;
    dv_prev = dv_old;
  }
  SorRowFrom(x, w, first, omega, wx, wy, wyu, r1, r2, a12, i1, i2, du, duu, dud, dv, dvu, dvd);
}

// EdgeRow on one channel, 8 pixels at a time; returns the pixels done.
__attribute__((target("avx"))) int EdgeRowGrey8(int w, float scale, const float* gx,
                                                const float* gy, float* e) {
  const __m256 s = _mm256_set1_ps(scale);
  int x = 0;
  for (; x + 8 <= w; x += 8) {
    const __m256 a = _mm256_loadu_ps(gx + x), b = _mm256_loadu_ps(gy + x);
    const __m256 g2 = _mm256_add_ps(_mm256_mul_ps(a, a), _mm256_mul_ps(b, b));
    _mm256_storeu_ps(e + x, _mm256_mul_ps(s, _mm256_sqrt_ps(g2)));
  }
  return x;
}

// [prev[7], cur[0..6]]: SorRow8's left neighbours from registers (loading them would read
// across the previous step's store, which stalls store-to-load forwarding).
__attribute__((target("avx2,fma"))) inline __m256 ShiftInLeft(__m256 prev, __m256 cur) {
  const __m256 mid = _mm256_permute2f128_ps(prev, cur, 0x21);
  return _mm256_castsi256_ps(
      _mm256_alignr_epi8(_mm256_castps_si256(cur), _mm256_castps_si256(mid), 12));
}

// SorRow (below) 8 pixels at a time: all lanes computed from contiguous loads, the other
// colour's lanes stored back unchanged (strided loads and stores of every other float cost
// more than the discarded half).
__attribute__((target("avx2,fma"))) void SorRow8(
    int w, int first, float omega, const float* __restrict wx, const float* __restrict wy,
    const float* __restrict wyu, const float* __restrict r1, const float* __restrict r2,
    const float* __restrict a12, const float* __restrict i1, const float* __restrict i2,
    float* du, const float* __restrict duu, const float* __restrict dud, float* dv,
    const float* __restrict dvu, const float* __restrict dvd) {
  const __m256 om = _mm256_set1_ps(omega);
  // Lanes x with x % 2 == first (x a multiple of 8 at each step).
  const __m256 update = _mm256_castsi256_ps(
      first == 0 ? _mm256_setr_epi32(-1, 0, -1, 0, -1, 0, -1, 0)
                 : _mm256_setr_epi32(0, -1, 0, -1, 0, -1, 0, -1));
  __m256 du_prev = _mm256_set1_ps(du[-1]), dv_prev = _mm256_set1_ps(dv[-1]);
  int x = 0;
  for (; x + 8 <= w; x += 8) {
    const __m256 du_old = _mm256_loadu_ps(du + x), dv_old = _mm256_loadu_ps(dv + x);
    const __m256 wl = _mm256_loadu_ps(wx + x - 1), wr = _mm256_loadu_ps(wx + x);
    const __m256 wup = _mm256_loadu_ps(wyu + x), wdn = _mm256_loadu_ps(wy + x);
    __m256 nu = _mm256_fmadd_ps(wl, ShiftInLeft(du_prev, du_old), _mm256_loadu_ps(r1 + x));
    nu = _mm256_fmadd_ps(wr, _mm256_loadu_ps(du + x + 1), nu);
    nu = _mm256_fmadd_ps(wup, _mm256_loadu_ps(duu + x), nu);
    nu = _mm256_fmadd_ps(wdn, _mm256_loadu_ps(dud + x), nu);
    __m256 nv = _mm256_fmadd_ps(wl, ShiftInLeft(dv_prev, dv_old), _mm256_loadu_ps(r2 + x));
    nv = _mm256_fmadd_ps(wr, _mm256_loadu_ps(dv + x + 1), nv);
    nv = _mm256_fmadd_ps(wup, _mm256_loadu_ps(dvu + x), nv);
    nv = _mm256_fmadd_ps(wdn, _mm256_loadu_ps(dvd + x), nv);
    const __m256 c = _mm256_loadu_ps(a12 + x);
    const __m256 du_new = _mm256_fmadd_ps(
        om, _mm256_fmsub_ps(_mm256_loadu_ps(i1 + x), _mm256_fnmadd_ps(c, dv_old, nu), du_old),
        du_old);
    const __m256 du_out = _mm256_blendv_ps(du_old, du_new, update);
    const __m256 dv_new = _mm256_fmadd_ps(
        om, _mm256_fmsub_ps(_mm256_loadu_ps(i2 + x), _mm256_fnmadd_ps(c, du_out, nv), dv_old),
        dv_old);
    const __m256 dv_out = _mm256_blendv_ps(dv_old, dv_new, update);
    _mm256_storeu_ps(du + x, du_out);
    _mm256_storeu_ps(dv + x, dv_out);
    // The lanes that read a left neighbour update only where it keeps its old value: no
    // dependency on this step's arithmetic.
    du_prev = du_old;
    dv_prev = dv_old;
  }
  SorRowFrom(x, w, first, omega, wx, wy, wyu, r1, r2, a12, i1, i2, du, duu, dud, dv, dvu, dvd);
}
#endif

// Robust data weights Psi'(s^2) = 1/sqrt(s^2 + eps^2) of the grey-value (J) and gradient (G)
// tensors at the increment (du, dv) and the resulting 2x2 system a, right-hand side b.
MESHCAP_ROW_KERNEL void DataRow(int w, float eps2, float gamma, const float* const* j,
                                const float* __restrict du, const float* __restrict dv,
                                float* __restrict a11, float* __restrict a12, float* __restrict a22,
                                float* __restrict b1, float* __restrict b2) {
  const float* __restrict j11 = j[0], * __restrict j12 = j[1], * __restrict j22 = j[2], * __restrict j13 = j[3], * __restrict j23 = j[4], * __restrict j33 = j[5];
  const float* __restrict g11 = j[6], * __restrict g12 = j[7], * __restrict g22 = j[8], * __restrict g13 = j[9], * __restrict g23 = j[10], * __restrict g33 = j[11];
  for (int x = 0; x < w; ++x) {
    const float p = du[x], q = dv[x];
    const float sd = j11[x] * p * p + 2 * j12[x] * p * q + j22[x] * q * q +
                     2 * (j13[x] * p + j23[x] * q) + j33[x];
    const float sg = g11[x] * p * p + 2 * g12[x] * p * q + g22[x] * q * q +
                     2 * (g13[x] * p + g23[x] * q) + g33[x];
    const float wd = InvSqrt((sd > 0.0f ? sd : 0.0f) + eps2);
    const float wg = gamma * InvSqrt((sg > 0.0f ? sg : 0.0f) + eps2);
    a11[x] = wd * j11[x] + wg * g11[x];
    a12[x] = wd * j12[x] + wg * g12[x];
    a22[x] = wd * j22[x] + wg * g22[x];
    b1[x] = wd * j13[x] + wg * g13[x];
    b2[x] = wd * j23[x] + wg * g23[x];
  }
}

// Flow-driven smoothness weight edge * Psi'(|grad(u+du)|^2 + |grad(v+dv)|^2) from forward
// differences; wx is the weight of the edge (x, x+1), wy of (y, y+1); zero across the border.
MESHCAP_ROW_KERNEL void SmoothnessRow(int w, float eps2, bool last_row, const float* __restrict u,
                                      const float* __restrict du, const float* __restrict v,
                                      const float* __restrict dv, const float* __restrict un,
                                      const float* __restrict dun, const float* __restrict vn,
                                      const float* __restrict dvn, const float* __restrict edge,
                                      float* __restrict wx, float* __restrict wy) {
  const float row_mask = last_row ? 0.0f : 1.0f;
  for (int x = 0; x < w; ++x) {
    const float uc = u[x] + du[x], vc = v[x] + dv[x];
    // At x = w - 1 the border column holds zeros: the difference is masked below.
    const float ux = u[x + 1] + du[x + 1] - uc, vx = v[x + 1] + dv[x + 1] - vc;
    const float uy = (un[x] + dun[x] - uc) * row_mask, vy = (vn[x] + dvn[x] - vc) * row_mask;
    const float col_mask = x + 1 < w ? 1.0f : 0.0f;
    const float ws = edge[x] * InvSqrt(col_mask * (ux * ux + vx * vx) + uy * uy + vy * vy + eps2);
    wx[x] = ws * col_mask;
    wy[x] = ws * row_mask;
  }
}

MESHCAP_ROW_KERNEL void CoefficientRow(int w, const float* __restrict wx,
                                       const float* __restrict wy, const float* __restrict wyu,
                                       const float* __restrict u, const float* __restrict uu,
                                       const float* __restrict ud, const float* __restrict v,
                                       const float* __restrict vu, const float* __restrict vd,
                                       float* __restrict r1, float* __restrict r2,
                                       float* __restrict i1, float* __restrict i2) {
  for (int x = 0; x < w; ++x) {
    const float wl = wx[x - 1], wr = wx[x], wup = wyu[x], wdn = wy[x];
    const float s = wl + wr + wup + wdn;
    r1[x] = -r1[x] + wl * (u[x - 1] - u[x]) + wr * (u[x + 1] - u[x]) + wup * (uu[x] - u[x]) +
            wdn * (ud[x] - u[x]);
    r2[x] = -r2[x] + wl * (v[x - 1] - v[x]) + wr * (v[x + 1] - v[x]) + wup * (vu[x] - v[x]) +
            wdn * (vd[x] - v[x]);
    i1[x] = 1.0f / (i1[x] + s + 1e-9f);
    i2[x] = 1.0f / (i2[x] + s + 1e-9f);
  }
}

// Motion tensors of one channel of one row, scaled by weight (1/C inside the image, 0 where
// x + u leaves it); kAccumulate adds to out (channels after the first). Inputs: a and its
// gradient, the warped b and its gradient, the averaged gradient (ix, iy) and its derivatives.
// Normalisation is 1 / (k |g|^2 + z): k = 1, z = zeta^2 when on, k = 0, z = 1 when off.
template <bool kAccumulate>
MESHCAP_ROW_KERNEL void TensorRow(int w, float k, float z, const float* __restrict weight,
                                  const float* __restrict pa, const float* __restrict pax,
                                  const float* __restrict pay, const float* __restrict pb,
                                  const float* __restrict pbx, const float* __restrict pby,
                                  const float* __restrict pix, const float* __restrict piy,
                                  const float* __restrict pxx, const float* __restrict pxy,
                                  const float* __restrict pyy, float* __restrict t0,
                                  float* __restrict t1, float* __restrict t2, float* __restrict t3,
                                  float* __restrict t4, float* __restrict t5, float* __restrict t6,
                                  float* __restrict t7, float* __restrict t8, float* __restrict t9,
                                  float* __restrict t10, float* __restrict t11) {
  for (int x = 0; x < w; ++x) {
    const float m = weight[x];
    const float gx = pix[x], gy = piy[x], gz = pb[x] - pa[x];
    const float nd = m / (k * (gx * gx + gy * gy) + z);
    const float hxx = pxx[x], hxy = pxy[x], hyy = pyy[x];
    const float gxz = pbx[x] - pax[x], gyz = pby[x] - pay[x];
    const float nx = m / (k * (hxx * hxx + hxy * hxy) + z);
    const float ny = m / (k * (hxy * hxy + hyy * hyy) + z);
    const float s0 = nd * gx * gx, s1 = nd * gx * gy, s2 = nd * gy * gy;
    const float s3 = nd * gx * gz, s4 = nd * gy * gz, s5 = nd * gz * gz;
    const float s6 = nx * hxx * hxx + ny * hxy * hxy, s7 = nx * hxx * hxy + ny * hxy * hyy;
    const float s8 = nx * hxy * hxy + ny * hyy * hyy, s9 = nx * hxx * gxz + ny * hxy * gyz;
    const float s10 = nx * hxy * gxz + ny * hyy * gyz, s11 = nx * gxz * gxz + ny * gyz * gyz;
    if constexpr (kAccumulate) {
      t0[x] += s0, t1[x] += s1, t2[x] += s2, t3[x] += s3, t4[x] += s4, t5[x] += s5;
      t6[x] += s6, t7[x] += s7, t8[x] += s8, t9[x] += s9, t10[x] += s10, t11[x] += s11;
    } else {
      t0[x] = s0, t1[x] = s1, t2[x] = s2, t3[x] = s3, t4[x] = s4, t5[x] = s5;
      t6[x] = s6, t7[x] = s7, t8[x] = s8, t9[x] = s9, t10[x] = s10, t11[x] = s11;
    }
  }
}

// scale * |gradient| over the channels.
MESHCAP_ROW_KERNEL void EdgeRow(int w, int c, float scale, const float* const* gx,
                                const float* const* gy, float* __restrict e) {
  int x = 0;
#ifdef MESHCAP_HAVE_AVX2_WARP
  // std::sqrt does not vectorise (errno); its argument is >= 0 here.
  static const bool avx = __builtin_cpu_supports("avx");
  if (avx && c == 1) x = EdgeRowGrey8(w, scale, gx[0], gy[0], e);
#endif
  for (; x < w; ++x) {
    float g2 = 0;
    for (int ch = 0; ch < c; ++ch) g2 += gx[ch][x] * gx[ch][x] + gy[ch][x] * gy[ch][x];
    e[x] = scale * std::sqrt(g2);
  }
}

MESHCAP_ROW_KERNEL void ScaleRow(int n, float scale, float* __restrict p) {
  for (int i = 0; i < n; ++i) p[i] *= scale;
}

MESHCAP_ROW_KERNEL void AverageRow(int w, const float* __restrict a, const float* __restrict b,
                                   float* __restrict out) {
  for (int x = 0; x < w; ++x) out[x] = 0.5f * a[x] + 0.5f * b[x];
}

// out = interleaved (u + du, v + dv): a row of a CV_32FC2 flow.
MESHCAP_ROW_KERNEL void FlowRow(int w, const float* __restrict u, const float* __restrict du,
                                const float* __restrict v, const float* __restrict dv,
                                float* __restrict out) {
  for (int x = 0; x < w; ++x) {
    out[2 * x] = u[x] + du[x];
    out[2 * x + 1] = v[x] + dv[x];
  }
}

// out = u + du, and for v.
MESHCAP_ROW_KERNEL void SumRow(int w, const float* __restrict u, const float* __restrict du,
                               const float* __restrict v, const float* __restrict dv,
                               float* __restrict out_u, float* __restrict out_v) {
  for (int x = 0; x < w; ++x) {
    out_u[x] = u[x] + du[x];
    out_v[x] = v[x] + dv[x];
  }
}

MESHCAP_ROW_KERNEL void AddRow(int w, const float* __restrict du, const float* __restrict dv,
                               float* __restrict u, float* __restrict v) {
  for (int x = 0; x < w; ++x) {
    u[x] += du[x];
    v[x] += dv[x];
  }
}

// TensorRow<false> and DataRow at the zero increment in one: there the residuals are the
// tensors' last entries (J33, G33), so only the five products the system needs are formed.
MESHCAP_ROW_KERNEL void TensorDataRow(int w, float k, float z, float eps2, float gamma,
                                      const float* __restrict weight, const float* __restrict pa,
                                      const float* __restrict pax, const float* __restrict pay,
                                      const float* __restrict pb, const float* __restrict pbx,
                                      const float* __restrict pby, const float* __restrict pix,
                                      const float* __restrict piy, const float* __restrict pxx,
                                      const float* __restrict pxy, const float* __restrict pyy,
                                      float* __restrict a11, float* __restrict a12,
                                      float* __restrict a22, float* __restrict b1,
                                      float* __restrict b2) {
  for (int x = 0; x < w; ++x) {
    const float m = weight[x];
    const float gx = pix[x], gy = piy[x], gz = pb[x] - pa[x];
    const float hxx = pxx[x], hxy = pxy[x], hyy = pyy[x];
    const float gxz = pbx[x] - pax[x], gyz = pby[x] - pay[x];
    const float nd = m / (k * (gx * gx + gy * gy) + z);
    const float nx = m / (k * (hxx * hxx + hxy * hxy) + z);
    const float ny = m / (k * (hxy * hxy + hyy * hyy) + z);
    const float sd = nd * gz * gz, sg = nx * gxz * gxz + ny * gyz * gyz;
    // Data weights folded into the normalisations.
    const float d = nd * InvSqrt((sd > 0.0f ? sd : 0.0f) + eps2);
    const float wg = gamma * InvSqrt((sg > 0.0f ? sg : 0.0f) + eps2);
    const float gx_ = wg * nx, gy_ = wg * ny;
    a11[x] = d * gx * gx + gx_ * hxx * hxx + gy_ * hxy * hxy;
    a12[x] = d * gx * gy + gx_ * hxx * hxy + gy_ * hxy * hyy;
    a22[x] = d * gy * gy + gx_ * hxy * hxy + gy_ * hyy * hyy;
    b1[x] = d * gx * gz + gx_ * hxx * gxz + gy_ * hxy * gyz;
    b2[x] = d * gy * gz + gx_ * hxy * gxz + gy_ * hyy * gyz;
  }
}

// One pyramid level; images are planar, one CV_32F matrix per colour channel.
struct Level {
  std::vector<cv::Mat> a, b;    // grey levels
  std::vector<cv::Mat> ax, ay;  // gradient of a
  cv::Mat edge;                 // alpha * exp(-kappa |grad a|): smoothness weight per pixel
  // A row band of a level (SolveSplit): a, ax, ay, edge hold rows row0.. of the level, b the
  // whole of it (the warp samples anywhere).
  int row0 = 0;
  int width() const { return a[0].cols; }
  int height() const { return a[0].rows; }
};

class BroxSolver {
 public:
  BroxSolver(const FlowOptions& options, int channels, Workspace& workspace)
      : o_(options), channels_(channels), ws_(workspace) {
    int key = kPlanes;
    for (Plane* p : {&du_, &dv_, &wx_, &wy_, &r1_, &r2_, &a12_, &inv1_, &inv2_}) {
      p->Bind(&ws_.Buffer(key++));
    }
    for (Plane& p : j_) p.Bind(&ws_.Buffer(key++));
  }

  // Runs all warps at one level, updating u, v (planes of the level's size).
  void SolveLevel(const Level& level, Plane& u, Plane& v, int sor_sweeps) {
    const int w = level.width(), h = level.height();
    for (Plane* p : {&du_, &dv_, &wx_, &wy_, &r1_, &r2_, &a12_, &inv1_, &inv2_}) p->Reset(w, h);
    if (!DirectData()) {
      for (Plane& p : j_) p.Reset(w, h);
    }
    for (int outer = 0; outer < o_.outer_iterations; ++outer) {
      if (DirectData()) {
        // One linearisation: the linear system in one pass over the rows, and with the rows on
        // this thread all sweeps (and u += du) in another.
        LinearSystemDirect(level, u, v);
        if (SerialRows(h, w)) {
          SorWavefront(sor_sweeps,
                       [&](int y) { AddRow(w, du_.row(y), dv_.row(y), u.row(y), v.row(y)); });
        } else {
          for (int sweep = 0; sweep < sor_sweeps; ++sweep) {
            for (int colour = 0; colour < 2; ++colour) Sor(colour);
          }
          AddIncrement(u, v);
        }
        if (o_.median_size >= 3) MedianFlow(u, v);
        continue;
      }
      BuildTensors(level, u, v);
      du_.Zero();
      dv_.Zero();
      for (int inner = 0; inner < o_.inner_iterations; ++inner) {
        Linearise(level, u, v);
        Coefficients(u, v);
        for (int sweep = 0; sweep < sor_sweeps; ++sweep) {
          for (int colour = 0; colour < 2; ++colour) Sor(colour);
        }
      }
      AddIncrement(u, v);
      if (o_.median_size >= 3) MedianFlow(u, v);
    }
  }

  // Whether SolveWarpInto can solve a level of this size: one warp, no median, DirectData(),
  // on this thread.
  bool CanSolveWarpInto(int w, int h) const {
    return DirectData() && o_.outer_iterations == 1 && o_.median_size < 3 && SerialRows(h, w);
  }

  // SolveLevel for CanSolveWarpInto: u, v are only read; each row y of the result goes to
  // sink(y, u, du, v, dv) (the result is u + du, v + dv).
  template <typename Sink>
  void SolveWarpInto(const Level& level, const Plane& u, const Plane& v, int sor_sweeps,
                     const Sink& sink) {
    const int w = level.width(), h = level.height();
    for (Plane* p : {&du_, &dv_, &wx_, &wy_, &r1_, &r2_, &a12_, &inv1_, &inv2_}) p->Reset(w, h);
    LinearSystemDirect(level, u, v);
    SorWavefront(sor_sweeps, [&](int y) { sink(y, u.row(y), du_.row(y), v.row(y), dv_.row(y)); });
  }

 private:
  // Warps b by the current flow and fills the motion tensors j_[0..5]
  // (grey value: J11 J12 J22 J13 J23 J33) and j_[6..11] (gradient, same order).
  void BuildTensors(const Level& level, const Plane& u, const Plane& v) {
    const int w = level.width(), h = level.height(), c = channels_;
    int role = 0;
    for (std::vector<cv::Mat>* images : {&wb_, &wbx_, &wby_, &ix_, &iy_, &ixx_, &ixy_, &iyy_}) {
      images->resize(c);
      for (int ch = 0; ch < c; ++ch) (*images)[ch] = ws_.Image(kScratch + 4 * role + ch, h, w);
      ++role;
    }
    weight_ = ws_.Image(kScratch + 4 * role, h, w);
    const float inv_c = 1.0f / c;
    // Bicubic warp of b to x + u(x); weight_ = 1/C where x + u(x) is inside the image, else 0.
    const float* planes[kMaxChannels];
    for (int ch = 0; ch < c; ++ch) planes[ch] = level.b[ch].ptr<float>(0);
    const size_t step = level.b[0].step1();
    const int b_height = level.b[0].rows, row0 = level.row0;
#ifdef MESHCAP_HAVE_AVX2_WARP
    // One channel (the kFast refinement): gathers, 8 pixels at a time. Offsets are int32.
    static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    const bool grey_avx2 = avx2 && c == 1 && static_cast<double>(b_height) * step < 2e9;
#endif
    ForRows(h, w, [&](int y0, int y1) {
      float* out[kMaxChannels];
      for (int y = y0; y < y1; ++y) {
        for (int ch = 0; ch < c; ++ch) out[ch] = wb_[ch].ptr<float>(y);
#ifdef MESHCAP_HAVE_AVX2_WARP
        if (grey_avx2) {
          WarpRowGrey8(w, b_height, row0 + y, inv_c, u.row(y), v.row(y), planes[0], step,
                       weight_.ptr<float>(y), out[0]);
          continue;
        }
#endif
        WarpRow(w, b_height, row0 + y, c, inv_c, u.row(y), v.row(y), planes, step,
                weight_.ptr<float>(y), out, 0, w);
      }
    });
    for (int ch = 0; ch < c; ++ch) {
      // Gradient of the warped b (cheaper than warping b's gradient, about as accurate), then
      // the gradient averaged with a's (symmetric linearisation) and its derivatives.
      Derivatives(wb_[ch], &wbx_[ch], &wby_[ch]);
      cv::addWeighted(level.ax[ch], 0.5, wbx_[ch], 0.5, 0.0, ix_[ch]);
      cv::addWeighted(level.ay[ch], 0.5, wby_[ch], 0.5, 0.0, iy_[ch]);
      Derivatives(ix_[ch], &ixx_[ch], &ixy_[ch]);
      Derivatives(iy_[ch], nullptr, &iyy_[ch]);
    }
    const bool normalise = o_.zeta > 0;
    const float k = normalise ? 1.0f : 0.0f, z = normalise ? float(o_.zeta * o_.zeta) : 1.0f;
    ForRows(h, w, [&](int y0, int y1) {
      float* t[12];
      for (int y = y0; y < y1; ++y) {
        for (int i = 0; i < 12; ++i) t[i] = j_[i].row(y);
        for (int ch = 0; ch < c; ++ch) {
          auto kernel = ch == 0 ? TensorRow<false> : TensorRow<true>;
          kernel(w, k, z, weight_.ptr<float>(y), level.a[ch].ptr<float>(y),
                 level.ax[ch].ptr<float>(y), level.ay[ch].ptr<float>(y), wb_[ch].ptr<float>(y),
                 wbx_[ch].ptr<float>(y), wby_[ch].ptr<float>(y), ix_[ch].ptr<float>(y),
                 iy_[ch].ptr<float>(y), ixx_[ch].ptr<float>(y), ixy_[ch].ptr<float>(y),
                 iyy_[ch].ptr<float>(y), t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], t[8],
                 t[9], t[10], t[11]);
        }
      }
    });
  }

  // DirectData(): warp, motion tensors, data weights at the zero increment, smoothness weights
  // and SOR coefficients row by row in one pass (du = dv = 0 on the way). The images between
  // the steps live in rings of kRing rows: the 5-point stencils, applied twice, look 4 rows
  // ahead. Whole-plane passes, one per step, streamed every plane through memory instead.
  void LinearSystemDirect(const Level& level, const Plane& u, const Plane& v) {
    const int w = level.width(), h = level.height();
    const float* planes[1] = {level.b[0].ptr<float>(0)};
    const size_t step = level.b[0].step1();
    const int b_height = level.b[0].rows, row0 = level.row0;
#ifdef MESHCAP_HAVE_AVX2_WARP
    static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    const bool grey_avx2 = avx2 && static_cast<double>(b_height) * step < 2e9;
#endif
    const bool normalise = o_.zeta > 0;
    const float k = normalise ? 1.0f : 0.0f, z = normalise ? float(o_.zeta * o_.zeta) : 1.0f;
    const float eps2 = float(o_.epsilon * o_.epsilon), gamma = float(o_.gamma);
    ForRows(h, w, [&](int y0, int y1) {
      constexpr int kRing = 8;
      // Rings: warped b, its weight, its x and y gradient, the averaged gradient ix, iy. Rows:
      // ixx, ixy, iyy, a zero row, and the smoothness weights of row y0 - 1.
      enum { kWarped, kWeight, kBx, kBy, kIx, kIy, kRings };
      thread_local std::vector<float> store;
      const size_t n = (size_t(kRings) * kRing + 6) * size_t(w);
      if (store.size() < n) store.resize(n);
      float* const base = store.data();
      const auto ring = [&](int which, int row) {
        return base + (size_t(which) * kRing + (row & (kRing - 1))) * w;
      };
      float* const rows = base + size_t(kRings) * kRing * w;
      float *const ixx = rows, *const ixy = rows + w, *const iyy = rows + 2 * w;
      float* const zero = rows + size_t(3) * w;
      float *const wx_up = rows + size_t(4) * w, *const wy_up = rows + size_t(5) * w;
      std::fill_n(zero, w, 0.0f);
      const auto clamp = [&](int r) { return std::clamp(r, 0, h - 1); };
      int next_warp = std::max(0, y0 - 4), next_grad = std::max(0, y0 - 2);
      const auto warp_to = [&](int last) {
        for (; next_warp <= last; ++next_warp) {
          const int y = next_warp;
          float* out = ring(kWarped, y);
#ifdef MESHCAP_HAVE_AVX2_WARP
          if (grey_avx2) {
            WarpRowGrey8(w, b_height, row0 + y, 1.0f, u.row(y), v.row(y), planes[0], step,
                         ring(kWeight, y), out);
            continue;
          }
#endif
          WarpRow(w, b_height, row0 + y, 1, 1.0f, u.row(y), v.row(y), planes, step,
                  ring(kWeight, y), &out, 0, w);
        }
      };
      const auto grad_to = [&](int last) {
        for (; next_grad <= last; ++next_grad) {
          const int y = next_grad;
          warp_to(std::min(h - 1, y + 2));
          float *bx = ring(kBx, y), *by = ring(kBy, y);
          DiffRow(w, ring(kWarped, clamp(y - 2)), ring(kWarped, clamp(y - 1)), ring(kWarped, y),
                  ring(kWarped, clamp(y + 1)), ring(kWarped, clamp(y + 2)), bx, by);
          // Gradient averaged with a's (symmetric linearisation).
          AverageRow(w, level.ax[0].ptr<float>(y), bx, ring(kIx, y));
          AverageRow(w, level.ay[0].ptr<float>(y), by, ring(kIy, y));
        }
      };
      if (y0 > 0) {
        // The smoothness weights of the row above the block (another block's), for its wy.
        SmoothnessRow(w, eps2, false, u.row(y0 - 1), zero, v.row(y0 - 1), zero, u.row(y0),
                      zero, v.row(y0), zero, level.edge.ptr<float>(y0 - 1), wx_up, wy_up);
      }
      for (int y = y0; y < y1; ++y) {
        grad_to(std::min(h - 1, y + 2));
        DiffRow(w, ring(kIx, clamp(y - 2)), ring(kIx, clamp(y - 1)), ring(kIx, y),
                ring(kIx, clamp(y + 1)), ring(kIx, clamp(y + 2)), ixx, ixy);
        DiffRow(w, ring(kIy, clamp(y - 2)), ring(kIy, clamp(y - 1)), ring(kIy, y),
                ring(kIy, clamp(y + 1)), ring(kIy, clamp(y + 2)), nullptr, iyy);
        TensorDataRow(w, k, z, eps2, gamma, ring(kWeight, y), level.a[0].ptr<float>(y),
                      level.ax[0].ptr<float>(y), level.ay[0].ptr<float>(y), ring(kWarped, y),
                      ring(kBx, y), ring(kBy, y), ring(kIx, y), ring(kIy, y), ixx, ixy, iyy,
                      inv1_.row(y), a12_.row(y), inv2_.row(y), r1_.row(y), r2_.row(y));
        const int next = y == h - 1 ? y : y + 1;
        SmoothnessRow(w, eps2, y == h - 1, u.row(y), zero, v.row(y), zero, u.row(next), zero,
                      v.row(next), zero, level.edge.ptr<float>(y), wx_.row(y), wy_.row(y));
        CoefficientRow(w, wx_.row(y), wy_.row(y), y > y0 || y0 == 0 ? wy_.row(y - 1) : wy_up, u.row(y),
                       u.row(y - 1), u.row(y + 1), v.row(y), v.row(y - 1), v.row(y + 1),
                       r1_.row(y), r2_.row(y), inv1_.row(y), inv2_.row(y));
        std::fill_n(du_.row(y), w, 0.0f);
        std::fill_n(dv_.row(y), w, 0.0f);
      }
    });
  }

  // `sweeps` red-black SOR sweeps in one pass over the rows (a wavefront: sweep s runs 2 rows
  // behind sweep s - 1, so every row it reads is final for the sweep before and untouched by
  // its own), the rows in use staying in cache; done_row(y) once row y of du, dv is final.
  // Same result as the sweeps one after the other. On one thread.
  template <typename Done>
  void SorWavefront(int sweeps, const Done& done_row) {
    const int w = du_.width(), h = du_.height();
    const float omega = float(o_.omega);
#ifdef MESHCAP_HAVE_AVX2_WARP
    static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    static const bool avx512 = __builtin_cpu_supports("avx512f");
    const auto kernel = avx512 ? SorRow16 : avx2 ? SorRow8 : SorRow;
#else
    const auto kernel = SorRow;
#endif
    const auto half = [&](int y, int colour) {
      kernel(w, (y + colour) & 1, omega, wx_.row(y), wy_.row(y), wy_.row(y - 1), r1_.row(y),
             r2_.row(y), a12_.row(y), inv1_.row(y), inv2_.row(y), du_.row(y), du_.row(y - 1),
             du_.row(y + 1), dv_.row(y), dv_.row(y - 1), dv_.row(y + 1));
    };
    for (int y = 0; y < h + 2 * sweeps; ++y) {
      for (int s = 0; s < sweeps; ++s) {
        const int red = y - 2 * s, black = red - 1;
        if (red >= 0 && red < h) half(red, 0);
        if (black >= 0 && black < h) half(black, 1);
      }
      // Rows below y - 2 * sweeps are final.
      const int done = y - 2 * sweeps;
      if (done >= 0 && done < h) done_row(done);
    }
  }

  void AddIncrement(Plane& u, Plane& v) {
    const int w = u.width(), h = u.height();
    ForRows(h, w, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y) AddRow(w, du_.row(y), dv_.row(y), u.row(y), v.row(y));
    });
  }

  void MedianFlow(Plane& u, Plane& v) {
    const int w = u.width(), h = u.height();
    median_ = ws_.Image(kScratch + 4 * 9, h, w);
    for (Plane* p : {&u, &v}) {
      p->mat().copyTo(median_);
      cv::Mat out = p->mat();
      cv::medianBlur(median_, out, o_.median_size);
    }
  }

  // One linearisation per warp on one channel: the data weights at the zero increment are
  // computed with the tensors (LinearSystemDirect), which then need not be stored.
  bool DirectData() const { return o_.inner_iterations == 1 && channels_ == 1; }

  // Robust data weights at the current increment -> a11 (in inv1_), a12, a22 (in inv2_),
  // b1 (in r1_), b2 (in r2_); flow-driven smoothness weights -> wx_ (edge x, x+1), wy_ (y, y+1).
  void Linearise(const Level& level, const Plane& u, const Plane& v) {
    const int w = level.width(), h = level.height();
    const float eps2 = float(o_.epsilon * o_.epsilon);
    const float gamma = float(o_.gamma);
    ForRows(h, w, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y) {
        const float* j[12];
        for (int k = 0; k < 12; ++k) j[k] = j_[k].row(y);
        DataRow(w, eps2, gamma, j, du_.row(y), dv_.row(y), inv1_.row(y), a12_.row(y),
                inv2_.row(y), r1_.row(y), r2_.row(y));
        const int next = y == h - 1 ? y : y + 1;
        SmoothnessRow(w, eps2, y == h - 1, u.row(y), du_.row(y), v.row(y), dv_.row(y), u.row(next),
                      du_.row(next), v.row(next), dv_.row(next), level.edge.ptr<float>(y),
                      wx_.row(y), wy_.row(y));
      }
    });
  }

  // SOR right-hand sides (constant during the sweeps) and inverse diagonals.
  void Coefficients(const Plane& u, const Plane& v) {
    const int w = u.width(), h = u.height();
    ForRows(h, w, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y) {
        CoefficientRow(w, wx_.row(y), wy_.row(y), wy_.row(y - 1), u.row(y), u.row(y - 1),
                       u.row(y + 1), v.row(y), v.row(y - 1), v.row(y + 1), r1_.row(y), r2_.row(y),
                       inv1_.row(y), inv2_.row(y));
      }
    });
  }

  // One half-sweep of red-black SOR over the pixels with (x + y) % 2 == colour.
  void Sor(int colour) {
    const int w = du_.width(), h = du_.height();
    const float omega = float(o_.omega);
    ForRows(h, w, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y) {
        SorRow(w, (y + colour) & 1, omega, wx_.row(y), wy_.row(y), wy_.row(y - 1), r1_.row(y),
               r2_.row(y), a12_.row(y), inv1_.row(y), inv2_.row(y), du_.row(y), du_.row(y - 1),
               du_.row(y + 1), dv_.row(y), dv_.row(y - 1), dv_.row(y + 1));
      }
    });
  }

  const FlowOptions& o_;
  const int channels_;
  Workspace& ws_;
  Plane du_, dv_, wx_, wy_, r1_, r2_, a12_, inv1_, inv2_;
  Plane j_[12];
  // Scratch images of BuildTensors (per channel), kept to avoid re-allocating every warp.
  std::vector<cv::Mat> wb_, wbx_, wby_, ix_, iy_, ixx_, ixy_, iyy_;
  cv::Mat weight_, median_;
};

void Smooth(const cv::Mat& image, double sigma, cv::Mat& out) {
  if (sigma <= 0) {
    image.copyTo(out);
  } else {
    cv::GaussianBlur(image, out, {0, 0}, sigma, sigma, cv::BORDER_REPLICATE);
  }
}

// Level images on workspace buffers: role 0 a, 1 b, 2 ax, 3 ay, 4 edge.
cv::Mat LevelImage(Workspace& ws, int level, int role, int channel, cv::Size size) {
  return ws.Image(kLevels + 64 * level + 4 * role + channel, size.height, size.width);
}

void FillDerivativesAndEdges(Level& level, int index, double alpha, double kappa, Workspace& ws) {
  const int c = int(level.a.size());
  const cv::Size size = level.a[0].size();
  level.ax.resize(c);
  level.ay.resize(c);
  for (int ch = 0; ch < c; ++ch) {
    level.ax[ch] = LevelImage(ws, index, 2, ch, size);
    level.ay[ch] = LevelImage(ws, index, 3, ch, size);
    Derivatives(level.a[ch], &level.ax[ch], &level.ay[ch]);
  }
  level.edge = LevelImage(ws, index, 4, 0, size);
  const float scale = float(-kappa / std::sqrt(double(c)));
  const int w = level.width();
  ForRows(level.height(), w, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      const float* gx[kMaxChannels];
      const float* gy[kMaxChannels];
      for (int ch = 0; ch < c; ++ch) {
        gx[ch] = level.ax[ch].ptr<float>(y);
        gy[ch] = level.ay[ch].ptr<float>(y);
      }
      EdgeRow(w, c, scale, gx, gy, level.edge.ptr<float>(y));
    }
    // The edge image is continuous: one call for the block (vectorised, unlike std::exp).
    cv::Mat block = level.edge.rowRange(y0, y1);
    cv::exp(block, block);
    ScaleRow(w * (y1 - y0), float(alpha), block.ptr<float>(0));
  });
}

// Solves rows [r0, r1) of `level` on this thread as a level of its own, rows [r0 - overlap,
// r1 + overlap) with a free (Neumann) border where the band is cut, starting from u, v (read
// only: the other band reads them at the same time), and writes rows [r0, r1) of the result
// into out_u, out_v, or with `flow` (CV_32FC2 of the level's size) into that.
void SolveBand(const Level& level, int r0, int r1, int overlap, const Plane& u, const Plane& v,
               Plane& out_u, Plane& out_v, cv::Mat* flow, int sor_sweeps,
               const FlowOptions& options) {
  const int h = level.height(), w = level.width();
  const int s0 = std::max(0, r0 - overlap), s1 = std::min(h, r1 + overlap);
  Level band;
  band.row0 = s0;
  band.b = level.b;
  for (const cv::Mat& m : level.a) band.a.push_back(m.rowRange(s0, s1));
  for (const cv::Mat& m : level.ax) band.ax.push_back(m.rowRange(s0, s1));
  for (const cv::Mat& m : level.ay) band.ay.push_back(m.rowRange(s0, s1));
  band.edge = level.edge.rowRange(s0, s1);
  const bool serial = t_serial_rows;
  t_serial_rows = true;
  Workspace& ws = ThreadWorkspace();
  BroxSolver solver(options, int(level.a.size()), ws);
  if (solver.CanSolveWarpInto(w, s1 - s0)) {
    // The band's rows of u, v in place, the result straight to its destination.
    solver.SolveWarpInto(band, u.View(s0, s1 - s0), v.View(s0, s1 - s0), sor_sweeps,
                         [&](int y, const float* pu, const float* pdu, const float* pv,
                             const float* pdv) {
                           const int row = y + s0;
                           if (row < r0 || row >= r1) return;
                           if (flow) {
                             FlowRow(w, pu, pdu, pv, pdv, flow->ptr<float>(row));
                           } else {
                             SumRow(w, pu, pdu, pv, pdv, out_u.row(row), out_v.row(row));
                           }
                         });
    t_serial_rows = serial;
    return;
  }
  Plane bu, bv;
  bu.Bind(&ws.Buffer(kPlanes + 60));
  bv.Bind(&ws.Buffer(kPlanes + 61));
  bu.Reset(w, s1 - s0);
  bv.Reset(w, s1 - s0);
  for (int y = s0; y < s1; ++y) {
    std::copy_n(u.row(y), w, bu.row(y - s0));
    std::copy_n(v.row(y), w, bv.row(y - s0));
  }
  solver.SolveLevel(band, bu, bv, sor_sweeps);
  for (int y = r0; y < r1; ++y) {
    if (flow) {
      const float* pu = bu.row(y - s0);
      const float* pv = bv.row(y - s0);
      float* out = flow->ptr<float>(y);
      for (int x = 0; x < w; ++x) {
        out[2 * x] = pu[x];
        out[2 * x + 1] = pv[x];
      }
      continue;
    }
    std::copy_n(bu.row(y - s0), w, out_u.row(y));
    std::copy_n(bv.row(y - s0), w, out_v.row(y));
  }
  t_serial_rows = serial;
}

// The level in two row bands, one per thread, joined once: far fewer hand-offs than one per
// pass, which is what a 10 ms flow spends its second core on. Bands overlap by `overlap` rows,
// so the cut changes the flow only slightly (kFast only: kBrox solves the level whole). The
// result goes to out_u, out_v (level-sized planes other than u, v) or, given, to flow.
void SolveSplit(const Level& level, int overlap, const Plane& u, const Plane& v, Plane& out_u,
                Plane& out_v, cv::Mat* flow, int sor_sweeps, const FlowOptions& options) {
  const int h = level.height(), mid = h / 2;
  if (cv::getNumThreads() < 2 || h < 4 * overlap) {
    SolveBand(level, 0, h, 0, u, v, out_u, out_v, flow, sor_sweeps, options);
    return;
  }
  // Two stripes: if no worker takes the second, this thread solves both in turn.
  cv::parallel_for_(
      cv::Range(0, 2),
      [&](const cv::Range& range) {
        for (int i = range.start; i < range.end; ++i) {
          SolveBand(level, i == 0 ? 0 : mid, i == 0 ? mid : h, overlap, u, v, out_u, out_v, flow,
                    sor_sweeps, options);
        }
      },
      2);
}

void Resample(const cv::Mat& flow_component, Plane& out, double scale) {
  cv::Mat dst = out.mat();
  cv::resize(flow_component, dst, dst.size(), 0, 0, cv::INTER_LINEAR);
  dst *= scale;
}

}  // namespace

namespace {

// The image pyramid of a and b with the derivatives and edge weights of every level, on `ws`.
// refine: the flow starts from a given one, so the pyramid stops at coarsest_scale.
void BuildPyramid(const cv::Mat& a, const cv::Mat& b, const FlowOptions& options, bool refine,
                  double coarsest_scale, Workspace& ws, std::vector<Level>& levels) {
  const int width = a.cols, height = a.rows;
  // Level sizes from the full resolution, so rounding does not drift.
  std::vector<cv::Size> sizes = {a.size()};
  for (int l = 1;; ++l) {
    const double scale = std::pow(options.eta, l);
    const cv::Size size(int(std::lround(width * scale)), int(std::lround(height * scale)));
    if (std::min(size.width, size.height) < options.min_size) break;
    if (refine && scale < coarsest_scale) break;
    sizes.push_back(size);
  }
  if (sizes.size() * 64 > kLevels) ThrowInvalid("BroxFlow: too many pyramid levels");
  const int c = a.channels();
  levels.assign(sizes.size(), Level());
  for (int role = 0; role < 2; ++role) {
    std::vector<cv::Mat>& planes = role == 0 ? levels[0].a : levels[0].b;
    planes.resize(c);
    for (int ch = 0; ch < c; ++ch) planes[ch] = LevelImage(ws, 0, role, ch, a.size());
    const cv::Mat& image = role == 0 ? a : b;
    thread_local std::vector<cv::Mat> split;
    if (c == 1) {
      split.assign(1, image);
    } else {
      cv::split(image, split);
    }
    for (int ch = 0; ch < c; ++ch) {
      if (options.sigma > 0 && image.depth() == CV_32F) {
        Smooth(split[ch], options.sigma, planes[ch]);
      } else {
        split[ch].convertTo(planes[ch], CV_32F);
        Smooth(planes[ch], options.sigma, planes[ch]);
      }
    }
    if (c == 1) split.clear();
  }
  // Anti-aliasing before each reduction (continuous scale-space step for factor eta).
  const double sigma_down = 0.6 * std::sqrt(1.0 / (options.eta * options.eta) - 1.0);
  for (size_t l = 1; l < sizes.size(); ++l) {
    for (int role = 0; role < 2; ++role) {
      const std::vector<cv::Mat>& finer = role == 0 ? levels[l - 1].a : levels[l - 1].b;
      std::vector<cv::Mat>& coarser = role == 0 ? levels[l].a : levels[l].b;
      coarser.resize(c);
      for (int ch = 0; ch < c; ++ch) {
        // The finer level's edge buffer is free until FillDerivativesAndEdges: scratch.
        cv::Mat blurred = LevelImage(ws, int(l) - 1, 4, 0, sizes[l - 1]);
        Smooth(finer[ch], sigma_down, blurred);
        coarser[ch] = LevelImage(ws, int(l), role, ch, sizes[l]);
        cv::resize(blurred, coarser[ch], sizes[l], 0, 0, cv::INTER_LINEAR);
      }
    }
  }
  for (size_t l = 0; l < sizes.size(); ++l) {
    FillDerivativesAndEdges(levels[l], int(l), options.alpha, options.edge_kappa, ws);
  }
}

// Coarse-to-fine solve over the pyramid, from init (CV_32FC2, full resolution) if given.
cv::Mat SolvePyramid(std::vector<Level>& levels, const FlowOptions& options, const cv::Mat& init,
                     int coarse_sor_iterations, int split_overlap, Workspace& ws) {
  const int c = int(levels[0].a.size());
  const int width = levels[0].width(), height = levels[0].height();
  std::vector<cv::Size> sizes;
  for (const Level& level : levels) sizes.emplace_back(level.width(), level.height());
  BroxSolver solver(options, c, ws);
  Plane u, v;
  u.Bind(&ws.Buffer(kPlanes + 62));
  v.Bind(&ws.Buffer(kPlanes + 63));
  Plane split_u, split_v;  // results of SolveSplit (its bands read u, v while they write)
  split_u.Bind(&ws.Buffer(kPlanes + 58));
  split_v.Bind(&ws.Buffer(kPlanes + 59));
  cv::Mat u_prev, v_prev;
  for (int l = int(sizes.size()) - 1; l >= 0; --l) {
    Level& level = levels[l];
    const bool split = split_overlap > 0;
    if (split && l < int(sizes.size()) - 1) {
      // Split levels leave their result in split_u, split_v: the next level starts from it
      // there, with no copy.
      u_prev = split_u.mat();
      v_prev = split_v.mat();
    }
    u.Reset(sizes[l].width, sizes[l].height);
    v.Reset(sizes[l].width, sizes[l].height);
    if (l == int(sizes.size()) - 1) {
      if (!init.empty()) {
        // Both components in one resize, then split and scaled.
        cv::Mat small = ws.Image(kFlowPrev, sizes[l].height, 2 * sizes[l].width).reshape(2);
        cv::resize(init, small, sizes[l], 0, 0, cv::INTER_LINEAR);
        const float sx = float(double(sizes[l].width) / width);
        const float sy = float(double(sizes[l].height) / height);
        for (int y = 0; y < sizes[l].height; ++y) {
          const float* in = small.ptr<float>(y);
          float *pu = u.row(y), *pv = v.row(y);
          for (int x = 0; x < sizes[l].width; ++x) {
            pu[x] = in[2 * x] * sx;
            pv[x] = in[2 * x + 1] * sy;
          }
        }
      } else {
        u.Zero();
        v.Zero();
      }
    } else {
      Resample(u_prev, u, double(sizes[l].width) / sizes[l + 1].width);
      Resample(v_prev, v, double(sizes[l].height) / sizes[l + 1].height);
    }
    const bool coarse = l > 0 && coarse_sor_iterations > 0;
    const int sweeps = coarse ? coarse_sor_iterations : options.sor_iterations;
    if (split) {
      split_u.Reset(sizes[l].width, sizes[l].height);
      split_v.Reset(sizes[l].width, sizes[l].height);
      if (l == 0) {
        // The bands write the result straight into it.
        cv::Mat flow = PooledFlow(sizes[0]);
        SolveSplit(level, split_overlap, u, v, split_u, split_v, &flow, sweeps, options);
        return flow;
      }
      SolveSplit(level, split_overlap, u, v, split_u, split_v, nullptr, sweeps, options);
      continue;
    } else {
      solver.SolveLevel(level, u, v, sweeps);
    }
    if (l == 0) break;  // u, v hold the result
    u_prev = ws.Image(kFlowPrev, sizes[l].height, sizes[l].width);
    v_prev = ws.Image(kFlowPrev + 1, sizes[l].height, sizes[l].width);
    u.mat().copyTo(u_prev);
    v.mat().copyTo(v_prev);
  }
  cv::Mat flow = PooledFlow(sizes[0]);
  ForRows(height, width, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      const float* pu = u.row(y);
      const float* pv = v.row(y);
      float* out = flow.ptr<float>(y);
      for (int x = 0; x < width; ++x) {
        out[2 * x] = pu[x];
        out[2 * x + 1] = pv[x];
      }
    }
  });
  return flow;
}

}  // namespace

cv::Mat BroxFlow(const cv::Mat& a, const cv::Mat& b, const FlowOptions& options,
                 const cv::Mat& init, double coarsest_scale, int coarse_sor_iterations,
                 int split_overlap) {
  Workspace& ws = ThreadWorkspace();
  std::vector<Level> levels;
  BuildPyramid(a, b, options, !init.empty(), coarsest_scale, ws, levels);
  return SolvePyramid(levels, options, init, coarse_sor_iterations, split_overlap, ws);
}

cv::Mat BroxRefine(const cv::Mat& a, const cv::Mat& b, const FlowOptions& options,
                   const std::function<cv::Mat()>& make_init, double coarsest_scale,
                   int coarse_sor_iterations, int split_overlap) {
  Workspace& ws = ThreadWorkspace();
  std::vector<Level> levels;
  cv::Mat init;
  // The pyramid does not depend on the initial flow: build it on the second core meanwhile.
  // make_init runs on this thread (its per-thread state then follows this thread's calls, as
  // without the split); both run serially inside (OpenCV runs nested parallel loops serially).
  // If no worker takes the other stripe, this thread builds the pyramid afterwards.
  const std::thread::id caller = std::this_thread::get_id();
  std::atomic<bool> init_claimed{false}, pyramid_claimed{false};
  std::exception_ptr init_failure, pyramid_failure;
  const auto guarded = [](std::exception_ptr* failure, const auto& fn) {
    const bool serial = t_serial_rows;
    t_serial_rows = true;
    try {
      fn();
    } catch (...) {
      *failure = std::current_exception();
    }
    t_serial_rows = serial;
  };
  const auto pyramid = [&] { BuildPyramid(a, b, options, true, coarsest_scale, ws, levels); };
  cv::parallel_for_(
      cv::Range(0, 2),
      [&](const cv::Range& range) {
        for (int i = range.start; i < range.end; ++i) {
          if (std::this_thread::get_id() == caller) {
            if (!init_claimed.exchange(true)) guarded(&init_failure, [&] { init = make_init(); });
          } else if (!pyramid_claimed.exchange(true)) {
            guarded(&pyramid_failure, pyramid);
          }
        }
      },
      2);
  if (!init_claimed.exchange(true)) guarded(&init_failure, [&] { init = make_init(); });
  if (!pyramid_claimed.exchange(true)) guarded(&pyramid_failure, pyramid);
  const std::exception_ptr failure = init_failure ? init_failure : pyramid_failure;
  if (failure) std::rethrow_exception(failure);
  return SolvePyramid(levels, options, init, coarse_sor_iterations, split_overlap, ws);
}

cv::Mat PooledFlow(cv::Size size) {
  thread_local cv::Mat pool[4];
  // Free: only the pool refers to it (the reference count is 1).
  auto is_free = [](const cv::Mat& m) { return m.empty() || (m.u && m.u->refcount == 1); };
  for (cv::Mat& m : pool) {
    if (!m.empty() && m.size() == size && is_free(m)) return m;
  }
  for (cv::Mat& m : pool) {
    if (is_free(m)) {
      m.create(size, CV_32FC2);
      return m;
    }
  }
  return cv::Mat(size, CV_32FC2);
}

}  // namespace meshcap::flow_internal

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
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace meshcap::flow_internal {

namespace {

// A float plane with a one-pixel zero border.
class Plane {
 public:
  void Reset(int width, int height) {
    width_ = width;
    height_ = height;
    stride_ = width + 2;
    data_.assign(static_cast<size_t>(height + 2) * stride_, 0.0f);
  }
  void Zero() { std::fill(data_.begin(), data_.end(), 0.0f); }
  float* row(int y) { return data_.data() + static_cast<size_t>(y + 1) * stride_ + 1; }
  const float* row(int y) const {
    return data_.data() + static_cast<size_t>(y + 1) * stride_ + 1;
  }
  // Header on the interior (shares the data).
  cv::Mat mat() { return cv::Mat(height_, width_, CV_32F, row(0), stride_ * sizeof(float)); }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  int width_ = 0, height_ = 0, stride_ = 0;
  std::vector<float> data_;
};

// Runs body(y0, y1) over row blocks on the OpenCV threads; small images stay on this thread,
// where the thread hand-off would cost more than the work.
template <typename Body>
void ForRows(int height, int width, const Body& body) {
  const int threads = std::max(1, cv::getNumThreads());
  if (threads == 1 || static_cast<long>(width) * height < 12000) {
    body(0, height);
    return;
  }
  cv::parallel_for_(
      cv::Range(0, height), [&](const cv::Range& range) { body(range.start, range.end); },
      threads);
}

// Keys' cubic convolution kernel (a = -0.5).
inline float Cubic(float s) {
  s = std::fabs(s);
  if (s <= 1.0f) return (1.5f * s - 2.5f) * s * s + 1.0f;
  if (s < 2.0f) return ((-0.5f * s + 2.5f) * s - 4.0f) * s + 2.0f;
  return 0.0f;
}

// 5-point central difference, (1, -8, 0, 8, -1) / 12.
void Derivatives(const cv::Mat& image, cv::Mat* dx, cv::Mat* dy) {
  static const cv::Mat kDiff = (cv::Mat_<float>(1, 5) << 1.f / 12, -8.f / 12, 0.f, 8.f / 12,
                                -1.f / 12);
  static const cv::Mat kOne = (cv::Mat_<float>(1, 1) << 1.f);
  if (dx) cv::sepFilter2D(image, *dx, CV_32F, kDiff, kOne, {-1, -1}, 0, cv::BORDER_REPLICATE);
  if (dy) cv::sepFilter2D(image, *dy, CV_32F, kOne, kDiff, {-1, -1}, 0, cv::BORDER_REPLICATE);
}

struct Level {
  cv::Mat a, b;            // CV_32FC(C), grey levels
  cv::Mat ax, ay, bx, by;  // first derivatives
  cv::Mat edge;            // CV_32F, alpha * exp(-kappa |grad a|): smoothness weight per pixel
};

class BroxSolver {
 public:
  BroxSolver(const FlowOptions& options, int channels) : o_(options), channels_(channels) {}

  // Runs all warps at one level, updating u, v (planes of the level's size).
  void SolveLevel(const Level& level, Plane& u, Plane& v) {
    const int w = level.a.cols, h = level.a.rows;
    for (Plane* p : {&du_, &dv_, &wx_, &wy_, &r1_, &r2_, &a12_, &inv1_, &inv2_}) p->Reset(w, h);
    for (Plane& p : j_) p.Reset(w, h);
    for (int outer = 0; outer < o_.outer_iterations; ++outer) {
      BuildTensors(level, u, v);
      du_.Zero();
      dv_.Zero();
      for (int inner = 0; inner < o_.inner_iterations; ++inner) {
        Linearise(level, u, v);
        Coefficients(u, v);
        for (int sweep = 0; sweep < o_.sor_iterations; ++sweep) {
          for (int colour = 0; colour < 2; ++colour) Sor(colour);
        }
      }
      ForRows(h, w, [&](int y0, int y1) {
        for (int y = y0; y < y1; ++y) {
          float* pu = u.row(y);
          float* pv = v.row(y);
          const float* pdu = du_.row(y);
          const float* pdv = dv_.row(y);
          for (int x = 0; x < w; ++x) {
            pu[x] += pdu[x];
            pv[x] += pdv[x];
          }
        }
      });
      if (o_.median_size >= 3) {
        for (Plane* p : {&u, &v}) {
          cv::Mat in = p->mat().clone(), out = p->mat();
          cv::medianBlur(in, out, o_.median_size);
        }
      }
    }
  }

 private:
  // Warps b and its derivatives by the current flow and fills the motion tensors j_[0..5]
  // (grey value: J11 J12 J22 J13 J23 J33) and j_[6..11] (gradient, same order).
  void BuildTensors(const Level& level, const Plane& u, const Plane& v) {
    const int w = level.a.cols, h = level.a.rows, c = channels_;
    const cv::Mat* sources[3] = {&level.b, &level.bx, &level.by};
    cv::Mat warped[3];
    for (cv::Mat& m : warped) m.create(h, w, level.b.type());
    cv::Mat inside(h, w, CV_8U);
    ForRows(h, w, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y) {
        const float* pu = u.row(y);
        const float* pv = v.row(y);
        uchar* pin = inside.ptr<uchar>(y);
        for (int x = 0; x < w; ++x) {
          const float px = x + pu[x], py = y + pv[x];
          pin[x] = px >= 0 && px <= w - 1 && py >= 0 && py <= h - 1;
          const float cx = std::clamp(px, 0.0f, float(w - 1));
          const float cy = std::clamp(py, 0.0f, float(h - 1));
          const int ix = std::min(int(cx), w - 2 < 0 ? 0 : w - 2);
          const int iy = std::min(int(cy), h - 2 < 0 ? 0 : h - 2);
          const float tx = cx - ix, ty = cy - iy;
          float wxk[4], wyk[4];
          int cols[4], rows[4];
          for (int k = 0; k < 4; ++k) {
            wxk[k] = Cubic(tx - (k - 1));
            wyk[k] = Cubic(ty - (k - 1));
            cols[k] = std::clamp(ix + k - 1, 0, w - 1) * c;
            rows[k] = std::clamp(iy + k - 1, 0, h - 1);
          }
          for (int s = 0; s < 3; ++s) {
            float* out = warped[s].ptr<float>(y) + x * c;
            for (int ch = 0; ch < c; ++ch) out[ch] = 0.0f;
            for (int r = 0; r < 4; ++r) {
              const float* src = sources[s]->ptr<float>(rows[r]);
              for (int ch = 0; ch < c; ++ch) {
                out[ch] += wyk[r] * (wxk[0] * src[cols[0] + ch] + wxk[1] * src[cols[1] + ch] +
                                     wxk[2] * src[cols[2] + ch] + wxk[3] * src[cols[3] + ch]);
              }
            }
          }
        }
      }
    });
    // Spatial derivatives averaged between a and the warped b (symmetric linearisation).
    cv::Mat ix, iy, ixx, ixy, iyy;
    cv::addWeighted(level.ax, 0.5, warped[1], 0.5, 0.0, ix);
    cv::addWeighted(level.ay, 0.5, warped[2], 0.5, 0.0, iy);
    Derivatives(ix, &ixx, &ixy);
    Derivatives(iy, nullptr, &iyy);
    const float zeta2 = float(o_.zeta * o_.zeta);
    const bool normalise = o_.zeta > 0;
    const float inv_c = 1.0f / c;
    ForRows(h, w, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y) {
        const float* pa = level.a.ptr<float>(y);
        const float* pax = level.ax.ptr<float>(y);
        const float* pay = level.ay.ptr<float>(y);
        const float* pb = warped[0].ptr<float>(y);
        const float* pbx = warped[1].ptr<float>(y);
        const float* pby = warped[2].ptr<float>(y);
        const float* pix = ix.ptr<float>(y);
        const float* piy = iy.ptr<float>(y);
        const float* pxx = ixx.ptr<float>(y);
        const float* pxy = ixy.ptr<float>(y);
        const float* pyy = iyy.ptr<float>(y);
        const uchar* pin = inside.ptr<uchar>(y);
        float* out[12];
        for (int k = 0; k < 12; ++k) out[k] = j_[k].row(y);
        for (int x = 0; x < w; ++x) {
          float t[12] = {0};
          if (pin[x]) {
            for (int ch = 0; ch < c; ++ch) {
              const int i = x * c + ch;
              const float gx = pix[i], gy = piy[i], gz = pb[i] - pa[i];
              const float nd = normalise ? 1.0f / (gx * gx + gy * gy + zeta2) : 1.0f;
              t[0] += nd * gx * gx;
              t[1] += nd * gx * gy;
              t[2] += nd * gy * gy;
              t[3] += nd * gx * gz;
              t[4] += nd * gy * gz;
              t[5] += nd * gz * gz;
              const float hxx = pxx[i], hxy = pxy[i], hyy = pyy[i];
              const float gxz = pbx[i] - pax[i], gyz = pby[i] - pay[i];
              const float nx = normalise ? 1.0f / (hxx * hxx + hxy * hxy + zeta2) : 1.0f;
              const float ny = normalise ? 1.0f / (hxy * hxy + hyy * hyy + zeta2) : 1.0f;
              t[6] += nx * hxx * hxx + ny * hxy * hxy;
              t[7] += nx * hxx * hxy + ny * hxy * hyy;
              t[8] += nx * hxy * hxy + ny * hyy * hyy;
              t[9] += nx * hxx * gxz + ny * hxy * gyz;
              t[10] += nx * hxy * gxz + ny * hyy * gyz;
              t[11] += nx * gxz * gxz + ny * gyz * gyz;
            }
          }
          for (int k = 0; k < 12; ++k) out[k][x] = t[k] * inv_c;
        }
      }
    });
  }

  // Robust data weights at the current increment -> a11 (in inv1_), a12, a22 (in inv2_),
  // b1 (in r1_), b2 (in r2_); flow-driven smoothness weights -> wx_ (edge x, x+1), wy_ (y, y+1).
  void Linearise(const Level& level, const Plane& u, const Plane& v) {
    const int w = level.a.cols, h = level.a.rows;
    const float eps2 = float(o_.epsilon * o_.epsilon);
    const float gamma = float(o_.gamma);
    ForRows(h, w, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y) {
        const float *j11 = j_[0].row(y), *j12 = j_[1].row(y), *j22 = j_[2].row(y),
                    *j13 = j_[3].row(y), *j23 = j_[4].row(y), *j33 = j_[5].row(y);
        const float *g11 = j_[6].row(y), *g12 = j_[7].row(y), *g22 = j_[8].row(y),
                    *g13 = j_[9].row(y), *g23 = j_[10].row(y), *g33 = j_[11].row(y);
        const float* pdu = du_.row(y);
        const float* pdv = dv_.row(y);
        float *a11 = inv1_.row(y), *a12 = a12_.row(y), *a22 = inv2_.row(y);
        float *b1 = r1_.row(y), *b2 = r2_.row(y);
        for (int x = 0; x < w; ++x) {
          const float p = pdu[x], q = pdv[x];
          const float sd = j11[x] * p * p + 2 * j12[x] * p * q + j22[x] * q * q +
                           2 * (j13[x] * p + j23[x] * q) + j33[x];
          const float sg = g11[x] * p * p + 2 * g12[x] * p * q + g22[x] * q * q +
                           2 * (g13[x] * p + g23[x] * q) + g33[x];
          const float wd = 1.0f / std::sqrt(std::max(sd, 0.0f) + eps2);
          const float wg = gamma / std::sqrt(std::max(sg, 0.0f) + eps2);
          a11[x] = wd * j11[x] + wg * g11[x];
          a12[x] = wd * j12[x] + wg * g12[x];
          a22[x] = wd * j22[x] + wg * g22[x];
          b1[x] = wd * j13[x] + wg * g13[x];
          b2[x] = wd * j23[x] + wg * g23[x];
        }
        // Smoothness: forward differences of u + du, v + dv (zero across the image border).
        const bool last_row = y == h - 1;
        const float* pu = u.row(y);
        const float* pv = v.row(y);
        const float* pun = u.row(last_row ? y : y + 1);
        const float* pvn = v.row(last_row ? y : y + 1);
        const float* pdun = du_.row(last_row ? y : y + 1);
        const float* pdvn = dv_.row(last_row ? y : y + 1);
        const float* edge = level.edge.ptr<float>(y);
        float* wxr = wx_.row(y);
        float* wyr = wy_.row(y);
        for (int x = 0; x < w; ++x) {
          const float uc = pu[x] + pdu[x], vc = pv[x] + pdv[x];
          const float ux = x + 1 < w ? pu[x + 1] + pdu[x + 1] - uc : 0.0f;
          const float vx = x + 1 < w ? pv[x + 1] + pdv[x + 1] - vc : 0.0f;
          const float uy = pun[x] + pdun[x] - uc;
          const float vy = pvn[x] + pdvn[x] - vc;
          const float ws = edge[x] / std::sqrt(ux * ux + uy * uy + vx * vx + vy * vy + eps2);
          wxr[x] = x + 1 < w ? ws : 0.0f;
          wyr[x] = last_row ? 0.0f : ws;
        }
      }
    });
  }

  // SOR right-hand sides (constant during the sweeps) and inverse diagonals.
  void Coefficients(const Plane& u, const Plane& v) {
    const int w = u.width(), h = u.height();
    ForRows(h, w, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y) {
        const float *pwx = wx_.row(y), *pwy = wy_.row(y), *pwyu = wy_.row(y - 1);
        const float *pu = u.row(y), *puu = u.row(y - 1), *pud = u.row(y + 1);
        const float *pv = v.row(y), *pvu = v.row(y - 1), *pvd = v.row(y + 1);
        float *r1 = r1_.row(y), *r2 = r2_.row(y), *i1 = inv1_.row(y), *i2 = inv2_.row(y);
        for (int x = 0; x < w; ++x) {
          const float wl = pwx[x - 1], wr = pwx[x], wu = pwyu[x], wd = pwy[x];
          const float s = wl + wr + wu + wd;
          r1[x] = -r1[x] + wl * (pu[x - 1] - pu[x]) + wr * (pu[x + 1] - pu[x]) +
                  wu * (puu[x] - pu[x]) + wd * (pud[x] - pu[x]);
          r2[x] = -r2[x] + wl * (pv[x - 1] - pv[x]) + wr * (pv[x + 1] - pv[x]) +
                  wu * (pvu[x] - pv[x]) + wd * (pvd[x] - pv[x]);
          i1[x] = 1.0f / (i1[x] + s + 1e-9f);
          i2[x] = 1.0f / (i2[x] + s + 1e-9f);
        }
      }
    });
  }

  // One half-sweep of red-black SOR over the pixels with (x + y) % 2 == colour. Every pixel of
  // a row is computed (contiguous, vectorisable) and only that colour is kept; its neighbours
  // all have the other colour, which this half-sweep leaves untouched.
  void Sor(int colour) {
    const int w = du_.width(), h = du_.height();
    const float omega = float(o_.omega);
    ForRows(h, w, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y) {
        const int parity = (y + colour) & 1;
        const float *pwx = wx_.row(y), *pwy = wy_.row(y), *pwyu = wy_.row(y - 1);
        const float *r1 = r1_.row(y), *r2 = r2_.row(y), *a12 = a12_.row(y);
        const float *i1 = inv1_.row(y), *i2 = inv2_.row(y);
        float* pdu = du_.row(y);
        float* pdv = dv_.row(y);
        const float *pduu = du_.row(y - 1), *pdud = du_.row(y + 1);
        const float *pdvu = dv_.row(y - 1), *pdvd = dv_.row(y + 1);
#pragma GCC ivdep
        for (int x = 0; x < w; ++x) {
          const float wl = pwx[x - 1], wr = pwx[x], wu = pwyu[x], wd = pwy[x];
          const float nu = r1[x] + wl * pdu[x - 1] + wr * pdu[x + 1] + wu * pduu[x] + wd * pdud[x];
          const float nv = r2[x] + wl * pdv[x - 1] + wr * pdv[x + 1] + wu * pdvu[x] + wd * pdvd[x];
          const float du_old = pdu[x], dv_old = pdv[x];
          const float du_new = du_old + omega * (i1[x] * (nu - a12[x] * dv_old) - du_old);
          const float dv_new = dv_old + omega * (i2[x] * (nv - a12[x] * du_new) - dv_old);
          const bool keep = ((x + parity) & 1) != 0;
          pdu[x] = keep ? du_old : du_new;
          pdv[x] = keep ? dv_old : dv_new;
        }
      }
    });
  }

  const FlowOptions& o_;
  const int channels_;
  Plane du_, dv_, wx_, wy_, r1_, r2_, a12_, inv1_, inv2_;
  Plane j_[12];
};

cv::Mat Smooth(const cv::Mat& image, double sigma) {
  if (sigma <= 0) return image.clone();
  cv::Mat out;
  cv::GaussianBlur(image, out, {0, 0}, sigma, sigma, cv::BORDER_REPLICATE);
  return out;
}

void FillDerivativesAndEdges(Level& level, double alpha, double kappa) {
  Derivatives(level.a, &level.ax, &level.ay);
  Derivatives(level.b, &level.bx, &level.by);
  const int c = level.a.channels();
  level.edge.create(level.a.size(), CV_32F);
  for (int y = 0; y < level.a.rows; ++y) {
    const float* px = level.ax.ptr<float>(y);
    const float* py = level.ay.ptr<float>(y);
    float* e = level.edge.ptr<float>(y);
    for (int x = 0; x < level.a.cols; ++x) {
      float g2 = 0;
      for (int ch = 0; ch < c; ++ch) g2 += px[x * c + ch] * px[x * c + ch] + py[x * c + ch] * py[x * c + ch];
      e[x] = float(alpha * std::exp(-kappa * std::sqrt(g2 / c)));
    }
  }
}

void Resample(const cv::Mat& flow_component, Plane& out, double scale) {
  cv::Mat resized;
  cv::resize(flow_component, resized, {out.width(), out.height()}, 0, 0, cv::INTER_LINEAR);
  cv::Mat dst = out.mat();
  resized.convertTo(dst, CV_32F, scale);
}

}  // namespace

cv::Mat BroxFlow(const cv::Mat& a, const cv::Mat& b, const FlowOptions& options,
                 const cv::Mat& init, double coarsest_scale) {
  const int width = a.cols, height = a.rows;
  // Level sizes from the full resolution, so rounding does not drift.
  std::vector<cv::Size> sizes = {a.size()};
  for (int l = 1;; ++l) {
    const double scale = std::pow(options.eta, l);
    const cv::Size size(int(std::lround(width * scale)), int(std::lround(height * scale)));
    if (std::min(size.width, size.height) < options.min_size) break;
    if (!init.empty() && scale < coarsest_scale) break;
    sizes.push_back(size);
  }
  std::vector<Level> levels(sizes.size());
  levels[0].a = Smooth(a, options.sigma);
  levels[0].b = Smooth(b, options.sigma);
  // Anti-aliasing before each reduction (continuous scale-space step for factor eta).
  const double sigma_down = 0.6 * std::sqrt(1.0 / (options.eta * options.eta) - 1.0);
  for (size_t l = 1; l < sizes.size(); ++l) {
    cv::resize(Smooth(levels[l - 1].a, sigma_down), levels[l].a, sizes[l], 0, 0, cv::INTER_LINEAR);
    cv::resize(Smooth(levels[l - 1].b, sigma_down), levels[l].b, sizes[l], 0, 0, cv::INTER_LINEAR);
  }

  BroxSolver solver(options, a.channels());
  Plane u, v;
  cv::Mat u_prev, v_prev;
  for (int l = int(sizes.size()) - 1; l >= 0; --l) {
    Level& level = levels[l];
    FillDerivativesAndEdges(level, options.alpha, options.edge_kappa);
    u.Reset(sizes[l].width, sizes[l].height);
    v.Reset(sizes[l].width, sizes[l].height);
    if (l == int(sizes.size()) - 1) {
      if (!init.empty()) {
        cv::Mat parts[2];
        cv::split(init, parts);
        Resample(parts[0], u, double(sizes[l].width) / width);
        Resample(parts[1], v, double(sizes[l].height) / height);
      }
    } else {
      Resample(u_prev, u, double(sizes[l].width) / sizes[l + 1].width);
      Resample(v_prev, v, double(sizes[l].height) / sizes[l + 1].height);
    }
    solver.SolveLevel(level, u, v);
    u_prev = u.mat().clone();
    v_prev = v.mat().clone();
    level = Level();  // free the level's images
  }
  cv::Mat flow;
  cv::merge(std::vector<cv::Mat>{u_prev, v_prev}, flow);
  return flow;
}

}  // namespace meshcap::flow_internal

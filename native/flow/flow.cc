#include "flow/flow.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "flow/brox.h"
#include "util/error.h"

namespace meshcap {

namespace {

bool Fail(std::string* error, const std::string& message) {
  if (error) *error = message;
  return false;
}

bool Finite(double value) { return std::isfinite(value); }

// Throws for an unsupported type or non-finite float pixels.
void CheckImage(const cv::Mat& image, const char* name) {
  if (image.channels() != 1 && image.channels() != 3) {
    ThrowInvalid("ComputeFlow: image ", name, " has ", image.channels(),
                 " channels (expected 1 or 3)");
  }
  if (image.depth() == CV_8U) return;
  if (image.depth() == CV_32F) {
    if (!cv::checkRange(image)) ThrowInvalid("ComputeFlow: image ", name, " has non-finite values");
    return;
  }
  ThrowInvalid("ComputeFlow: image ", name, " must be 8-bit or 32-bit float (got depth ",
               image.depth(), ")");
}

// CV_32FC1 / CV_32FC3 in grey levels; throws for an unsupported type.
cv::Mat ToFloat(const cv::Mat& image, const char* name) {
  if (image.channels() != 1 && image.channels() != 3) {
    ThrowInvalid("ComputeFlow: image ", name, " has ", image.channels(),
                 " channels (expected 1 or 3)");
  }
  if (image.depth() == CV_8U) {
    cv::Mat out;
    image.convertTo(out, CV_32F);
    return out;
  }
  if (image.depth() == CV_32F) {
    if (!cv::checkRange(image)) ThrowInvalid("ComputeFlow: image ", name, " has non-finite values");
    return image.isContinuous() ? image : image.clone();
  }
  ThrowInvalid("ComputeFlow: image ", name, " must be 8-bit or 32-bit float (got depth ",
               image.depth(), ")");
}

// Grey of `image` at its own depth: a header on it for one channel, else into *scratch.
cv::Mat Grey(const cv::Mat& image, cv::Mat* scratch) {
  if (image.channels() == 1) return image;
  cv::cvtColor(image, *scratch, cv::COLOR_BGR2GRAY);
  return *scratch;
}

// DIS flow of the 8-bit grey images into *flow.
void DisFlow(const cv::Mat& a, const cv::Mat& b, const FlowOptions& o, cv::Mat* flow) {
  // One DIS per thread and preset, so its buffers are reused from one frame pair to the next.
  thread_local cv::Ptr<cv::DISOpticalFlow> cached[3];
  if (!cached[o.dis_preset]) cached[o.dis_preset] = cv::DISOpticalFlow::create(o.dis_preset);
  cv::Ptr<cv::DISOpticalFlow> dis = cached[o.dis_preset];
  const cv::Ptr<cv::DISOpticalFlow> defaults = cv::DISOpticalFlow::create(o.dis_preset);
  dis->setFinestScale(defaults->getFinestScale());
  dis->setPatchSize(defaults->getPatchSize());
  dis->setPatchStride(defaults->getPatchStride());
  dis->setGradientDescentIterations(defaults->getGradientDescentIterations());
  if (o.dis_finest_scale >= 0) dis->setFinestScale(o.dis_finest_scale);
  if (o.dis_patch_size > 0) dis->setPatchSize(o.dis_patch_size);
  if (o.dis_patch_stride > 0) dis->setPatchStride(o.dis_patch_stride);
  if (o.dis_gradient_iterations > 0) dis->setGradientDescentIterations(o.dis_gradient_iterations);
  dis->setVariationalRefinementIterations(o.dis_refinement_iterations);
  dis->setVariationalRefinementAlpha(float(o.dis_refinement_alpha));
  dis->setVariationalRefinementDelta(float(o.dis_refinement_delta));
  dis->setVariationalRefinementGamma(float(o.dis_refinement_gamma));
  // DIS starts from a flow of the right size and type that it is given: give it none.
  flow->release();
  dis->calc(a, b, *flow);
}

// kFast: DIS on 8-bit grey, then the kBrox refinement (grey or colour), whose pyramid is built
// while DIS runs.
cv::Mat FastFlow(const cv::Mat& a, const cv::Mat& b, const FlowOptions& options) {
  // Per-thread scratch: every fresh page costs a fault, a visible share of a 10 ms flow.
  thread_local cv::Mat grey_a, grey_b, bytes_a, bytes_b;
  const cv::Mat ga = Grey(a, &grey_a), gb = Grey(b, &grey_b);
  cv::Mat ba = ga, bb = gb;
  if (ga.depth() != CV_8U) {
    ga.convertTo(bytes_a, CV_8U);
    gb.convertTo(bytes_b, CV_8U);
    ba = bytes_a;
    bb = bytes_b;
  }
  if (options.fast_brox_warps == 0) {
    cv::Mat initial;
    DisFlow(ba, bb, options, &initial);
    cv::Mat out = flow_internal::PooledFlow(a.size());
    initial.copyTo(out);
    return out;
  }
  FlowOptions refine = options;
  refine.outer_iterations = options.fast_brox_warps;
  refine.inner_iterations = 1;
  refine.sor_iterations = options.fast_brox_sor_iterations;
  refine.median_size = 0;
  refine.alpha = options.fast_brox_alpha;
  refine.eta = options.fast_brox_eta;
  refine.omega = options.fast_brox_omega;
  const auto dis = [&] {
    cv::Mat initial;
    DisFlow(ba, bb, options, &initial);
    return initial;
  };
  const bool colour = options.fast_brox_colour;
  return flow_internal::BroxRefine(colour ? a : ga, colour ? b : gb, refine, dis,
                                   options.fast_brox_coarsest,
                                   options.fast_brox_coarse_sor_iterations,
                                   options.fast_split_overlap);
}

}  // namespace

const char* FlowBackendName(FlowBackend backend) {
  return backend == FlowBackend::kBrox ? "brox" : "fast";
}

FlowBackend ParseFlowBackend(const std::string& name) {
  if (name == "brox") return FlowBackend::kBrox;
  if (name == "fast") return FlowBackend::kFast;
  ThrowInvalid("flow backend '", name, "' is not one of: brox, fast");
}

namespace {

// The numeric fields by name: the one list --set, the Python keywords and FlowOptionValues use.
struct FlowFields {
  std::vector<std::pair<const char*, double FlowOptions::*>> reals = {
      {"alpha", &FlowOptions::alpha},
      {"gamma", &FlowOptions::gamma},
      {"eta", &FlowOptions::eta},
      {"omega", &FlowOptions::omega},
      {"epsilon", &FlowOptions::epsilon},
      {"sigma", &FlowOptions::sigma},
      {"zeta", &FlowOptions::zeta},
      {"edge_kappa", &FlowOptions::edge_kappa},
      {"dis_refinement_alpha", &FlowOptions::dis_refinement_alpha},
      {"dis_refinement_delta", &FlowOptions::dis_refinement_delta},
      {"dis_refinement_gamma", &FlowOptions::dis_refinement_gamma},
      {"fast_brox_coarsest", &FlowOptions::fast_brox_coarsest},
      {"fast_brox_alpha", &FlowOptions::fast_brox_alpha},
      {"fast_brox_eta", &FlowOptions::fast_brox_eta},
      {"fast_brox_omega", &FlowOptions::fast_brox_omega},
  };
  std::vector<std::pair<const char*, int FlowOptions::*>> ints = {
      {"min_size", &FlowOptions::min_size},
      {"outer_iterations", &FlowOptions::outer_iterations},
      {"inner_iterations", &FlowOptions::inner_iterations},
      {"sor_iterations", &FlowOptions::sor_iterations},
      {"median_size", &FlowOptions::median_size},
      {"dis_preset", &FlowOptions::dis_preset},
      {"dis_finest_scale", &FlowOptions::dis_finest_scale},
      {"dis_patch_size", &FlowOptions::dis_patch_size},
      {"dis_patch_stride", &FlowOptions::dis_patch_stride},
      {"dis_gradient_iterations", &FlowOptions::dis_gradient_iterations},
      {"dis_refinement_iterations", &FlowOptions::dis_refinement_iterations},
      {"fast_brox_warps", &FlowOptions::fast_brox_warps},
      {"fast_brox_sor_iterations", &FlowOptions::fast_brox_sor_iterations},
      {"fast_brox_coarse_sor_iterations", &FlowOptions::fast_brox_coarse_sor_iterations},
      {"fast_split_overlap", &FlowOptions::fast_split_overlap},
  };
};

const FlowFields& Fields() {
  static const FlowFields fields;
  return fields;
}

}  // namespace

std::vector<std::pair<std::string, double>> FlowOptionValues(const FlowOptions& o) {
  std::vector<std::pair<std::string, double>> values;
  for (const auto& [name, field] : Fields().reals) values.emplace_back(name, o.*field);
  for (const auto& [name, field] : Fields().ints) values.emplace_back(name, o.*field);
  values.emplace_back("fast_brox_colour", o.fast_brox_colour ? 1 : 0);
  return values;
}

void SetFlowOption(FlowOptions* o, const std::string& name, double value) {
  if (name == "fast_brox_colour") {
    if (value != 0 && value != 1) ThrowInvalid("FlowOptions.fast_brox_colour must be 0 or 1");
    o->fast_brox_colour = value != 0;
    return;
  }
  for (const auto& [field, target] : Fields().reals) {
    if (name == field) {
      o->*target = value;
      return;
    }
  }
  for (const auto& [field, target] : Fields().ints) {
    if (name == field) {
      if (!(std::fabs(value) < 1e9) || value != std::floor(value)) {
        ThrowInvalid("FlowOptions.", name, " must be an integer (got ", value, ")");
      }
      o->*target = int(value);
      return;
    }
  }
  std::string names;
  for (const auto& [field, value] : FlowOptionValues(FlowOptions()))
    names += (names.empty() ? "" : ", ") + field;
  ThrowInvalid("FlowOptions has no numeric field '", name, "' (the fields: ", names, ")");
}

bool FlowOptions::Check(std::string* error) const {
  for (const auto& [value, field] : {std::pair{alpha, "alpha"},
                                     {gamma, "gamma"},
                                     {eta, "eta"},
                                     {omega, "omega"},
                                     {epsilon, "epsilon"},
                                     {sigma, "sigma"},
                                     {zeta, "zeta"},
                                     {edge_kappa, "edge_kappa"},
                                     {dis_refinement_alpha, "dis_refinement_alpha"},
                                     {dis_refinement_delta, "dis_refinement_delta"},
                                     {dis_refinement_gamma, "dis_refinement_gamma"},
                                     {fast_brox_coarsest, "fast_brox_coarsest"},
                                     {fast_brox_alpha, "fast_brox_alpha"},
                                     {fast_brox_eta, "fast_brox_eta"},
                                     {fast_brox_omega, "fast_brox_omega"}}) {
    if (!Finite(value)) return Fail(error, Concat("FlowOptions.", field, " is not finite"));
  }
  if (backend != FlowBackend::kBrox && backend != FlowBackend::kFast) {
    return Fail(error, "FlowOptions.backend is not a FlowBackend");
  }
  if (alpha <= 0) return Fail(error, Concat("FlowOptions.alpha must be > 0 (got ", alpha, ")"));
  if (gamma < 0) return Fail(error, Concat("FlowOptions.gamma must be >= 0 (got ", gamma, ")"));
  if (!(eta > 0.5 && eta < 1)) {
    return Fail(error, Concat("FlowOptions.eta must be in (0.5, 1) (got ", eta, ")"));
  }
  if (min_size < 4)
    return Fail(error, Concat("FlowOptions.min_size must be >= 4 (got ", min_size, ")"));
  if (outer_iterations < 1 || inner_iterations < 1 || sor_iterations < 1) {
    return Fail(error,
                "FlowOptions.outer_iterations, inner_iterations and sor_iterations must "
                "be >= 1");
  }
  if (!(omega > 0 && omega < 2)) {
    return Fail(error, Concat("FlowOptions.omega must be in (0, 2) (got ", omega, ")"));
  }
  if (epsilon <= 0)
    return Fail(error, Concat("FlowOptions.epsilon must be > 0 (got ", epsilon, ")"));
  if (sigma < 0) return Fail(error, Concat("FlowOptions.sigma must be >= 0 (got ", sigma, ")"));
  if (zeta < 0) return Fail(error, Concat("FlowOptions.zeta must be >= 0 (got ", zeta, ")"));
  if (edge_kappa < 0) {
    return Fail(error, Concat("FlowOptions.edge_kappa must be >= 0 (got ", edge_kappa, ")"));
  }
  if (median_size != 0 && median_size != 3 && median_size != 5) {
    return Fail(error, Concat("FlowOptions.median_size must be 0, 3 or 5 (got ", median_size, ")"));
  }
  if (dis_preset < 0 || dis_preset > 2) {
    return Fail(error, Concat("FlowOptions.dis_preset must be 0, 1 or 2 (got ", dis_preset, ")"));
  }
  if (dis_finest_scale < -1 || dis_finest_scale > 10) {
    return Fail(error, Concat("FlowOptions.dis_finest_scale must be in -1..10 (got ",
                              dis_finest_scale, ")"));
  }
  if (dis_patch_size == 0 || dis_patch_size < -1 || dis_patch_stride == 0 ||
      dis_patch_stride < -1 || dis_gradient_iterations == 0 || dis_gradient_iterations < -1) {
    return Fail(error,
                "FlowOptions.dis_patch_size, dis_patch_stride and dis_gradient_iterations "
                "must be > 0 or -1 (preset)");
  }
  if (dis_patch_size > 0 && dis_patch_stride > dis_patch_size) {
    return Fail(error, "FlowOptions.dis_patch_stride must not exceed dis_patch_size");
  }
  if (fast_brox_warps < 0 || fast_brox_sor_iterations < 1 || fast_brox_coarse_sor_iterations < 1) {
    return Fail(error,
                "FlowOptions.fast_brox_warps must be >= 0, fast_brox_sor_iterations and "
                "fast_brox_coarse_sor_iterations >= 1");
  }
  if (fast_split_overlap < 0) {
    return Fail(error, Concat("FlowOptions.fast_split_overlap must be >= 0 (got ",
                              fast_split_overlap, ")"));
  }
  if (!(fast_brox_coarsest > 0 && fast_brox_coarsest <= 1)) {
    return Fail(error, Concat("FlowOptions.fast_brox_coarsest must be in (0, 1] (got ",
                              fast_brox_coarsest, ")"));
  }
  if (fast_brox_alpha <= 0) {
    return Fail(error,
                Concat("FlowOptions.fast_brox_alpha must be > 0 (got ", fast_brox_alpha, ")"));
  }
  if (!(fast_brox_eta > 0.5 && fast_brox_eta < 1)) {
    return Fail(error,
                Concat("FlowOptions.fast_brox_eta must be in (0.5, 1) (got ", fast_brox_eta, ")"));
  }
  if (!(fast_brox_omega > 0 && fast_brox_omega < 2)) {
    return Fail(
        error, Concat("FlowOptions.fast_brox_omega must be in (0, 2) (got ", fast_brox_omega, ")"));
  }
  if (dis_refinement_iterations < 0) {
    return Fail(error, "FlowOptions.dis_refinement_iterations must be >= 0");
  }
  if (dis_refinement_alpha < 0 || dis_refinement_delta < 0 || dis_refinement_gamma < 0) {
    return Fail(error, "FlowOptions.dis_refinement_alpha/delta/gamma must be >= 0");
  }
  return true;
}

cv::Mat SubjectOnly(const cv::Mat& image, const cv::Mat& silhouette) {
  if (silhouette.type() != CV_8UC1 || silhouette.size() != image.size())
    ThrowInvalid("SubjectOnly: the silhouette must be CV_8UC1 of the image's size (", image.cols,
                 " x ", image.rows, "), got ", silhouette.cols, " x ", silhouette.rows);
  cv::Mat out = image.clone();
  out.setTo(cv::Scalar::all(128), silhouette == 0);
  return out;
}

cv::Mat ComputeFlow(const cv::Mat& a, const cv::Mat& b, const FlowOptions& options) {
  std::string error;
  if (!options.Check(&error)) ThrowInvalid("ComputeFlow: ", error);
  if (a.empty() || b.empty())
    ThrowInvalid("ComputeFlow: image ", a.empty() ? "a" : "b", " is empty");
  if (a.size() != b.size()) {
    ThrowInvalid("ComputeFlow: images differ in size (a ", a.cols, "x", a.rows, ", b ", b.cols, "x",
                 b.rows, ")");
  }
  if (a.type() != b.type()) ThrowInvalid("ComputeFlow: images differ in type");
  if (a.cols < 2 || a.rows < 2) ThrowInvalid("ComputeFlow: images must be at least 2x2 pixels");
  CheckImage(a, "a");
  CheckImage(b, "b");
  // DIS needs a few patches per side; tiny images go to the Brox solver instead.
  constexpr int kMinDisSide = 16;
  if (options.backend == FlowBackend::kFast && std::min(a.cols, a.rows) >= kMinDisSide) {
    return FastFlow(a, b, options);
  }
  return flow_internal::BroxFlow(a, b, options);
}

bool FlowValidityOptions::Check(std::string* error) const {
  if (!(max_fb_error >= 0 && Finite(max_fb_error))) {
    return Fail(error, "FlowValidityOptions.max_fb_error must be finite and >= 0");
  }
  if (!(max_warp_error >= 0 && Finite(max_warp_error))) {
    return Fail(error, "FlowValidityOptions.max_warp_error must be finite and >= 0");
  }
  return true;
}

cv::Mat FlowValidityMask(const cv::Mat& forward, const cv::Mat& backward, const cv::Mat& a,
                         const cv::Mat& b, const FlowValidityOptions& options,
                         const cv::Mat& silhouette_b) {
  std::string error;
  if (!options.Check(&error)) ThrowInvalid("FlowValidityMask: ", error);
  if (forward.empty() || forward.type() != CV_32FC2 || backward.type() != CV_32FC2) {
    ThrowInvalid("FlowValidityMask: forward and backward flow must be non-empty CV_32FC2");
  }
  const cv::Size size = forward.size();
  if (backward.size() != size || a.size() != size || b.size() != size) {
    ThrowInvalid("FlowValidityMask: forward flow, backward flow, a and b must have one size");
  }
  if (a.type() != b.type()) ThrowInvalid("FlowValidityMask: a and b differ in type");
  if (!silhouette_b.empty() && (silhouette_b.size() != size || silhouette_b.type() != CV_8UC1)) {
    ThrowInvalid("FlowValidityMask: silhouette_b must be CV_8UC1 of the images' size");
  }
  const cv::Mat fa = ToFloat(a, "a"), fb = ToFloat(b, "b");
  const int c = fa.channels(), w = size.width, h = size.height;
  // Bilinear samples of b and the backward flow at x + u(x).
  cv::Mat map(size, CV_32FC2);
  for (int y = 0; y < h; ++y) {
    const cv::Vec2f* f = forward.ptr<cv::Vec2f>(y);
    cv::Vec2f* m = map.ptr<cv::Vec2f>(y);
    for (int x = 0; x < w; ++x) m[x] = {x + f[x][0], y + f[x][1]};
  }
  cv::Mat b_at, back_at;
  cv::remap(fb, b_at, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cv::remap(backward, back_at, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cv::Mat valid(size, CV_8U);
  const float max_fb2 = float(options.max_fb_error * options.max_fb_error);
  const float max_warp = float(options.max_warp_error);
  for (int y = 0; y < h; ++y) {
    const cv::Vec2f* f = forward.ptr<cv::Vec2f>(y);
    const cv::Vec2f* m = map.ptr<cv::Vec2f>(y);
    const cv::Vec2f* back = back_at.ptr<cv::Vec2f>(y);
    const float* pa = fa.ptr<float>(y);
    const float* pb = b_at.ptr<float>(y);
    uchar* out = valid.ptr<uchar>(y);
    for (int x = 0; x < w; ++x) {
      out[x] = 0;
      const float tx = m[x][0], ty = m[x][1];
      if (!std::isfinite(f[x][0]) || !std::isfinite(f[x][1])) continue;
      if (tx < 0 || ty < 0 || tx > w - 1 || ty > h - 1) continue;
      if (!silhouette_b.empty() &&
          silhouette_b.at<uchar>(int(std::lround(ty)), int(std::lround(tx))) == 0) {
        continue;
      }
      const float ex = f[x][0] + back[x][0], ey = f[x][1] + back[x][1];
      if (!(ex * ex + ey * ey <= max_fb2)) continue;
      bool match = true;
      for (int ch = 0; ch < c; ++ch)
        match &= std::fabs(pa[x * c + ch] - pb[x * c + ch]) <= max_warp;
      if (match) out[x] = 255;
    }
  }
  return valid;
}

}  // namespace meshcap

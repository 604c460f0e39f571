#include "silhouette/silhouette.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <functional>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "silhouette/multiview.h"
#include "util/error.h"

namespace meshcap {

bool SilhouetteOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = "SilhouetteOptions." + message;
    return false;
  };
  if (!(blur_sigma >= 0 && blur_sigma <= 20)) return fail("blur_sigma must be in [0, 20] pixels");
  if (!(min_difference >= 0 && min_difference < 442))
    return fail("min_difference must be in [0, 442) (8-bit BGR distance)");
  if (!(chroma_threshold > 0 && chroma_threshold < 2))
    return fail("chroma_threshold must be in (0, 2)");
  if (!(shadow_min_brightness >= 0 && shadow_min_brightness <= 1))
    return fail("shadow_min_brightness must be in [0, 1]");
  if (!(highlight_max_brightness >= 1))
    return fail("highlight_max_brightness must be >= 1");
  if (open_radius < 0 || open_radius > 50) return fail("open_radius must be in [0, 50] pixels");
  if (close_radius < 0 || close_radius > 50)
    return fail("close_radius must be in [0, 50] pixels");
  if (!(min_component_fraction >= 0 && min_component_fraction <= 1))
    return fail("min_component_fraction must be in [0, 1]");
  if (!(min_component_area >= 0 && min_component_area < 1))
    return fail("min_component_area must be in [0, 1)");
  if (!(max_hole_fraction >= 0)) return fail("max_hole_fraction must be >= 0");
  if (!(min_silhouette_area >= 0 && min_silhouette_area < 1))
    return fail("min_silhouette_area must be in [0, 1)");
  if (boundary_band < 0 || boundary_band > 20)
    return fail("boundary_band must be in [0, 20] pixels");
  if (!(boundary_alpha > 0 && boundary_alpha < 1)) return fail("boundary_alpha must be in (0, 1)");
  if (!(averaged_chroma_threshold >= 0 && averaged_chroma_threshold < 2))
    return fail("averaged_chroma_threshold must be in [0, 2)");
  if (!(outline_sigma >= 0 && outline_sigma <= 20))
    return fail("outline_sigma must be in [0, 20] pixels");
  if (!(multiview_depth >= 0 && multiview_depth <= 10))
    return fail("multiview_depth must be in [0, 10] metres");
  if (!(multiview_band > 0 && multiview_band <= 1)) return fail("multiview_band must be in (0, 1]");
  if (!(outline_level > 0 && outline_level < 1)) return fail("outline_level must be in (0, 1)");
  if (boundary_window < 1 || boundary_window > 50)
    return fail("boundary_window must be in [1, 50] pixels");
  if (background_samples < 3 || background_samples > 255)
    return fail("background_samples must be in [3, 255]");
  if (background_refine_passes < 0 || background_refine_passes > 5)
    return fail("background_refine_passes must be in [0, 5]");
  if (!(background_quantile >= 0 && background_quantile <= 1))
    return fail("background_quantile must be in [0, 1]");
  if (!(background_min_free >= 0 && background_min_free <= 1))
    return fail("background_min_free must be in [0, 1]");
  if (background_refine_dilation < 0 || background_refine_dilation > 50)
    return fail("background_refine_dilation must be in [0, 50] pixels");
  return true;
}

namespace {

int ScaledRadius(int radius, const cv::Size& size, const SilhouetteOptions& options) {
  if (!options.scale_with_resolution || radius == 0) return radius;
  const double scale = std::max(size.width, size.height) / 320.0;
  return std::max(1, static_cast<int>(std::lround(radius * scale)));
}

// Per-thread work buffers: fresh megabyte-sized Mats on every call cost more in page faults
// than the work itself at 1004x1004.
struct Scratch {
  cv::Mat raw, labels, stats, centroids, morph;
  cv::Mat outer, inner, colour, sum_colour, sum_weight;
  cv::Mat closed, small, small_clean, small_band, band;
  cv::Mat averaged_colour, averaged_found;
};
Scratch& ThreadScratch() {
  thread_local Scratch scratch;
  return scratch;
}

cv::Mat Disk(int radius) {
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
}

cv::Mat Blurred(const cv::Mat& image, double sigma) {
  if (sigma <= 0) return image;
  cv::Mat out;
  cv::GaussianBlur(image, out, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
  return out;
}

void CheckFrame(const cv::Mat& frame, const char* what) {
  if (frame.empty() || frame.type() != CV_8UC3)
    ThrowInvalid(what, ": expected a CV_8UC3 (BGR) image");
}

// Reduction factor of the averaged chromaticity test: images are reduced to about 320 pixels.
int AveragingFactor(const cv::Size& size, const SilhouetteOptions& options) {
  return options.scale_with_resolution ? std::max(1, std::max(size.width, size.height) / 320) : 1;
}

// Colour averaged over factor x factor blocks, then over 3x3 of those (CV_32FC3). The blocks
// tile the image's top left (width / factor by height / factor blocks): an integer reduction
// is OpenCV's fast path, several times faster than a fractional one.
void AveragedColour(const cv::Mat& image, int factor, cv::Mat* out) {
  cv::Mat reduced;
  if (factor > 1) {
    const cv::Size small(image.cols / factor, image.rows / factor);
    cv::resize(image(cv::Rect(0, 0, small.width * factor, small.height * factor)), reduced, small,
               0, 0, cv::INTER_AREA);
  } else {
    reduced = image;
  }
  reduced.convertTo(*out, CV_32F);
  cv::boxFilter(*out, *out, CV_32F, cv::Size(3, 3), cv::Point(-1, -1), true,
                cv::BORDER_REPLICATE);
}

}  // namespace

BackgroundModel MakeBackgroundModel(const cv::Mat& plate, const SilhouetteOptions& options) {
  CheckFrame(plate, "background plate");
  BackgroundModel model;
  cv::Mat blurred = Blurred(plate, options.blur_sigma);
  blurred.convertTo(model.colour, CV_32FC3);
  model.inv_norm2.create(plate.size(), CV_32F);
  for (int y = 0; y < plate.rows; ++y) {
    const cv::Vec3f* b = model.colour.ptr<cv::Vec3f>(y);
    float* inv = model.inv_norm2.ptr<float>(y);
    for (int x = 0; x < plate.cols; ++x) inv[x] = 1.0f / std::max(b[x].dot(b[x]), 1.0f);
  }
  if (options.averaged_chroma_threshold > 0) {
    AveragedColour(blurred, AveragingFactor(plate.size(), options), &model.averaged);
    model.averaged_inv_norm2.create(model.averaged.size(), CV_32F);
    for (int y = 0; y < model.averaged.rows; ++y) {
      const cv::Vec3f* b = model.averaged.ptr<cv::Vec3f>(y);
      float* inv = model.averaged_inv_norm2.ptr<float>(y);
      for (int x = 0; x < model.averaged.cols; ++x) inv[x] = 1.0f / std::max(b[x].dot(b[x]), 1.0f);
    }
  }
  return model;
}

cv::Mat TemporalMedian(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& exclude,
                       const cv::Mat& fallback) {
  return TemporalQuantile(frames, exclude, fallback, 0.5);
}

cv::Mat TemporalQuantile(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& exclude,
                         const cv::Mat& fallback, double quantile) {
  if (frames.empty()) ThrowInvalid("TemporalMedian: no frames");
  if (!(quantile >= 0 && quantile <= 1)) ThrowInvalid("TemporalQuantile: quantile not in [0, 1]");
  const cv::Size size = frames.front().size();
  for (const cv::Mat& frame : frames) {
    CheckFrame(frame, "TemporalMedian frame");
    if (frame.size() != size) ThrowInvalid("TemporalMedian: frames of different sizes");
  }
  if (!exclude.empty() && exclude.size() != frames.size())
    ThrowInvalid("TemporalMedian: ", exclude.size(), " exclusion masks for ", frames.size(),
                 " frames");
  const int n = static_cast<int>(frames.size());
  cv::Mat out(size, CV_8UC3);
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    std::vector<uchar> values[3];
    for (auto& v : values) v.reserve(n);
    std::vector<const cv::Vec3b*> f(n);
    std::vector<const uchar*> e(n, nullptr);
    for (int y = rows.start; y < rows.end; ++y) {
      for (int i = 0; i < n; ++i) {
        f[i] = frames[i].ptr<cv::Vec3b>(y);
        if (!exclude.empty() && !exclude[i].empty()) e[i] = exclude[i].ptr<uchar>(y);
      }
      cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
      const cv::Vec3b* fb = fallback.empty() ? nullptr : fallback.ptr<cv::Vec3b>(y);
      for (int x = 0; x < size.width; ++x) {
        for (auto& v : values) v.clear();
        for (int i = 0; i < n; ++i) {
          if (e[i] && e[i][x]) continue;
          for (int c = 0; c < 3; ++c) values[c].push_back(f[i][x][c]);
        }
        if (values[0].empty()) {
          if (fb) {
            o[x] = fb[x];
            continue;
          }
          for (int i = 0; i < n; ++i)
            for (int c = 0; c < 3; ++c) values[c].push_back(f[i][x][c]);
        }
        for (int c = 0; c < 3; ++c) {
          auto middle = values[c].begin() +
                        std::min(values[c].size() - 1,
                                 static_cast<size_t>(quantile * values[c].size()));
          std::nth_element(values[c].begin(), middle, values[c].end());
          o[x][c] = *middle;
        }
      }
    }
  });
  return out;
}

namespace {

// The colour model at one pixel against its background colour b (3 floats), inv = 1 / |B|^2:
// the squared difference |I - B|^2, the brightness ratio a = (I . B) / |B|^2 and the squared
// chromaticity distortion |I - aB|^2 / |B|^2 = (|I|^2 - a (I . B)) / |B|^2.
struct ColourDistortion {
  float diff2, a, chroma2;
};
inline ColourDistortion Distortion(float i0, float i1, float i2, const float* b, float inv) {
  const float d0 = i0 - b[0], d1 = i1 - b[1], d2 = i2 - b[2];
  const float dot = i0 * b[0] + i1 * b[1] + i2 * b[2];
  const float a = dot * inv;
  return {d0 * d0 + d1 * d1 + d2 * d2, a, (i0 * i0 + i1 * i1 + i2 * i2 - a * dot) * inv};
}

// The chromaticity test again on colours averaged over 3x3 pixels at 320 (3x3 blocks of
// factor x factor pixels above; SilhouetteOptions::averaged_chroma_threshold); its
// detections, eroded by a block (the averaging spreads them outward), are added to `raw`.
void AddAveragedChroma(const cv::Mat& frame, const BackgroundModel& background,
                       const SilhouetteOptions& options, cv::Mat* raw) {
  Scratch& scratch = ThreadScratch();
  const int factor = AveragingFactor(frame.size(), options);
  AveragedColour(frame, factor, &scratch.averaged_colour);
  const cv::Mat& avg = scratch.averaged_colour;
  if (avg.size() != background.averaged.size())
    ThrowInvalid("AddAveragedChroma: background model built for another size");
  const float min_d2 = static_cast<float>(0.25 * options.min_difference * options.min_difference);
  const float chroma2 =
      static_cast<float>(options.averaged_chroma_threshold * options.averaged_chroma_threshold);
  const float a_max = static_cast<float>(1.0 + 1.5 * options.averaged_chroma_threshold);
  cv::Mat& found = scratch.averaged_found;
  found.create(avg.size(), CV_8U);
  for (int y = 0; y < avg.rows; ++y) {
    const float* in = avg.ptr<float>(y);
    const float* b = background.averaged.ptr<float>(y);
    const float* inv = background.averaged_inv_norm2.ptr<float>(y);
    uchar* out = found.ptr<uchar>(y);
    for (int x = 0; x < avg.cols; ++x) {
      const ColourDistortion c =
          Distortion(in[3 * x], in[3 * x + 1], in[3 * x + 2], b + 3 * x, inv[x]);
      out[x] = c.diff2 >= min_d2 && (c.chroma2 > chroma2 || c.a > a_max) ? 255 : 0;
    }
  }
  cv::erode(found, found, Disk(1));
  if (cv::countNonZero(found) == 0) return;
  if (factor == 1) {
    *raw |= found;
    return;
  }
  // Few detections: set their blocks directly rather than enlarging the whole mask.
  for (int y = 0; y < found.rows; ++y) {
    const uchar* f = found.ptr<uchar>(y);
    for (int x = 0; x < found.cols; ++x) {
      if (!f[x]) continue;
      for (int dy = 0; dy < factor; ++dy)
        std::memset(raw->ptr<uchar>(y * factor + dy) + x * factor, 255, factor);
    }
  }
}

void ClassifyInto(const cv::Mat& frame, const BackgroundModel& background,
                  const SilhouetteOptions& options, cv::Mat* out) {
  CheckFrame(frame, "frame");
  if (frame.size() != background.colour.size())
    ThrowInvalid("frame is ", frame.cols, "x", frame.rows, " but its background is ",
                 background.colour.cols, "x", background.colour.rows);
  const cv::Mat blurred = Blurred(frame, options.blur_sigma);
  out->create(frame.size(), CV_8U);
  cv::Mat& raw = *out;
  const float min_d2 = static_cast<float>(options.min_difference * options.min_difference);
  const float chroma2 = static_cast<float>(options.chroma_threshold * options.chroma_threshold);
  const float a_min = static_cast<float>(options.shadow_min_brightness);
  const float a_max = static_cast<float>(options.highlight_max_brightness);
  cv::parallel_for_(cv::Range(0, frame.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const uchar* in = blurred.ptr<uchar>(y);
      const float* b = background.colour.ptr<float>(y);
      const float* inv = background.inv_norm2.ptr<float>(y);
      uchar* out = raw.ptr<uchar>(y);
      for (int x = 0; x < frame.cols; ++x) {
        const ColourDistortion c =
          Distortion(in[3 * x], in[3 * x + 1], in[3 * x + 2], b + 3 * x, inv[x]);
        const bool subject = c.diff2 >= min_d2 && (c.chroma2 > chroma2 || c.a < a_min || c.a > a_max);
        out[x] = subject ? 255 : 0;
      }
    }
  });
  if (!background.estimated && options.averaged_chroma_threshold > 0 &&
      !background.averaged.empty())
    AddAveragedChroma(frame, background, options, &raw);
}

// CleanSilhouette into `mask` (which may be `raw` itself).
void CleanInto(const cv::Mat& raw, const SilhouetteOptions& options, cv::Mat* mask);

}  // namespace

cv::Mat ClassifyPixels(const cv::Mat& frame, const BackgroundModel& background,
                       const SilhouetteOptions& options) {
  cv::Mat raw;
  ClassifyInto(frame, background, options, &raw);
  return raw;
}

namespace {
void CleanReduced(const cv::Mat& raw, const SilhouetteOptions& options, cv::Mat* mask);
}  // namespace

cv::Mat CleanSilhouette(const cv::Mat& raw, const SilhouetteOptions& options) {
  if (raw.empty() || raw.type() != CV_8U) ThrowInvalid("CleanSilhouette: expected a CV_8U mask");
  cv::Mat mask;
  CleanReduced(raw, options, &mask);
  return mask;
}

namespace {

void CleanInto(const cv::Mat& raw, const SilhouetteOptions& options, cv::Mat* out) {
  if (raw.empty() || raw.type() != CV_8U) ThrowInvalid("CleanSilhouette: expected a CV_8U mask");
  const cv::Size size = raw.size();
  const double image_area = static_cast<double>(size.area());
  Scratch& scratch = ThreadScratch();
  if (out->data != raw.data) raw.copyTo(*out);
  cv::Mat& mask = *out;
  const int open_radius = ScaledRadius(options.open_radius, size, options);
  const int close_radius = ScaledRadius(options.close_radius, size, options);
  if (open_radius > 0) {
    cv::morphologyEx(mask, scratch.morph, cv::MORPH_OPEN, Disk(open_radius));
    scratch.morph.copyTo(mask);
  }
  if (close_radius > 0) {
    cv::morphologyEx(mask, scratch.morph, cv::MORPH_CLOSE, Disk(close_radius), cv::Point(-1, -1),
                     1, cv::BORDER_CONSTANT, cv::Scalar(0));
    scratch.morph.copyTo(mask);
  }

  // Keep the largest component and any other large enough.
  cv::Mat& labels = scratch.labels;
  cv::Mat& stats = scratch.stats;
  cv::Mat& centroids = scratch.centroids;
  const int count = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  int largest_area = 0;
  for (int i = 1; i < count; ++i)
    largest_area = std::max(largest_area, stats.at<int>(i, cv::CC_STAT_AREA));
  const double keep_area = std::max(options.min_component_fraction * largest_area,
                                    options.min_component_area * image_area);
  std::vector<uchar> keep(count, 0);
  double subject_area = 0;
  for (int i = 1; i < count; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area == largest_area || area >= keep_area) {
      keep[i] = 255;
      subject_area += area;
    }
  }
  if (subject_area < options.min_silhouette_area * image_area || subject_area == 0) {
    mask.setTo(0);
    return;
  }
  for (int y = 0; y < size.height; ++y) {
    const int* l = labels.ptr<int>(y);
    uchar* m = mask.ptr<uchar>(y);
    for (int x = 0; x < size.width; ++x) m[x] = keep[l[x]];
  }

  // Fill holes: background components that do not touch the border and are small. Only the
  // subject's box (grown by a pixel, so that all outside background is one component) matters.
  if (options.max_hole_fraction > 0) {
    cv::Rect box = cv::boundingRect(mask);
    box = cv::Rect(box.x - 1, box.y - 1, box.width + 2, box.height + 2) &
          cv::Rect(0, 0, size.width, size.height);
    const cv::Size roi_size = box.size();
    cv::Mat roi = mask(box);
    cv::bitwise_not(roi, scratch.morph);
    const int holes = cv::connectedComponentsWithStats(scratch.morph, labels, stats, centroids, 4,
                                                       CV_32S);
    std::vector<uchar> fill(holes, 0);
    bool any = false;
    for (int i = 1; i < holes; ++i) {
      const int left = stats.at<int>(i, cv::CC_STAT_LEFT), top = stats.at<int>(i, cv::CC_STAT_TOP);
      const int right = left + stats.at<int>(i, cv::CC_STAT_WIDTH);
      const int bottom = top + stats.at<int>(i, cv::CC_STAT_HEIGHT);
      const bool border =
          left == 0 || top == 0 || right == roi_size.width || bottom == roi_size.height;
      if (!border && stats.at<int>(i, cv::CC_STAT_AREA) < options.max_hole_fraction * subject_area)
        fill[i] = any = true;
    }
    if (any) {
      for (int y = 0; y < roi_size.height; ++y) {
        const int* l = labels.ptr<int>(y);
        uchar* m = roi.ptr<uchar>(y);
        for (int x = 0; x < roi_size.width; ++x)
          if (fill[l[x]]) m[x] = 255;
      }
    }
  }
}

}  // namespace

void RefineBoundary(const cv::Mat& frame, const BackgroundModel& background,
                    const SilhouetteOptions& options, cv::Mat* mask) {
  CheckFrame(frame, "RefineBoundary frame");
  if (mask->size() != frame.size() || mask->type() != CV_8U ||
      background.colour.size() != frame.size())
    ThrowInvalid("RefineBoundary: mask, frame and background differ in size or type");
  const int band = ScaledRadius(options.boundary_band, frame.size(), options);
  if (band == 0 || cv::countNonZero(*mask) == 0) return;
  const int window = ScaledRadius(options.boundary_window, frame.size(), options);
  // Work inside the subject's bounding box (plus margins): the rest of the image is unaffected.
  const int margin = band + window + 1;
  cv::Rect box = cv::boundingRect(*mask);
  box = cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin,
                 box.height + 2 * margin) &
        cv::Rect(0, 0, frame.cols, frame.rows);
  cv::Mat roi = (*mask)(box);
  Scratch& scratch = ThreadScratch();
  cv::Mat &outer = scratch.outer, &inner = scratch.inner;
  cv::dilate(roi, outer, Disk(band));
  cv::erode(roi, inner, Disk(band), cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(255));
  // Mean interior colour per window: box sums of the interior's colours (8-bit, zero outside it)
  // and of the interior mask (255 per pixel).
  cv::Mat& masked = scratch.colour;
  masked.create(box.size(), CV_8UC3);
  masked.setTo(cv::Scalar::all(0));
  frame(box).copyTo(masked, inner);
  const cv::Size ksize(2 * window + 1, 2 * window + 1);
  cv::Mat &sum_colour = scratch.sum_colour, &sum_weight = scratch.sum_weight;
  cv::boxFilter(masked, sum_colour, CV_32F, ksize, cv::Point(-1, -1), false,
                cv::BORDER_CONSTANT);
  cv::boxFilter(inner, sum_weight, CV_32F, ksize, cv::Point(-1, -1), false,
                cv::BORDER_CONSTANT);
  const float alpha_min = static_cast<float>(options.boundary_alpha);
  const float min_contrast2 = static_cast<float>(options.min_difference * options.min_difference);
  cv::Mat& refined = scratch.morph;
  roi.copyTo(refined);
  for (int y = 0; y < box.height; ++y) {
    const uchar* o = outer.ptr<uchar>(y);
    const uchar* in = inner.ptr<uchar>(y);
    const cv::Vec3b* c = frame.ptr<cv::Vec3b>(y + box.y) + box.x;
    const cv::Vec3f* b = background.colour.ptr<cv::Vec3f>(y + box.y) + box.x;
    const cv::Vec3f* sc = sum_colour.ptr<cv::Vec3f>(y);
    const float* sw = sum_weight.ptr<float>(y);
    uchar* r = refined.ptr<uchar>(y);
    for (int x = 0; x < box.width; ++x) {
      // sw counts 255 per interior pixel
      if (!o[x] || in[x] || sw[x] < 127.5f) continue;  // not in the band, or no interior nearby
      const cv::Vec3f f = sc[x] * (255.0f / sw[x]);
      const cv::Vec3f fb = f - b[x];
      const float contrast2 = fb.dot(fb);
      if (contrast2 < min_contrast2) continue;  // subject looks like the background: keep
      const cv::Vec3f colour(c[x][0], c[x][1], c[x][2]);
      const float alpha = (colour - b[x]).dot(fb) / contrast2;
      r[x] = alpha >= alpha_min ? 255 : 0;
    }
  }
  refined.copyTo(roi);
}

void SmoothOutline(const SilhouetteOptions& options, cv::Mat* mask) {
  if (mask->empty() || mask->type() != CV_8U) ThrowInvalid("SmoothOutline: expected a CV_8U mask");
  if (options.outline_sigma <= 0 || cv::countNonZero(*mask) == 0) return;
  const double scale = options.scale_with_resolution
                           ? std::max(mask->cols, mask->rows) / 320.0 : 1.0;
  const double sigma = options.outline_sigma * scale;
  const int radius = static_cast<int>(std::ceil(3 * sigma));
  // A straight edge thresholded at level L moves inward by sigma * z(L) (z: the standard normal
  // quantile). The mixed pixels it compensates are one pixel wide at any resolution, so the
  // move is kept at its 320-pixel size in pixels: the level is adjusted as sigma grows.
  auto normal_cdf = [](double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); };
  double lo = -8, hi = 8;  // z(outline_level) by bisection
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (normal_cdf(mid) < options.outline_level ? lo : hi) = mid;
  }
  const double level = normal_cdf(0.5 * (lo + hi) / scale);
  // Only the subject's box (plus the kernel) can change. 8-bit smoothing: OpenCV's fixed-point
  // path, several times faster than float, and a 1/255 step is fine for a threshold.
  cv::Rect box = cv::boundingRect(*mask);
  box = cv::Rect(box.x - radius - 1, box.y - radius - 1, box.width + 2 * radius + 2,
                 box.height + 2 * radius + 2) &
        cv::Rect(0, 0, mask->cols, mask->rows);
  cv::Mat roi = (*mask)(box);
  Scratch& scratch = ThreadScratch();
  cv::GaussianBlur(roi, scratch.morph, cv::Size(2 * radius + 1, 2 * radius + 1), sigma, sigma,
                   cv::BORDER_REPLICATE);
  cv::threshold(scratch.morph, roi, std::min(254.0, 255.0 * level), 255,
                cv::THRESH_BINARY);
}

namespace {

// CleanInto for large images: the components and holes are found on the (closed) raw mask
// reduced to about 320 pixels, a reduced pixel being subject when a quarter of its pixels are
// (so that the reduced mask covers the thin limbs); the result, enlarged, is the mask away from
// its outline, and the full-resolution decision is kept in a band of one reduced pixel around
// the outline (RefineBoundary then re-decides it by coverage). At 1004 pixels a tenth of the
// pixels go through the component labelling; the IoU is unchanged (0.921 on the bench).
void CleanReduced(const cv::Mat& raw, const SilhouetteOptions& options, cv::Mat* mask) {
  const int factor = std::max(raw.cols, raw.rows) / 320;
  if (factor < 2) {
    CleanInto(raw, options, mask);
    return;
  }
  Scratch& scratch = ThreadScratch();
  // The closing stays at full resolution (cheap, and it bridges the thin gaps of the outline
  // that the band keeps); components and holes are found on the reduced mask.
  cv::Mat& closed = scratch.closed;
  const int close_radius = ScaledRadius(options.close_radius, raw.size(), options);
  if (close_radius > 0)
    cv::morphologyEx(raw, closed, cv::MORPH_CLOSE, Disk(close_radius), cv::Point(-1, -1), 1,
                     cv::BORDER_CONSTANT, cv::Scalar(0));
  else
    raw.copyTo(closed);
  SilhouetteOptions reduced = options;
  reduced.close_radius = 0;
  const cv::Size small((raw.cols + factor - 1) / factor, (raw.rows + factor - 1) / factor);
  cv::resize(closed, scratch.small, small, 0, 0, cv::INTER_AREA);
  cv::threshold(scratch.small, scratch.small, 63, 255, cv::THRESH_BINARY);
  CleanInto(scratch.small, reduced, &scratch.small_clean);
  const cv::Mat cross = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
  cv::dilate(scratch.small_clean, scratch.small_band, cross);
  cv::erode(scratch.small_clean, scratch.small, cross, cv::Point(-1, -1), 1,
            cv::BORDER_CONSTANT, cv::Scalar(255));
  scratch.small_band &= ~scratch.small;
  cv::resize(scratch.small_clean, *mask, raw.size(), 0, 0, cv::INTER_NEAREST);
  cv::resize(scratch.small_band, scratch.band, raw.size(), 0, 0, cv::INTER_NEAREST);
  closed.copyTo(*mask, scratch.band);
}

}  // namespace

cv::Mat ComputeSilhouette(const cv::Mat& frame, const BackgroundModel& background,
                          const SilhouetteOptions& options) {
  // One fresh image per call (the result); the rest lives in per-thread buffers.
  cv::Mat mask(frame.size(), CV_8U);
  Scratch& scratch = ThreadScratch();
  ClassifyInto(frame, background, options, &scratch.raw);
  CleanReduced(scratch.raw, options, &mask);
  RefineBoundary(frame, background, options, &mask);
  SmoothOutline(options, &mask);
  return mask;
}

double MaskIoU(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != CV_8U || b.type() != CV_8U)
    ThrowInvalid("MaskIoU: expected two CV_8U masks of the same size");
  long long both = 0, either = 0;
  for (int y = 0; y < a.rows; ++y) {
    const uchar* pa = a.ptr<uchar>(y);
    const uchar* pb = b.ptr<uchar>(y);
    for (int x = 0; x < a.cols; ++x) {
      const bool ia = pa[x] != 0, ib = pb[x] != 0;
      both += ia && ib;
      either += ia || ib;
    }
  }
  return either == 0 ? 1.0 : static_cast<double>(both) / static_cast<double>(either);
}

SilhouetteExtractor::SilhouetteExtractor(const Capture& capture, FrameReader& reader,
                                         SilhouetteOptions options)
    : capture_(capture), reader_(reader), options_(options) {
  std::string error;
  if (!options_.Check(&error)) ThrowInvalid(error);
  for (size_t i = 0; i < capture_.cameras.size(); ++i)
    cameras_.push_back(std::make_unique<PerCamera>());
}

std::string SilhouetteExtractor::Source(int camera) const {
  if (camera < 0 || camera >= static_cast<int>(capture_.cameras.size()))
    ThrowInvalid(capture_.root.string(), ": camera index ", camera, " out of range");
  const CameraSource& source = capture_.cameras[camera];
  if (!source.masks.empty()) return "masks";
  return source.background ? "plate" : "estimated";
}

cv::Mat FillUnknown(const cv::Mat& image, const cv::Mat& known) {
  if (image.empty() || image.type() != CV_8UC3 || known.size() != image.size() ||
      known.type() != CV_8U)
    ThrowInvalid("FillUnknown: expected a CV_8UC3 image and a CV_8U mask of its size");
  if (cv::countNonZero(known) == 0) return image.clone();
  // Push: weighted averages of the known pixels at halving resolutions. Pull: from the
  // coarsest level up, each level's unknown pixels take the (upsampled) level below, its known
  // ones stay. Smooth fill, linear in the image size.
  std::vector<cv::Mat> colour(1), weight(1);
  image.convertTo(colour[0], CV_32FC3);
  known.convertTo(weight[0], CV_32F, 1.0 / 255);
  cv::Mat w3;
  cv::merge(std::vector<cv::Mat>{weight[0], weight[0], weight[0]}, w3);
  colour[0] = colour[0].mul(w3);  // premultiplied by the weight
  while (std::min(colour.back().cols, colour.back().rows) > 2) {
    cv::Mat c, w;
    cv::pyrDown(colour.back(), c);
    cv::pyrDown(weight.back(), w);
    colour.push_back(c);
    weight.push_back(w);
  }
  auto normalised = [](const cv::Mat& c, const cv::Mat& w, cv::Mat* out) {
    out->create(c.size(), CV_32FC3);
    for (int y = 0; y < c.rows; ++y)
      for (int x = 0; x < c.cols; ++x) {
        const float wx = w.at<float>(y, x);
        out->at<cv::Vec3f>(y, x) = wx > 1e-6f ? c.at<cv::Vec3f>(y, x) / wx : cv::Vec3f(0, 0, 0);
      }
  };
  cv::Mat filled;
  normalised(colour.back(), weight.back(), &filled);
  for (int level = static_cast<int>(colour.size()) - 2; level >= 0; --level) {
    cv::Mat coarse;
    cv::pyrUp(filled, coarse, colour[level].size());
    cv::Mat fine;
    normalised(colour[level], weight[level], &fine);
    // Blend by the level's weight (1 where fully known): known pixels keep their own colour.
    for (int y = 0; y < fine.rows; ++y)
      for (int x = 0; x < fine.cols; ++x) {
        const float w = std::min(1.0f, weight[level].at<float>(y, x) * (level == 0 ? 1.0f : 2.0f));
        fine.at<cv::Vec3f>(y, x) = w * fine.at<cv::Vec3f>(y, x) + (1 - w) * coarse.at<cv::Vec3f>(y, x);
      }
    filled = fine;
  }
  cv::Mat out;
  filled.convertTo(out, CV_8UC3);
  image.copyTo(out, known);
  return out;
}

cv::Mat FillAlongStructure(const cv::Mat& image, const cv::Mat& known) {
  const cv::Mat smooth = FillUnknown(image, known);  // checks the arguments
  const int w = image.cols, h = image.rows;
  // For every unknown pixel, the known pixels that end its run of unknown pixels along its row
  // (left, right) and its column (up, down); -1 where the run reaches the image's edge.
  cv::Mat left(image.size(), CV_32S), right(image.size(), CV_32S), up(image.size(), CV_32S),
      down(image.size(), CV_32S);
  for (int y = 0; y < h; ++y) {
    const uchar* k = known.ptr<uchar>(y);
    int last = -1;
    for (int x = 0; x < w; ++x) {
      if (k[x]) last = x;
      left.at<int>(y, x) = last;
    }
    last = -1;
    for (int x = w - 1; x >= 0; --x) {
      if (k[x]) last = x;
      right.at<int>(y, x) = last;
    }
  }
  for (int x = 0; x < w; ++x) {
    int last = -1;
    for (int y = 0; y < h; ++y) {
      if (known.at<uchar>(y, x)) last = y;
      up.at<int>(y, x) = last;
    }
    last = -1;
    for (int y = h - 1; y >= 0; --y) {
      if (known.at<uchar>(y, x)) last = y;
      down.at<int>(y, x) = last;
    }
  }
  // Each direction interpolates linearly between its two ends and is trusted by how well they
  // agree: along a horizon (a floor meeting a backdrop) the row's ends match and the column's
  // do not, so the fill keeps the edge instead of blurring it. 8-bit colour distance; the
  // offset keeps both directions when both ends agree to the noise.
  constexpr float kNoise = 4.0f;
  cv::Mat out = image.clone();
  for (int y = 0; y < h; ++y) {
    const uchar* k = known.ptr<uchar>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < w; ++x) {
      if (k[x]) continue;
      cv::Vec3f sum(0, 0, 0);
      float weight = 0;
      auto direction = [&](const cv::Vec3b& a, const cv::Vec3b& b, float t) {
        const cv::Vec3f fa(a[0], a[1], a[2]), fb(b[0], b[1], b[2]);
        const float mismatch = static_cast<float>(cv::norm(fa - fb));
        const float wd = 1.0f / ((mismatch + kNoise) * (mismatch + kNoise));
        sum += wd * ((1 - t) * fa + t * fb);
        weight += wd;
      };
      const int l = left.at<int>(y, x), r = right.at<int>(y, x);
      if (l >= 0 && r >= 0)
        direction(image.at<cv::Vec3b>(y, l), image.at<cv::Vec3b>(y, r),
                  static_cast<float>(x - l) / (r - l));
      const int u = up.at<int>(y, x), d = down.at<int>(y, x);
      if (u >= 0 && d >= 0)
        direction(image.at<cv::Vec3b>(u, x), image.at<cv::Vec3b>(d, x),
                  static_cast<float>(y - u) / (d - u));
      if (weight == 0) {
        o[x] = smooth.at<cv::Vec3b>(y, x);  // open to the image's edge both ways
        continue;
      }
      const cv::Vec3f v = sum / weight;
      o[x] = cv::Vec3b(cv::saturate_cast<uchar>(v[0]), cv::saturate_cast<uchar>(v[1]),
                       cv::saturate_cast<uchar>(v[2]));
    }
  }
  // A run's two ends are single noisy pixels: a 3x3 median over the filled pixels removes the
  // one-pixel streaks they leave along rows and columns (on the sample +0.005 IoU in the worst
  // camera) and keeps the edges.
  cv::Mat median;
  cv::medianBlur(out, median, 3);
  median.copyTo(out, ~known);
  return out;
}

BackgroundModel SilhouetteExtractor::EstimateBackground(int camera) {
  const int frames = capture_.frame_count;
  const int samples = std::min(options_.background_samples, frames);
  std::vector<cv::Mat> images;
  for (int i = 0; i < samples; ++i) {
    const int frame = samples == 1 ? 0 : static_cast<int>(std::lround(
                                             i * (frames - 1.0) / (samples - 1.0)));
    images.push_back(reader_.Frame(camera, frame));
  }
  cv::Mat median = TemporalMedian(images, {}, {});
  const cv::Size size = median.size();
  const int dilation = ScaledRadius(options_.background_refine_dilation, size, options_);
  // A pixel is seen free when no (dilated) silhouette covers it; with fewer free samples than
  // this its median is not trusted.
  const int min_free =
      std::max(2, static_cast<int>(std::ceil(options_.background_min_free * samples)));
  // The passes exclude the unsmoothed silhouettes: the smoothing's fraction of a pixel is
  // lost in the dilation anyway, and the estimate is sensitive to what is excluded (on the
  // sample, smoothed exclusions cost one camera 0.06 IoU).
  SilhouetteOptions pass_options = options_;
  pass_options.outline_sigma = 0;
  for (int pass = 0; pass < options_.background_refine_passes; ++pass) {
    BackgroundModel model = MakeBackgroundModel(median, options_);
    model.estimated = true;
    std::vector<cv::Mat> exclude;
    cv::Mat covered(size, CV_8U, cv::Scalar(0)), free_count(size, CV_8U, cv::Scalar(0));
    for (const cv::Mat& image : images) {
      cv::Mat silhouette = ComputeSilhouette(image, model, pass_options);
      if (dilation > 0) cv::dilate(silhouette, silhouette, Disk(dilation));
      covered |= silhouette;
      cv::add(free_count, cv::Scalar(1), free_count, ~silhouette);
      exclude.push_back(silhouette);
    }
    // A subject that stays on the spot leaves its torso in the median, and the torso then
    // matches it in every frame: only the moving parts are found, around it. Whatever those
    // enclose (holes of their union, of any size) is taken for subject too, and every pixel
    // not seen free often enough is filled from the background around it.
    cv::Mat enclosed = covered.clone();
    cv::Mat flood = covered.clone();
    cv::copyMakeBorder(flood, flood, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::floodFill(flood, cv::Point(0, 0), cv::Scalar(255));
    enclosed |= ~flood(cv::Rect(1, 1, size.width, size.height));
    cv::Mat known = (free_count >= min_free) & ~(enclosed & ~covered);
    median = TemporalQuantile(images, exclude, median, options_.background_quantile);
    median = FillAlongStructure(median, known);
  }
  BackgroundModel model = MakeBackgroundModel(median, options_);
  model.estimated = true;
  return model;
}

const BackgroundModel& SilhouetteExtractor::Background(int camera) {
  Source(camera);  // checks the index
  PerCamera& state = *cameras_[camera];
  std::call_once(state.once, [&] {
    const cv::Mat plate = reader_.Background(camera);
    state.model = plate.empty() ? EstimateBackground(camera) : MakeBackgroundModel(plate, options_);
  });
  return state.model;
}

cv::Mat SilhouetteExtractor::ComputeOne(int camera, int frame) {
  if (reader_.HasMasks(camera)) return reader_.Mask(camera, frame).clone();
  return ComputeSilhouette(reader_.Frame(camera, frame), Background(camera), options_);
}

std::shared_ptr<SilhouetteExtractor::PerFrame> SilhouetteExtractor::Frame(int frame) {
  constexpr size_t kFramesKept = 8;
  std::lock_guard<std::mutex> lock(frames_mutex_);
  for (auto it = frames_.begin(); it != frames_.end(); ++it)
    if (it->first == frame) {
      std::rotate(it, it + 1, frames_.end());  // the most recently used last
      return frames_.back().second;
    }
  if (frames_.size() >= kFramesKept) frames_.erase(frames_.begin());
  frames_.emplace_back(frame, std::make_shared<PerFrame>());
  return frames_.back().second;
}

void SilhouetteExtractor::ForEachCamera(const std::function<void(int)>& work) {
  const int cameras = static_cast<int>(capture_.cameras.size());
  std::vector<std::exception_ptr> errors(cameras);
  cv::parallel_for_(cv::Range(0, cameras), [&](const cv::Range& range) {
    for (int c = range.start; c < range.end; ++c) {
      try {
        work(c);
      } catch (...) {
        errors[c] = std::current_exception();
      }
    }
  });
  for (const std::exception_ptr& error : errors)
    if (error) std::rethrow_exception(error);
}

bool SilhouetteExtractor::Recovers() const {
  return options_.multiview_depth > 0 && capture_.cameras.size() >= 3;
}

void SilhouetteExtractor::CheckRequest(int camera, int frame) {
  Source(camera);
  if (frame < 0 || frame >= capture_.frame_count)
    ThrowInvalid(capture_.root.string(), ": camera '", capture_.cameras[camera].name,
                 "': frame ", frame, " out of range (", capture_.frame_count, " frames)");
}

std::shared_ptr<const SilhouetteExtractor::PerFrame> SilhouetteExtractor::Recovered(int frame) {
  const std::shared_ptr<PerFrame> state = Frame(frame);
  std::call_once(state->once, [&] {
    const int cameras = static_cast<int>(capture_.cameras.size());
    std::vector<cv::Mat> silhouettes(cameras);
    ForEachCamera([&](int c) { silhouettes[c] = ComputeOne(c, frame); });
    std::vector<bool> editable(cameras);
    for (int c = 0; c < cameras; ++c) editable[c] = !reader_.HasMasks(c);
    RecoverFromOtherViews(capture_.calibration.cameras, editable, options_, &silhouettes);
    state->silhouettes = std::move(silhouettes);
  });
  return state;
}

void SilhouetteExtractor::WarnIfEmpty(int camera, int frame, const cv::Mat& silhouette) {
  if (cv::countNonZero(silhouette) != 0) return;
  std::lock_guard<std::mutex> lock(warnings_mutex_);
  if (warned_.insert({camera, frame}).second)
    warnings_.push_back(Concat("camera '", capture_.cameras[camera].name, "': frame ", frame,
                               ": empty silhouette (no subject found",
                               reader_.HasMasks(camera) ? " in the mask" : "", ")"));
}

std::vector<cv::Mat> SilhouetteExtractor::ComputeFrame(int frame) {
  const int cameras = static_cast<int>(capture_.cameras.size());
  std::vector<cv::Mat> silhouettes(cameras);
  if (!Recovers()) {
    ForEachCamera([&](int c) { silhouettes[c] = Compute(c, frame); });
    return silhouettes;
  }
  for (int c = 0; c < cameras; ++c) CheckRequest(c, frame);
  const std::shared_ptr<const PerFrame> recovered = Recovered(frame);
  for (int c = 0; c < cameras; ++c) {
    silhouettes[c] = recovered->silhouettes[c].clone();
    WarnIfEmpty(c, frame, silhouettes[c]);
  }
  return silhouettes;
}

cv::Mat SilhouetteExtractor::Compute(int camera, int frame) {
  CheckRequest(camera, frame);
  const cv::Mat silhouette =
      Recovers() ? Recovered(frame)->silhouettes[camera].clone() : ComputeOne(camera, frame);
  WarnIfEmpty(camera, frame, silhouette);
  return silhouette;
}

std::vector<std::string> SilhouetteExtractor::warnings() const {
  std::lock_guard<std::mutex> lock(warnings_mutex_);
  return warnings_;
}

}  // namespace meshcap

#include "feature/sift.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <numeric>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "util/error.h"

namespace meshcap {

bool FeatureOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = "FeatureOptions." + message;
    return false;
  };
  if (max_features < 0) return fail("max_features must be >= 0 (0 = all)");
  if (octave_layers < 1 || octave_layers > 10) return fail("octave_layers must be in 1..10");
  if (!(contrast_threshold > 0 && contrast_threshold < 1))
    return fail("contrast_threshold must be in (0, 1)");
  if (!(edge_threshold >= 1 && std::isfinite(edge_threshold)))
    return fail("edge_threshold must be >= 1");
  if (!(sigma > 0 && sigma < 10)) return fail("sigma must be in (0, 10) px");
  if (mask_dilation_px > 200) return fail("mask_dilation_px must be <= 200 px");
  if (corners < 0) return fail("corners must be >= 0 (0 = none)");
  if (!(corner_quality > 0 && corner_quality < 1)) return fail("corner_quality must be in (0, 1)");
  if (!(corner_min_distance_px >= 0 && corner_min_distance_px <= 100))
    return fail("corner_min_distance_px must be in [0, 100] px");
  if (!(corner_size_px >= 2 && corner_size_px <= 200))
    return fail("corner_size_px must be in [2, 200] px");
  if (corner_margin_px < 0 || corner_margin_px > 100)
    return fail("corner_margin_px must be in [0, 100] px");
  return true;
}

Features DetectFeatures(const cv::Mat& image, const cv::Mat& silhouette,
                        const FeatureOptions& options) {
  std::string problem;
  if (!options.Check(&problem)) ThrowInvalid(problem);
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    ThrowInvalid("DetectFeatures: the image must be a non-empty CV_8UC1 or CV_8UC3 matrix");
  if (!silhouette.empty() && (silhouette.type() != CV_8UC1 || silhouette.size() != image.size()))
    ThrowInvalid("DetectFeatures: the silhouette must be CV_8UC1 of the image's size");

  Features features;
  features.descriptors.create(0, 128, CV_32F);
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else
    grey = image;

  // Work on the bounding box of the (dilated) subject: SIFT time scales with the area.
  cv::Rect box(0, 0, image.cols, image.rows);
  cv::Mat mask;
  if (!silhouette.empty() && options.mask_dilation_px >= 0) {
    if (options.mask_dilation_px > 0) {
      const int r = options.mask_dilation_px;
      cv::dilate(silhouette, mask,
                 cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
    } else {
      mask = silhouette;
    }
    const cv::Rect subject = cv::boundingRect(mask);
    if (subject.area() == 0) return features;
    // A margin so the pyramid sees context around the subject; origin aligned to 8 pixels so the
    // first octaves sample the same grid as in the full image.
    const int margin = 16;
    const int x0 = std::max(0, (subject.x - margin) / 8 * 8);
    const int y0 = std::max(0, (subject.y - margin) / 8 * 8);
    const int x1 = std::min(image.cols, subject.br().x + margin);
    const int y1 = std::min(image.rows, subject.br().y + margin);
    box = cv::Rect(x0, y0, x1 - x0, y1 - y0);
  }

  // nfeatures = 0 here: OpenCV keeps the best N before applying the mask, we want them after.
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create(0, options.octave_layers, options.contrast_threshold,
                                            options.edge_threshold, options.sigma);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  sift->detectAndCompute(grey(box), mask.empty() ? cv::Mat() : cv::Mat(mask(box)), keypoints,
                         descriptors);
  std::vector<int> order(keypoints.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return keypoints[a].response > keypoints[b].response; });
  if (options.max_features > 0 && static_cast<int>(order.size()) > options.max_features)
    order.resize(options.max_features);

  // Corners: upright descriptors at given positions (no DoG detection, no location bias).
  std::vector<cv::KeyPoint> corner_keypoints;
  cv::Mat corner_descriptors;
  if (options.corners > 0) {
    cv::Mat inner;
    if (!silhouette.empty()) {
      const int r = options.corner_margin_px;
      if (r > 0)
        cv::erode(silhouette(box), inner,
                  cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
      else
        inner = silhouette(box);
    }
    std::vector<cv::Point2f> corners;
    if (inner.empty() || cv::countNonZero(inner) > 0) {
      cv::goodFeaturesToTrack(grey(box), corners, options.corners, options.corner_quality,
                              options.corner_min_distance_px, inner, 3);
    }
    if (!corners.empty()) {
      cv::cornerSubPix(grey(box), corners, cv::Size(2, 2), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.01));
      for (const cv::Point2f& c : corners)
        corner_keypoints.emplace_back(c, static_cast<float>(options.corner_size_px), 0.0f);
      sift->compute(grey(box), corner_keypoints, corner_descriptors);
    }
  }

  const int total = static_cast<int>(order.size() + corner_keypoints.size());
  features.descriptors.create(total, 128, CV_32F);
  features.points.reserve(total);
  const Eigen::Vector2f bias = SiftLocationBias();
  features.sizes.reserve(total);
  for (size_t i = 0; i < order.size(); ++i) {
    const cv::KeyPoint& k = keypoints[order[i]];
    features.points.emplace_back(k.pt.x + box.x - bias.x(), k.pt.y + box.y - bias.y());
    features.sizes.push_back(k.size);
    descriptors.row(order[i]).copyTo(features.descriptors.row(static_cast<int>(i)));
  }
  for (size_t i = 0; i < corner_keypoints.size(); ++i) {
    const cv::KeyPoint& k = corner_keypoints[i];
    features.points.emplace_back(k.pt.x + box.x, k.pt.y + box.y);
    features.sizes.push_back(k.size);
    corner_descriptors.row(static_cast<int>(i))
        .copyTo(features.descriptors.row(static_cast<int>(order.size() + i)));
  }
  return features;
}

Eigen::Vector2f SiftLocationBias() {
  static const Eigen::Vector2f bias = [] {
    // Blobs of several sizes at positions off the pixel grid; the mean offset of the nearest
    // keypoint (the defaults' SIFT; the offset does not depend on the blob's scale).
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    int found = 0;
    const cv::Ptr<cv::SIFT> sift = cv::SIFT::create(0, 3, 0.01, 10, 1.6);
    for (int k = 0; k < 12; ++k) {
      const double cx = 40.3 + 0.37 * k, cy = 41.1 + 0.29 * k, sigma = 2.0 + 0.5 * (k % 4);
      cv::Mat image(96, 96, CV_8U);
      for (int y = 0; y < image.rows; ++y)
        for (int x = 0; x < image.cols; ++x) {
          const double r2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
          image.at<uchar>(y, x) =
              cv::saturate_cast<uchar>(40 + 180 * std::exp(-r2 / (2 * sigma * sigma)));
        }
      std::vector<cv::KeyPoint> keypoints;
      sift->detect(image, keypoints);
      double best = 2.0;
      Eigen::Vector2d offset;
      for (const cv::KeyPoint& p : keypoints) {
        const double d = std::hypot(p.pt.x - cx, p.pt.y - cy);
        if (d < best) best = d, offset = Eigen::Vector2d(p.pt.x - cx, p.pt.y - cy);
      }
      if (best < 2.0) sum += offset, ++found;
    }
    return found >= 6 ? Eigen::Vector2f((sum / found).cast<float>()) : Eigen::Vector2f::Zero();
  }();
  return bias;
}

namespace {
constexpr char kMagic[8] = {'M', 'C', 'F', 'E', 'A', 'T', '0', '1'};
}

void WriteFeatures(const std::string& path, const Features& features) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw Error("cannot write feature file " + path);
  const int32_t count = features.size();
  out.write(kMagic, sizeof(kMagic));
  out.write(reinterpret_cast<const char*>(&count), sizeof(count));
  for (int i = 0; i < count; ++i) {
    const float row[3] = {features.points[i].x(), features.points[i].y(), features.sizes[i]};
    out.write(reinterpret_cast<const char*>(row), sizeof(row));
    out.write(reinterpret_cast<const char*>(features.descriptors.ptr<float>(i)),
              128 * sizeof(float));
  }
  if (!out) throw Error("cannot write feature file " + path);
}

Features ReadFeatures(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInvalid(path, ": cannot open the feature file");
  char magic[8];
  int32_t count = -1;
  in.read(magic, sizeof(magic));
  in.read(reinterpret_cast<char*>(&count), sizeof(count));
  if (!in || !std::equal(magic, magic + 8, kMagic) || count < 0 || count > 10000000)
    ThrowInvalid(path, ": not a MeshCap feature file");
  Features features;
  features.descriptors.create(count, 128, CV_32F);
  for (int i = 0; i < count; ++i) {
    float row[3];
    in.read(reinterpret_cast<char*>(row), sizeof(row));
    in.read(reinterpret_cast<char*>(features.descriptors.ptr<float>(i)), 128 * sizeof(float));
    features.points.emplace_back(row[0], row[1]);
    features.sizes.push_back(row[2]);
  }
  if (!in) ThrowInvalid(path, ": truncated feature file");
  return features;
}

}  // namespace meshcap

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "feature/sift.h"
#include "test_support.h"

namespace meshcap {
namespace {

cv::Mat Graffiti(const char* name) {
  const auto path = testing::SourceDir() / "tests" / "data" / "graffiti" / name;
  cv::Mat image = cv::imread(path.string(), cv::IMREAD_COLOR);
  EXPECT_FALSE(image.empty()) << path;
  return image;
}

TEST(FeatureOptions, DefaultsPassAndBadValuesAreNamed) {
  std::string error;
  EXPECT_TRUE(FeatureOptions{}.Check(&error)) << error;
  FeatureOptions bad;
  bad.contrast_threshold = 0;
  EXPECT_FALSE(bad.Check(&error));
  EXPECT_NE(error.find("contrast_threshold"), std::string::npos) << error;
  bad = {};
  bad.max_features = -1;
  EXPECT_FALSE(bad.Check(&error));
  EXPECT_NE(error.find("max_features"), std::string::npos) << error;
  EXPECT_THROW(DetectFeatures(Graffiti("graf1.png"), cv::Mat(), bad), std::invalid_argument);
}

TEST(DetectFeatures, KeepsOnlyKeypointsInsideTheDilatedMaskAndAtMostMaxFeatures) {
  const cv::Mat image = Graffiti("graf1.png");
  cv::Mat mask = cv::Mat::zeros(image.size(), CV_8U);
  const cv::Rect box(200, 150, 300, 250);
  mask(box).setTo(255);
  FeatureOptions options;
  options.corners = 0;  // SIFT keypoints only (corners carry no location bias)
  options.mask_dilation_px = 4;
  const Features features = DetectFeatures(image, mask, options);
  ASSERT_GT(features.size(), 200);
  EXPECT_EQ(features.descriptors.rows, features.size());
  EXPECT_EQ(features.descriptors.cols, 128);
  // OpenCV tests the mask at its own keypoint positions, SiftLocationBias() from ours.
  const Eigen::Vector2f bias = SiftLocationBias();
  for (const Eigen::Vector2f& p : features.points) {
    EXPECT_GE(p.x() + bias.x(), box.x - 4.5f);
    EXPECT_LE(p.x() + bias.x(), box.br().x - 1 + 4.5f);
    EXPECT_GE(p.y() + bias.y(), box.y - 4.5f);
    EXPECT_LE(p.y() + bias.y(), box.br().y - 1 + 4.5f);
  }
  // Without a mask the image has many more; max_features keeps the strongest.
  const Features all = DetectFeatures(image, cv::Mat(), {.corners = 0});
  EXPECT_GT(all.size(), features.size() * 2);
  options = {};
  options.corners = 0;
  options.max_features = 100;
  EXPECT_EQ(DetectFeatures(image, cv::Mat(), options).size(), 100);
}

TEST(DetectFeatures, AnEmptySilhouetteGivesNoFeatures) {
  const cv::Mat image = Graffiti("graf1.png");
  const Features features =
      DetectFeatures(image, cv::Mat::zeros(image.size(), CV_8U), FeatureOptions{});
  EXPECT_EQ(features.size(), 0);
  EXPECT_EQ(features.descriptors.cols, 128);
}

TEST(DetectFeatures, KeypointsFollowAnIntegerShiftOfTheImage) {
  // SIFT positions are in the image's pixel convention: shifting the image by (12, 7) pixels
  // shifts the keypoints by the same amount (sub-pixel agreement).
  const cv::Mat image = Graffiti("graf1.png");
  const cv::Rect crop_a(40, 40, 500, 400), crop_b(28, 33, 500, 400);  // b = a moved by (12, 7)
  const Features a = DetectFeatures(image(crop_a).clone(), cv::Mat(), FeatureOptions{});
  const Features b = DetectFeatures(image(crop_b).clone(), cv::Mat(), FeatureOptions{});
  int close = 0, compared = 0;
  for (const Eigen::Vector2f& p : a.points) {
    if (p.x() < 30 || p.y() < 30 || p.x() > 470 || p.y() > 370) continue;
    ++compared;
    const Eigen::Vector2f expected = p + Eigen::Vector2f(12, 7);
    float best = INFINITY;
    for (const Eigen::Vector2f& q : b.points) best = std::min(best, (q - expected).norm());
    if (best < 0.3f) ++close;
  }
  ASSERT_GT(compared, 300);
  EXPECT_GT(close, 0.8 * compared);
}

// Dots of a known sub-pixel position (a 5 x 5 grid of Gaussian blobs, sigma 2.5 px): each
// keypoint lands on its dot's centre, OpenCV's own offset removed.
TEST(DetectFeatures, KeypointsAreAtTheBlobCentres) {
  const Eigen::Vector2f bias = SiftLocationBias();
  EXPECT_LT(bias.norm(), 1.0f);  // OpenCV 4.6: (0.25, 0.25)
  cv::Mat image(200, 200, CV_8U, cv::Scalar(40));
  std::vector<Eigen::Vector2d> centres;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) centres.emplace_back(30.2 + 35 * j + 0.13 * i, 30.7 + 35 * i);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      double v = 40;
      for (const Eigen::Vector2d& c : centres)
        v += 180 * std::exp(-((x - c.x()) * (x - c.x()) + (y - c.y()) * (y - c.y())) / 12.5);
      image.at<uchar>(y, x) = cv::saturate_cast<uchar>(v);
    }
  FeatureOptions options;
  options.mask_dilation_px = -1;
  const Features features = DetectFeatures(image, cv::Mat(), options);
  int matched = 0;
  double worst = 0;
  for (const Eigen::Vector2d& c : centres) {
    double best = 1e9;
    for (const Eigen::Vector2f& p : features.points) best = std::min(best, (p.cast<double>() - c).norm());
    if (best < 1.5) ++matched, worst = std::max(worst, best);
  }
  EXPECT_EQ(matched, 25);
  EXPECT_LT(worst, 0.08);
}

// Corner keypoints on an area-sampled checkerboard whose grid is off the pixels by a known
// sub-pixel amount: each corner lies on a true junction, the SIFT keypoints before them are
// unchanged, and the silhouette margin keeps corners off its outline.
TEST(DetectFeatures, CornerKeypointsLieOnTheTrueJunctions) {
  const double ox = 8.3, oy = 8.6, square = 16;
  cv::Mat image(160, 160, CV_8U);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      double sum = 0;
      for (int i = 0; i < 8; ++i)
        for (int j = 0; j < 8; ++j) {
          const double xs = x - 0.5 + (i + 0.5) / 8 - ox, ys = y - 0.5 + (j + 0.5) / 8 - oy;
          sum += ((static_cast<int>(std::floor(xs / square)) +
                   static_cast<int>(std::floor(ys / square))) & 1) ? 200 : 50;
        }
      image.at<uchar>(y, x) = cv::saturate_cast<uchar>(sum / 64);
    }
  cv::Mat silhouette = cv::Mat::zeros(image.size(), CV_8U);
  silhouette(cv::Rect(20, 20, 120, 120)).setTo(255);
  FeatureOptions options;
  options.corners = 0;
  const Features sift = DetectFeatures(image, silhouette, options);
  options.corners = 500;
  const Features all = DetectFeatures(image, silhouette, options);
  ASSERT_GT(all.size(), sift.size());
  for (int i = 0; i < sift.size(); ++i) ASSERT_EQ(all.points[i], sift.points[i]);
  // Junctions whose nearest pixel is in the silhouette less the margin, [23, 136]: the corner is
  // found at that pixel, then refined.
  int inside = 0;
  for (int k = 0; k < 10; ++k)
    for (int l = 0; l < 10; ++l) {
      const double x = ox + square * k, y = oy + square * l;
      inside += std::lround(x) >= 23 && std::lround(x) <= 136 && std::lround(y) >= 23 &&
                std::lround(y) <= 136;
    }
  double worst = 0;
  for (int i = sift.size(); i < all.size(); ++i) {
    const Eigen::Vector2f p = all.points[i];
    const double dx = std::remainder(p.x() - ox, square), dy = std::remainder(p.y() - oy, square);
    worst = std::max(worst, std::hypot(dx, dy));
    EXPECT_GE(std::min({p.x(), p.y()}), 23 - 1.0f);
    EXPECT_LE(std::max({p.x(), p.y()}), 136 + 1.0f);
    EXPECT_EQ(all.sizes[i], static_cast<float>(options.corner_size_px));
    EXPECT_GT(cv::norm(all.descriptors.row(i)), 0.0);
  }
  EXPECT_EQ(all.size() - sift.size(), inside);
  EXPECT_LT(worst, 0.1);
}

TEST(Features, WriteThenReadGivesTheSameKeypoints) {
  const Features features = DetectFeatures(Graffiti("graf3.png"), cv::Mat(), {.max_features = 50});
  const auto path = testing::ScratchDir("features") / "f.bin";
  WriteFeatures(path.string(), features);
  const Features back = ReadFeatures(path.string());
  ASSERT_EQ(back.size(), features.size());
  for (int i = 0; i < features.size(); ++i) {
    EXPECT_EQ(back.points[i], features.points[i]);
    EXPECT_EQ(back.sizes[i], features.sizes[i]);
  }
  EXPECT_EQ(cv::norm(back.descriptors, features.descriptors, cv::NORM_INF), 0.0);
  testing::WriteText(path, "garbage");
  EXPECT_THROW(ReadFeatures(path.string()), std::invalid_argument);
}

}  // namespace
}  // namespace meshcap

#include <gtest/gtest.h>

#include <algorithm>

#include "test_cameras.h"

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "feature/matching.h"
#include "test_support.h"

namespace meshcap {
namespace {

// A camera at `centre` looking at `target` (world Z up), 640 x 480.
Camera LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target, bool distorted) {
  Camera camera;
  camera.width = 640;
  camera.height = 480;
  camera.K << 800, 0, 320, 0, 800, 240, 0, 0, 1;
  if (distorted) camera.dist << -0.2, 0.05, 0.001, -0.001, 0.0;
  testing::LookAt(centre, target, &camera);
  return camera;
}

TEST(FundamentalMatrix, ProjectionsOfOnePointSatisfyTheEpipolarConstraint) {
  const Camera a = LookAt({3, 0, 1.5}, {0, 0, 1}, true);
  const Camera b = LookAt({0, 3, 1.2}, {0, 0, 1}, true);
  const Eigen::Matrix3d F = FundamentalMatrix(a, b);
  std::mt19937 random(3);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  double worst_distorted = 0;
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d X(u(random), u(random), 1 + u(random));
    Eigen::Vector2d pa, pb;
    ASSERT_TRUE(a.Project(X, &pa));
    ASSERT_TRUE(b.Project(X, &pb));
    EXPECT_LT(EpipolarDistance(F, IdealPixel(a, pa), IdealPixel(b, pb)), 1e-6);
    // Without undistortion the distorted pixels miss the line.
    worst_distorted = std::max(worst_distorted, EpipolarDistance(F, pa, pb));
  }
  EXPECT_GT(worst_distorted, 0.1) << "px";  // measured 0.30 px (undistorted: below 1e-6)
}

TEST(EpipolarDistance, IsTheDistanceToTheEpipolarLineInPixels) {
  // Pure sideways translation: epipolar lines are the image rows.
  Camera a, b;
  a.K << 500, 0, 100, 0, 500, 100, 0, 0, 1;
  b.K = a.K;
  b.t = Eigen::Vector3d(-0.5, 0, 0);
  const Eigen::Matrix3d F = FundamentalMatrix(a, b);
  EXPECT_NEAR(EpipolarDistance(F, {30, 40}, {10, 40}), 0.0, 1e-9);
  EXPECT_NEAR(EpipolarDistance(F, {30, 40}, {10, 42.5}), 2.5, 1e-9);
}

TEST(MatchingPairs, ARingOfEightCamerasPairsNeighboursWithinTheAngle) {
  std::vector<Camera> ring;
  for (int i = 0; i < 8; ++i) {
    const double angle = i * M_PI / 4;
    ring.push_back(LookAt({3 * std::cos(angle), 3 * std::sin(angle), 1.5}, {0, 0, 1}, false));
  }
  EXPECT_LT((RigFocus(ring) - Eigen::Vector3d(0, 0, 1)).norm(), 0.3);
  MatchOptions options;
  options.max_pair_angle_deg = 50;  // neighbours at 45 degrees only
  EXPECT_EQ(MatchingPairs(ring, options).size(), 8u);
  options.max_pair_angle_deg = 95;  // and the ones at 90 degrees
  EXPECT_EQ(MatchingPairs(ring, options).size(), 16u);
  options.max_pair_angle_deg = 180;
  EXPECT_EQ(MatchingPairs(ring, options).size(), 28u);
}

// Graffiti 1 -> 3 (Oxford affine data set): a plane seen under a large change of viewpoint, with
// its true homography. Camera geometry is irrelevant here, so the epipolar check is switched off.
TEST(MatchFeatures, GraffitiMatchesAgreeWithTheTrueHomography) {
  const auto dir = testing::SourceDir() / "tests" / "data" / "graffiti";
  const cv::Mat image1 = cv::imread((dir / "graf1.png").string());
  const cv::Mat image3 = cv::imread((dir / "graf3.png").string());
  ASSERT_FALSE(image1.empty());
  ASSERT_FALSE(image3.empty());
  cv::FileStorage storage((dir / "H1to3p.xml").string(), cv::FileStorage::READ);
  cv::Mat H;
  storage["H13"] >> H;
  ASSERT_EQ(H.rows, 3);

  const Features f1 = DetectFeatures(image1, cv::Mat(), {});
  const Features f3 = DetectFeatures(image3, cv::Mat(), {});
  Camera a, b;
  b.t = Eigen::Vector3d(1, 0, 0);
  // SIFT under this strong perspective change localises to a few pixels (80% within 5 px).
  const float kTol = 10.0f;
  auto correct_fraction = [&](const MatchOptions& options, size_t* count) {
    const std::vector<FeatureMatch> matches = MatchFeatures(f1, a, f3, b, options);
    int correct = 0;
    for (const FeatureMatch& m : matches) {
      const Eigen::Vector2f p = f1.points[m.index_a];
      const cv::Vec3d q = cv::Matx33d(H) * cv::Vec3d(p.x(), p.y(), 1.0);
      const Eigen::Vector2f expected(q[0] / q[2], q[1] / q[2]);
      if ((f3.points[m.index_b] - expected).norm() < kTol) ++correct;
    }
    *count = matches.size();
    return matches.empty() ? 0.0 : static_cast<double>(correct) / matches.size();
  };
  MatchOptions strict;
  strict.max_epipolar_px = 1e9;
  strict.ratio = 0.7;
  MatchOptions loose = strict;
  loose.ratio = 1.0;
  loose.mutual = false;
  size_t strict_count = 0, loose_count = 0;
  const double strict_fraction = correct_fraction(strict, &strict_count);
  const double loose_fraction = correct_fraction(loose, &loose_count);
  EXPECT_GT(strict_count, 200u);
  EXPECT_GT(strict_fraction, 0.9) << strict_count << " matches";
  // The ratio and mutual tests are what make the matches reliable.
  EXPECT_LT(loose_fraction, 0.5) << loose_count << " matches";
}

// Synthetic descriptors: camera b sees the same points as camera a; a few are moved off their
// epipolar lines, one has a twin descriptor (ambiguous).
TEST(MatchFeatures, EpipolarRatioAndMutualChecksRejectWhatTheyShould) {
  const Camera a = LookAt({3, 0, 1.5}, {0, 0, 1}, true);
  const Camera b = LookAt({2.1, 2.1, 1.5}, {0, 0, 1}, true);
  std::mt19937 random(5);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::normal_distribution<float> noise(0, 1);
  Features fa, fb;
  const int n = 40;
  fa.descriptors.create(n, 128, CV_32F);
  fb.descriptors.create(n + 1, 128, CV_32F);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d X(u(random), u(random), 1 + u(random));
    Eigen::Vector2d pa, pb;
    ASSERT_TRUE(a.Project(X, &pa) && b.Project(X, &pb));
    if (i < 5) pb += Eigen::Vector2d(0, 6);  // off the epipolar line (and not along it)
    fa.points.push_back(pa.cast<float>());
    fb.points.push_back(pb.cast<float>());
    for (int d = 0; d < 128; ++d) {
      const float v = 50 + 20 * noise(random);
      fa.descriptors.at<float>(i, d) = v;
      fb.descriptors.at<float>(i, d) = v + noise(random);
    }
  }
  // Row n of b: a near-twin of row 7 of b, at the same pixel (passes epipolar, fails ratio).
  fb.points.push_back(fb.points[7]);
  for (int d = 0; d < 128; ++d)
    fb.descriptors.at<float>(n, d) = fb.descriptors.at<float>(7, d) + 0.3f * noise(random);

  const std::vector<FeatureMatch> matches = MatchFeatures(fa, a, fb, b, MatchOptions{});
  std::vector<bool> found(n, false);
  for (const FeatureMatch& m : matches) {
    EXPECT_EQ(m.index_a, m.index_b);  // every match is right
    EXPECT_LE(m.epipolar_px, MatchOptions{}.max_epipolar_px);
    found[m.index_a] = true;
  }
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(found[i]) << "off-epipolar point " << i;
  EXPECT_FALSE(found[7]) << "ambiguous descriptor passed the ratio test";
  EXPECT_EQ(matches.size(), static_cast<size_t>(n - 6));

  MatchOptions no_epipolar;
  no_epipolar.max_epipolar_px = 1e9;
  EXPECT_EQ(MatchFeatures(fa, a, fb, b, no_epipolar).size(), static_cast<size_t>(n - 1));
}

// Guided matching on synthetic cameras with known correspondences. Every point of a has in b its
// true partner, an unrelated keypoint 30 px along its epipolar line, and a near-twin descriptor
// 25 px across the line (repeated texture): over the whole image the twin fails the ratio test
// for every point; on the line the partner competes only with the unrelated keypoint, and every
// match is the true one.
TEST(MatchFeatures, GuidedMatchingFindsTheTruePartnersThatTheWholeImageRatioTestLoses) {
  const Camera a = LookAt({3, 0, 1.5}, {0, 0, 1}, true);
  const Camera b = LookAt({2.1, 2.1, 1.5}, {0, 0, 1}, true);
  const Eigen::Matrix3d F = FundamentalMatrix(a, b);
  std::mt19937 random(11);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::normal_distribution<float> noise(0, 1);
  const int n = 30;
  Features fa, fb;
  fa.descriptors.create(n, 128, CV_32F);
  fb.descriptors.create(3 * n, 128, CV_32F);
  fb.points.resize(3 * n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d X(u(random), u(random), 1 + u(random));
    Eigen::Vector2d pa, pb;
    ASSERT_TRUE(a.Project(X, &pa) && b.Project(X, &pb));
    fa.points.push_back(pa.cast<float>());
    fb.points[i] = pb.cast<float>();
    // Directions across and along the epipolar line, in b's ideal pixels (distortion is mild
    // over 30 px: the along-line point stays well inside the 1.5 px band, checked below).
    const Eigen::Vector2d ia = IdealPixel(a, pa);
    const Eigen::Vector2d normal = (F * Eigen::Vector3d(ia.x(), ia.y(), 1)).head<2>().normalized();
    fb.points[n + i] = (pb + 25.0 * normal).cast<float>();
    fb.points[2 * n + i] = (pb + 30.0 * Eigen::Vector2d(-normal.y(), normal.x())).cast<float>();
    for (int d = 0; d < 128; ++d) {
      const float v = 50 + 20 * noise(random);
      fa.descriptors.at<float>(i, d) = v;
      fb.descriptors.at<float>(i, d) = v + noise(random);
      fb.descriptors.at<float>(n + i, d) = v + 0.9f * noise(random);
      fb.descriptors.at<float>(2 * n + i, d) = 50 + 20 * noise(random);
    }
  }
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d ia = IdealPixel(a, fa.points[i].cast<double>());
    ASSERT_LT(EpipolarDistance(F, ia, IdealPixel(b, fb.points[2 * n + i].cast<double>())), 1.0);
    ASSERT_GT(EpipolarDistance(F, ia, IdealPixel(b, fb.points[n + i].cast<double>())), 20.0);
  }

  MatchOptions whole;  // the paper's: the twin is the nearest, off the line
  whole.guided = false;
  EXPECT_EQ(MatchFeatures(fa, a, fb, b, whole).size(), 0u);

  MatchOptions guided;
  guided.guided = true;
  const std::vector<FeatureMatch> matches = MatchFeatures(fa, a, fb, b, guided);
  EXPECT_EQ(matches.size(), static_cast<size_t>(n));
  for (const FeatureMatch& m : matches) {
    EXPECT_EQ(m.index_b, m.index_a);
    EXPECT_LT(m.ratio, 0.2f);  // against the unrelated keypoint on the line
    EXPECT_NEAR(m.epipolar_px,
                EpipolarDistance(F, IdealPixel(a, fa.points[m.index_a].cast<double>()),
                                 IdealPixel(b, fb.points[m.index_b].cast<double>())),
                1e-3);
    EXPECT_LE(m.epipolar_px, guided.max_epipolar_px);
  }

  // Point 0 alone on its line (unrelated keypoint moved away): the nearest off the line, its
  // twin, stands in for the second nearest (nearer than the partner): rejected.
  Features lone = fb;
  lone.points[2 * n] = Eigen::Vector2f(-1000, -1000);
  // Point 1 with a twin on its line: ambiguous, rejected too.
  Features twin = fb;
  twin.descriptors = fb.descriptors.clone();  // cv::Mat copies share their data
  twin.points[2 * n + 1] = fb.points[2 * n + 1];
  fb.descriptors.row(n + 1).copyTo(twin.descriptors.row(2 * n + 1));
  for (const auto& [features, rejected] : {std::pair{&lone, 0}, std::pair{&twin, 1}}) {
    const std::vector<FeatureMatch> fewer = MatchFeatures(fa, a, *features, b, guided);
    EXPECT_EQ(fewer.size(), static_cast<size_t>(n - 1)) << "point " << rejected;
    for (const FeatureMatch& m : fewer) {

      EXPECT_NE(m.index_a, rejected);
      EXPECT_EQ(m.index_b, m.index_a);
    }
  }
}

TEST(MatchOptions, BadValuesAreNamed) {
  std::string error;
  MatchOptions bad;
  bad.ratio = 1.5;
  EXPECT_FALSE(bad.Check(&error));
  EXPECT_NE(error.find("ratio"), std::string::npos);
  bad = {};
  bad.max_epipolar_px = -1;
  EXPECT_FALSE(bad.Check(&error));
  EXPECT_NE(error.find("max_epipolar_px"), std::string::npos);
}

}  // namespace
}  // namespace meshcap

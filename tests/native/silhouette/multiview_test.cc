#include "silhouette/multiview.h"

#include <gtest/gtest.h>

#include "ellipsoid_scene.h"

namespace meshcap {
namespace {

using testing::EllipsoidChord;
using testing::Render;
using testing::Ring;

std::vector<cv::Mat> RenderAll(const std::vector<Camera>& cameras) {
  std::vector<cv::Mat> masks;
  for (const Camera& camera : cameras) masks.push_back(Render(camera));
  return masks;
}

// Clears the pixels of `mask` whose ray enters the ellipsoid where `inside_region` says, as a
// colour test misses a shaded part; returns how many it cleared.
template <typename Region>
int Erase(const Camera& camera, Region inside_region, cv::Mat* mask) {
  int cleared = 0;
  double enter, leave;
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x)
      if (mask->at<uchar>(y, x) && EllipsoidChord(camera, x, y, &enter, &leave) &&
          inside_region(camera.Center() + enter * camera.RayDirection({x, y}), leave - enter)) {
        mask->at<uchar>(y, x) = 0;
        ++cleared;
      }
  return cleared;
}

// Clears the bottom (z < 0.3) as Erase does; *deep counts the cleared pixels whose chord
// exceeds `depth` by a centimetre (those the recovery must find).
int EraseBottom(const Camera& camera, double depth, cv::Mat* mask, int* deep) {
  *deep = 0;
  return Erase(
      camera,
      [&](const Eigen::Vector3d& p, double chord) {
        const bool missed = p.z() < 0.3;
        *deep += missed && chord >= depth + 0.01;
        return missed;
      },
      mask);
}

int CountDifferent(const cv::Mat& a, const cv::Mat& b) { return cv::countNonZero(a != b); }

// Pixels added beyond the truth: no camera sees the space under a subject (all look down on
// it), so the hull of the others holds a shallow cone there that a floor would carve; rays
// just under the bottom's outline cross it. Such pixels are few and lie under the outline;
// returns how many were added, failing when one lies above the subject's lowest fifth.
int AddedUnderTheSubject(const Camera& camera, const cv::Mat& mask, const cv::Mat& truth) {
  cv::Mat added = mask & ~truth;
  std::vector<cv::Point> pixels;
  cv::findNonZero(added, pixels);
  Eigen::Vector2d low;
  camera.Project(testing::kCentre - Eigen::Vector3d(0, 0, 0.6 * testing::kSemi.z()), &low);
  for (const cv::Point& p : pixels) EXPECT_GT(p.y, low.y()) << camera.name << " at " << p;
  return static_cast<int>(pixels.size());
}

// The ellipsoid stands from z = 0.1 to 1.7 m; the default band (a fifth of the height) reaches
// z = 0.42. Camera 0 misses its bottom (z < 0.3): the pixels whose ray crosses at least the
// recovery depth of the ellipsoid come back, almost nothing else changes, and the cameras that
// missed nothing gain almost nothing (the hull of the others is larger than the ellipsoid only
// under the subject, see AddedUnderTheSubject).
TEST(MultiViewRecovery, BringsBackTheBottomOneCameraMissed) {
  const std::vector<Camera> cameras = Ring();
  const std::vector<cv::Mat> truth = RenderAll(cameras);
  std::vector<cv::Mat> masks = RenderAll(cameras);
  SilhouetteOptions options;  // multiview_depth 0.04, multiview_band 0.2
  int deep = 0;
  const int cleared = EraseBottom(cameras[0], options.multiview_depth, &masks[0], &deep);
  ASSERT_GT(cleared, 200);
  ASSERT_GT(deep, 100) << "cleared " << cleared;

  const std::vector<int> added =
      RecoverFromOtherViews(cameras, std::vector<bool>(8, true), options, &masks);
  // Every deep pixel is found; the chord of the rest is shorter than the depth.
  const int still_missing = cv::countNonZero(truth[0] & ~masks[0]);
  const int wrongly_added = cv::countNonZero(masks[0] & ~truth[0]);
  EXPECT_LE(still_missing, cleared - deep) << "cleared " << cleared << ", deep " << deep;
  EXPECT_GE(added[0], cleared - still_missing);
  EXPECT_LE(wrongly_added, 40);
  // 0.5 % of the silhouette's 7,900 pixels
  for (int c = 0; c < 8; ++c)
    EXPECT_LE(AddedUnderTheSubject(cameras[c], masks[c], truth[c]), 40) << "camera " << c;
}

// The same at 960 pixels, where the hull that says which rays to test is carved from the
// silhouettes max-pooled by 3: every deep pixel still comes back, and the pixels added under the
// subject stay about as many per image area (measured: at most 381, in camera 0).
TEST(MultiViewRecovery, WorksTheSameOnLargeImages) {
  const std::vector<Camera> cameras = Ring(0, 960);
  const std::vector<cv::Mat> truth = RenderAll(cameras);
  std::vector<cv::Mat> masks = RenderAll(cameras);
  SilhouetteOptions options;
  int deep = 0;
  const int cleared = EraseBottom(cameras[0], options.multiview_depth, &masks[0], &deep);
  ASSERT_GT(deep, 900) << "cleared " << cleared;
  RecoverFromOtherViews(cameras, std::vector<bool>(8, true), options, &masks);
  EXPECT_LE(cv::countNonZero(truth[0] & ~masks[0]), cleared - deep);
  for (int c = 0; c < 8; ++c)
    EXPECT_LE(AddedUnderTheSubject(cameras[c], masks[c], truth[c]), 9 * 50) << "camera " << c;
}

// Missed higher up than the band: left alone. A user's mask (not editable): left alone.
TEST(MultiViewRecovery, LeavesAboveTheBandAndUsersMasksAlone) {
  const std::vector<Camera> cameras = Ring();
  const std::vector<cv::Mat> truth = RenderAll(cameras);
  std::vector<cv::Mat> masks = RenderAll(cameras);
  const auto waist = [](const Eigen::Vector3d& p, double) { return p.z() > 0.8 && p.z() < 1.0; };
  const int cleared_waist = Erase(cameras[0], waist, &masks[0]);
  int deep = 0;
  const int cleared_bottom = EraseBottom(cameras[1], 0.04, &masks[1], &deep);
  ASSERT_GT(cleared_waist, 600);
  ASSERT_GT(cleared_bottom, 200);
  const std::vector<cv::Mat> before = {masks[0].clone(), masks[1].clone()};
  std::vector<bool> editable(8, true);
  editable[1] = false;
  RecoverFromOtherViews(cameras, editable, SilhouetteOptions{}, &masks);
  EXPECT_EQ(cv::countNonZero(truth[0] & ~masks[0]), cleared_waist);
  EXPECT_LE(AddedUnderTheSubject(cameras[0], masks[0], truth[0]), 40);
  EXPECT_EQ(CountDifferent(masks[1], before[1]), 0);
}

// Off (depth 0), or too few cameras with a silhouette: nothing changes.
TEST(MultiViewRecovery, DoesNothingWhenOffOrWithTooFewViews) {
  const std::vector<Camera> cameras = Ring();
  std::vector<cv::Mat> masks = RenderAll(cameras);
  int deep = 0;
  EraseBottom(cameras[0], 0.04, &masks[0], &deep);
  const cv::Mat erased = masks[0].clone();
  SilhouetteOptions off;
  off.multiview_depth = 0;
  EXPECT_EQ(RecoverFromOtherViews(cameras, std::vector<bool>(8, true), off, &masks)[0], 0);
  EXPECT_EQ(CountDifferent(masks[0], erased), 0);

  std::vector<Camera> three(cameras.begin(), cameras.begin() + 3);
  std::vector<cv::Mat> few = {erased.clone(), masks[1].clone(),
                              cv::Mat::zeros(320, 320, CV_8U)};
  EXPECT_EQ(RecoverFromOtherViews(three, std::vector<bool>(3, true), SilhouetteOptions{}, &few),
            std::vector<int>(3, 0));
  EXPECT_EQ(CountDifferent(few[0], erased), 0);
  EXPECT_THROW(RecoverFromOtherViews(three, std::vector<bool>(2, true), SilhouetteOptions{}, &few),
               std::invalid_argument);
  few[1] = cv::Mat::zeros(100, 100, CV_8U);  // not its camera's size
  EXPECT_THROW(RecoverFromOtherViews(three, std::vector<bool>(3, true), SilhouetteOptions{}, &few),
               std::invalid_argument);
}

}  // namespace
}  // namespace meshcap

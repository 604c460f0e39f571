#include "track/patch_align.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>

namespace meshcap {
namespace {

// A smooth texture known in closed form, so a shifted copy is exact at sub-pixel shifts.
float Texture(double x, double y) {
  return static_cast<float>(128 + 40 * std::sin(0.45 * x + 0.3) * std::cos(0.38 * y - 0.2) +
                            30 * std::sin(0.21 * x + 0.33 * y + 1.0) +
                            20 * std::cos(0.7 * x - 0.5 * y));
}

// image(x, y) = Texture(x - shift) inside the disc (centre, radius) when `moving_disc`, the
// static Texture(x + 17, y) elsewhere (a background that does not move).
cv::Mat Render(int size, const Eigen::Vector2d& shift, bool moving_disc = false,
               const Eigen::Vector2d& centre = {}, double radius = 0) {
  cv::Mat image(size, size, CV_32FC1);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const bool inside = !moving_disc || (Eigen::Vector2d(x, y) - centre - shift).norm() < radius;
      image.at<float>(y, x) =
          inside ? Texture(x - shift.x(), y - shift.y()) : Texture(0.8 * y + 5, 1.3 * x - 7);
    }
  return image;
}

TEST(AlignPatch, RecoversASubPixelShiftFromAGuessOnePixelOff) {
  const cv::Mat a = Render(64, {0, 0});
  const Eigen::Vector2d shift(1.37, -0.62);
  const cv::Mat b = Render(64, shift);
  const Eigen::Vector2f point(30.4f, 31.8f);
  const Eigen::Vector2f guess = point + Eigen::Vector2f(1.37f + 0.8f, -0.62f - 0.6f);
  const PatchAlignResult r = AlignPatch(a, cv::Mat(), point, b, guess, {});
  ASSERT_TRUE(r.ok);
  EXPECT_NEAR(r.point.x(), point.x() + shift.x(), 0.02);
  EXPECT_NEAR(r.point.y(), point.y() + shift.y(), 0.02);
  EXPECT_LT(r.rms, 0.5);
}

TEST(AlignPatch, ABrightnessOffsetDoesNotMoveTheResult) {
  const cv::Mat a = Render(64, {0, 0});
  cv::Mat b = Render(64, {0.5, 0.25}) + 25.0f;
  const Eigen::Vector2f point(32, 32);
  const PatchAlignResult r = AlignPatch(a, cv::Mat(), point, b, point, {});
  ASSERT_TRUE(r.ok);
  EXPECT_NEAR(r.point.x(), 32.5, 0.02);
  EXPECT_NEAR(r.point.y(), 32.25, 0.02);
}

TEST(AlignPatch, TheMaskKeepsAStaticBackgroundOutOfTheWindow) {
  // A textured disc moves by (1.2, 0.4) over a static background as textured; the point sits
  // 1 px inside its outline, so a third of the 9 x 9 window is background.
  const Eigen::Vector2d centre(32, 32), shift(1.2, 0.4);
  const double radius = 12;
  const cv::Mat a = Render(64, {0, 0}, true, centre, radius);
  const cv::Mat b = Render(64, shift, true, centre, radius);
  cv::Mat mask(64, 64, CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x)
      if ((Eigen::Vector2d(x, y) - centre).norm() < radius) mask.at<uint8_t>(y, x) = 255;
  const Eigen::Vector2f point(43, 32);
  const Eigen::Vector2f guess = point + Eigen::Vector2f(0.6f, 0.2f);  // a flow that lags by half
  PatchAlignOptions options;
  options.min_mask_fraction = 0.3;
  const PatchAlignResult masked = AlignPatch(a, mask, point, b, guess, options);
  ASSERT_TRUE(masked.ok);
  EXPECT_NEAR(masked.point.x(), 44.2, 0.05);
  EXPECT_NEAR(masked.point.y(), 32.4, 0.05);
  // Without the mask the static half pulls the window back: the error is at least 0.2 px.
  const PatchAlignResult unmasked = AlignPatch(a, cv::Mat(), point, b, guess, options);
  if (unmasked.point.allFinite())
    EXPECT_GT((unmasked.point - Eigen::Vector2f(44.2f, 32.4f)).norm(), 0.2f);
}

TEST(AlignPatch, AFlatWindowOrAFarMatchIsRejected) {
  const cv::Mat flat(64, 64, CV_32FC1, cv::Scalar(100));
  const PatchAlignResult r = AlignPatch(flat, cv::Mat(), {32, 32}, flat, {32, 32}, {});
  EXPECT_FALSE(r.ok);
  EXPECT_LT(r.min_texture, 1e-6);
  // The true shift is 4 px but only 1.5 px from the guess are allowed: the result is refused.
  const cv::Mat a = Render(64, {0, 0}), b = Render(64, {4, 0});
  PatchAlignOptions options;
  options.max_shift_px = 1.5;
  const PatchAlignResult far = AlignPatch(a, cv::Mat(), {30, 30}, b, {30, 30}, options);
  EXPECT_FALSE(far.ok);
}

TEST(AlignTemplate, OneTemplateFollowsItsPointThroughSeveralFrames) {
  // The anchor use: a window prepared at the first frame, aligned in frames shifted by known
  // amounts, each from a guess 0.7 px off.
  const cv::Mat first = Render(64, {0, 0});
  const Eigen::Vector2f point(31.3f, 33.6f);
  const PatchTemplate patch = MakePatchTemplate(first, cv::Mat(), point, {});
  ASSERT_TRUE(patch.usable);
  EXPECT_EQ(patch.window, 81);
  EXPECT_EQ(patch.texels.size(), 81u);
  for (const Eigen::Vector2d shift :
       {Eigen::Vector2d(0.4, 0.1), Eigen::Vector2d(1.9, -0.8), Eigen::Vector2d(-2.6, 1.4)}) {
    const cv::Mat frame = Render(64, shift);
    const Eigen::Vector2f truth = point + shift.cast<float>();
    const PatchAlignResult r =
        AlignTemplate(patch, frame, truth + Eigen::Vector2f(0.5f, -0.5f), {});
    ASSERT_TRUE(r.ok);
    EXPECT_NEAR(r.point.x(), truth.x(), 0.02);
    EXPECT_NEAR(r.point.y(), truth.y(), 0.02);
  }
}

TEST(AlignOnLine, KeepsOnlyTheMoveAlongTheLine) {
  const cv::Mat a = Render(64, {0, 0});
  const Eigen::Vector2d shift(1.2, 0.7);
  const cv::Mat b = Render(64, shift);
  const Eigen::Vector2f point(32, 30);
  const Eigen::Vector2f truth = point + shift.cast<float>();
  const Eigen::Vector2f direction = Eigen::Vector2f(2, 1).normalized();
  const Eigen::Vector2f normal(-direction.y(), direction.x());
  // The line through the true pixel: the result is the true pixel.
  const Eigen::Vector2f guess = truth + 0.6f * direction + 0.3f * normal;
  PatchAlignResult r =
      AlignOnLine(a, cv::Mat(), point, b, guess, truth - 3.0f * direction, direction, {});
  ASSERT_TRUE(r.ok);
  EXPECT_NEAR((r.point - truth).norm(), 0.0, 0.03);
  // A line 0.3 px beside it: the foot of the perpendicular from the true pixel.
  r = AlignOnLine(a, cv::Mat(), point, b, guess, truth + 0.3f * normal, direction, {});
  ASSERT_TRUE(r.ok);
  EXPECT_NEAR((r.point - truth).dot(normal), 0.3, 0.01);
  EXPECT_NEAR((r.point - truth).dot(direction), 0.0, 0.03);
}

TEST(PatchAlignOptions, CheckNamesTheField) {
  PatchAlignOptions options;
  std::string error;
  EXPECT_TRUE(options.Check(&error));
  options.radius = 0;
  EXPECT_FALSE(options.Check(&error));
  EXPECT_NE(error.find("radius"), std::string::npos);
}

}  // namespace
}  // namespace meshcap

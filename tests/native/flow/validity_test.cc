#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "flow/flow.h"

namespace meshcap {
namespace {

constexpr int kW = 64, kH = 48, kShift = 2;

double Pattern(int x, int y) {
  return 128 + 60 * std::sin(0.7 * x + 0.3 * y) + 40 * std::cos(0.45 * y - 0.2 * x);
}

// a(x, y) = P(x, y), b(x, y) = P(x - 2, y): a(x) = b(x + (2, 0)) exactly.
struct ShiftedPair {
  cv::Mat a, b, forward, backward;
  ShiftedPair()
      : a(kH, kW, CV_8UC1),
        b(kH, kW, CV_8UC1),
        forward(kH, kW, CV_32FC2, cv::Scalar(kShift, 0)),
        backward(kH, kW, CV_32FC2, cv::Scalar(-kShift, 0)) {
    for (int y = 0; y < kH; ++y) {
      for (int x = 0; x < kW; ++x) {
        a.at<uchar>(y, x) = cv::saturate_cast<uchar>(Pattern(x, y));
        b.at<uchar>(y, x) = cv::saturate_cast<uchar>(Pattern(x - kShift, y));
      }
    }
  }
};

// 255 where x + 2 stays inside the image and (x, y) is not in `excluded` (a's coordinates).
cv::Mat Expected(const cv::Rect& excluded) {
  cv::Mat expected(kH, kW, CV_8U, cv::Scalar(255));
  expected.colRange(kW - kShift, kW).setTo(0);
  expected(excluded).setTo(0);
  return expected;
}

int Differences(const cv::Mat& x, const cv::Mat& y) { return cv::countNonZero(x != y); }

TEST(FlowValidityMask, ConsistentShiftIsValidWhereTheTargetIsInside) {
  const ShiftedPair pair;
  const cv::Mat mask = FlowValidityMask(pair.forward, pair.backward, pair.a, pair.b, {});
  ASSERT_EQ(mask.type(), CV_8UC1);
  EXPECT_EQ(Differences(mask, Expected(cv::Rect())), 0);
}

TEST(FlowValidityMask, FlagsExactlyTheForwardBackwardInconsistentRegion) {
  ShiftedPair pair;
  const cv::Rect region(10, 5, 12, 9);                                   // in a
  pair.backward(region + cv::Point(kShift, 0)).setTo(cv::Scalar(3, 0));  // fb error 5 px
  const cv::Mat mask = FlowValidityMask(pair.forward, pair.backward, pair.a, pair.b, {});
  EXPECT_EQ(Differences(mask, Expected(region)), 0);
  // A tolerance above the inconsistency accepts it again.
  FlowValidityOptions loose;
  loose.max_fb_error = 5.5;
  EXPECT_EQ(Differences(FlowValidityMask(pair.forward, pair.backward, pair.a, pair.b, loose),
                        Expected(cv::Rect())),
            0);
}

TEST(FlowValidityMask, WarpTestFlagsPixelsWhosePartnerDiffers) {
  ShiftedPair pair;
  const cv::Rect region(30, 20, 8, 10);  // in a
  cv::Mat target = pair.b(region + cv::Point(kShift, 0));
  cv::Mat inverted = 255 - target;
  inverted.copyTo(target);
  // Keep only pixels that really changed by more than the tolerance in the expectation.
  cv::Mat expected = Expected(cv::Rect());
  for (int y = region.y; y < region.br().y; ++y) {
    for (int x = region.x; x < region.br().x; ++x) {
      if (std::abs(int(pair.a.at<uchar>(y, x)) - int(pair.b.at<uchar>(y, x + kShift))) > 25) {
        expected.at<uchar>(y, x) = 0;
      }
    }
  }
  ASSERT_GT(cv::countNonZero(expected(region) == 0), region.area() / 2);
  const cv::Mat mask = FlowValidityMask(pair.forward, pair.backward, pair.a, pair.b, {});
  EXPECT_EQ(Differences(mask, expected), 0);
}

TEST(FlowValidityMask, TargetsOutsideTheSilhouetteOfBAreInvalid) {
  const ShiftedPair pair;
  cv::Mat silhouette(kH, kW, CV_8U, cv::Scalar(255));
  silhouette.colRange(0, 20).setTo(0);  // b's background: x < 20
  const cv::Mat mask =
      FlowValidityMask(pair.forward, pair.backward, pair.a, pair.b, {}, silhouette);
  EXPECT_EQ(Differences(mask, Expected(cv::Rect(0, 0, 20 - kShift, kH))), 0);
}

TEST(FlowValidityMask, NonFiniteFlowIsInvalid) {
  ShiftedPair pair;
  pair.forward.at<cv::Vec2f>(7, 9) = {std::numeric_limits<float>::quiet_NaN(), 0};
  const cv::Mat mask = FlowValidityMask(pair.forward, pair.backward, pair.a, pair.b, {});
  EXPECT_EQ(Differences(mask, Expected(cv::Rect(9, 7, 1, 1))), 0);
}

TEST(FlowValidityMask, RejectsMismatchedInputs) {
  const ShiftedPair pair;
  EXPECT_THROW(FlowValidityMask(pair.forward, pair.backward.rowRange(0, 10), pair.a, pair.b, {}),
               std::invalid_argument);
  EXPECT_THROW(
      FlowValidityMask(pair.forward, pair.backward, pair.a, pair.b, {}, cv::Mat(5, 5, CV_8U)),
      std::invalid_argument);
  FlowValidityOptions bad;
  bad.max_warp_error = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(FlowValidityMask(pair.forward, pair.backward, pair.a, pair.b, bad),
               std::invalid_argument);
}

}  // namespace
}  // namespace meshcap

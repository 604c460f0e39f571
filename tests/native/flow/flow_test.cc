#include "flow/flow.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "io/flo.h"
#include "test_support.h"

namespace meshcap {
namespace {

// A smooth random texture T(x, y) in grey levels, evaluated analytically so that warped copies
// carry no interpolation error.
class Texture {
 public:
  explicit Texture(unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> freq(0.05, 0.6), phase(0, 2 * M_PI), amp(8, 22);
    for (int i = 0; i < 24; ++i) {
      const double angle = phase(rng), f = freq(rng);
      waves_.push_back({f * std::cos(angle), f * std::sin(angle), phase(rng), amp(rng)});
    }
  }
  double operator()(double x, double y, int channel = 0) const {
    double value = 128;
    for (size_t i = 0; i < waves_.size(); ++i) {
      const Wave& w = waves_[(i + 7 * channel) % waves_.size()];
      value += w.amp * std::sin(w.kx * x + w.ky * y + w.phase + channel);
    }
    return std::clamp(value, 0.0, 255.0);
  }

 private:
  struct Wave {
    double kx, ky, phase, amp;
  };
  std::vector<Wave> waves_;
};

// The ground truth of the synthetic pair: a smooth, non-uniform warp (pixels).
cv::Vec2f TrueFlow(double x, double y, int w, int h) {
  return {float(1.6 + 0.9 * std::sin(2 * M_PI * x / w) + 0.3 * std::cos(2 * M_PI * y / h)),
          float(-0.8 + 0.7 * std::cos(2 * M_PI * y / h) + 0.2 * std::sin(2 * M_PI * x / w))};
}

// b(x) = T(x), a(x) = T(x + u(x)), so a(x) = b(x + u(x)) exactly: the flow a -> b is u.
void SyntheticPair(int w, int h, int channels, cv::Mat* a, cv::Mat* b) {
  const Texture texture(7);
  *a = cv::Mat(h, w, CV_8UC(channels));
  *b = cv::Mat(h, w, CV_8UC(channels));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const cv::Vec2f u = TrueFlow(x, y, w, h);
      for (int c = 0; c < channels; ++c) {
        a->ptr<uchar>(y)[x * channels + c] =
            cv::saturate_cast<uchar>(texture(x + u[0], y + u[1], c));
        b->ptr<uchar>(y)[x * channels + c] = cv::saturate_cast<uchar>(texture(x, y, c));
      }
    }
  }
}

// AEPE against TrueFlow, leaving out a border where the true target may leave the image.
double SyntheticAepe(const cv::Mat& flow, int border) {
  double sum = 0;
  int count = 0;
  for (int y = border; y < flow.rows - border; ++y) {
    for (int x = border; x < flow.cols - border; ++x) {
      const cv::Vec2f e = flow.at<cv::Vec2f>(y, x) - TrueFlow(x, y, flow.cols, flow.rows);
      sum += std::hypot(e[0], e[1]);
      ++count;
    }
  }
  return sum / count;
}

double MiddleburyAepe(const cv::Mat& flow, const cv::Mat& truth) {
  double sum = 0;
  int count = 0;
  for (int y = 0; y < truth.rows; ++y) {
    for (int x = 0; x < truth.cols; ++x) {
      const cv::Vec2f t = truth.at<cv::Vec2f>(y, x);
      if (!std::isfinite(t[0])) continue;
      const cv::Vec2f e = flow.at<cv::Vec2f>(y, x) - t;
      sum += std::hypot(e[0], e[1]);
      ++count;
    }
  }
  return sum / count;
}

FlowOptions Options(FlowBackend backend) {
  FlowOptions options;
  options.backend = backend;
  return options;
}

class FlowBackends : public ::testing::TestWithParam<FlowBackend> {};

TEST_P(FlowBackends, RecoversASmoothSyntheticWarp) {
  cv::Mat a, b;
  SyntheticPair(160, 128, 1, &a, &b);
  const cv::Mat flow = ComputeFlow(a, b, Options(GetParam()));
  ASSERT_EQ(flow.type(), CV_32FC2);
  ASSERT_EQ(flow.size(), a.size());
  const double aepe = SyntheticAepe(flow, 8);
  RecordProperty("aepe", std::to_string(aepe));
  // Flow magnitudes are 0.5-3 px; measured: brox 0.023, fast 0.041.
  EXPECT_LT(aepe, GetParam() == FlowBackend::kBrox ? 0.035 : 0.045) << FlowBackendName(GetParam());
}

TEST_P(FlowBackends, RecoversTheWarpOfAColourPair) {
  cv::Mat a, b;
  SyntheticPair(160, 128, 3, &a, &b);
  const double aepe = SyntheticAepe(ComputeFlow(a, b, Options(GetParam())), 8);
  RecordProperty("aepe", std::to_string(aepe));
  EXPECT_LT(aepe, GetParam() == FlowBackend::kBrox ? 0.035 : 0.045) << FlowBackendName(GetParam());
}

// A textured disc of radius 10 px moving 4 px right over a still textured background, like a
// limb a few pixels wide at 320 px. Returns the mean x flow over the disc's pixels of a (the
// whole disc is within 10 px of its outline); subject_only masks each image by its own disc.
double DiscFlowX(FlowBackend backend, bool subject_only) {
  const Texture subject(3), background(11);
  const int w = 96, h = 80;
  const double cx = 44, cy = 40, r = 10, shift = 4;
  cv::Mat a(h, w, CV_8UC1), b(h, w, CV_8UC1), mask_a(h, w, CV_8UC1), mask_b(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const bool in_a = std::hypot(x - cx, y - cy) < r, in_b = std::hypot(x - cx - shift, y - cy) < r;
      a.at<uchar>(y, x) = cv::saturate_cast<uchar>(in_a ? subject(x, y) : background(x, y));
      b.at<uchar>(y, x) =
          cv::saturate_cast<uchar>(in_b ? subject(x - shift, y) : background(x, y));
      mask_a.at<uchar>(y, x) = in_a ? 255 : 0;
      mask_b.at<uchar>(y, x) = in_b ? 255 : 0;
    }
  }
  const cv::Mat flow = subject_only
                           ? ComputeFlow(SubjectOnly(a, mask_a), SubjectOnly(b, mask_b),
                                         Options(backend))
                           : ComputeFlow(a, b, Options(backend));
  double sum = 0;
  int count = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (mask_a.at<uchar>(y, x)) sum += flow.at<cv::Vec2f>(y, x)[0], ++count;
  return sum / count;
}

TEST_P(FlowBackends, SubjectOnlyFlowIsNotHeldBackByTheStillBackground) {
  const double whole = DiscFlowX(GetParam(), false), subject = DiscFlowX(GetParam(), true);
  RecordProperty("whole_image", std::to_string(whole));
  RecordProperty("subject_only", std::to_string(subject));
  std::printf("%s: disc's mean flow %.3f px on the whole image, %.3f px subject only (true 4)\n",
              FlowBackendName(GetParam()), whole, subject);
  // Measured: brox 3.52 -> 3.99 px, fast 2.78 -> 4.00 px.
  EXPECT_LT(whole, 3.7);
  EXPECT_NEAR(subject, 4.0, 0.1);
}

TEST_P(FlowBackends, IdenticalImagesGiveZeroFlow) {
  cv::Mat a, b;
  SyntheticPair(96, 80, 3, &a, &b);
  const cv::Mat flow = ComputeFlow(a, a, Options(GetParam()));
  double min = 0, max = 0;
  cv::minMaxLoc(flow.reshape(1), &min, &max);
  EXPECT_LT(std::max(-min, max), 1e-3) << FlowBackendName(GetParam());
}

TEST_P(FlowBackends, RubberWhaleIsAccurate) {
  const auto dir = testing::SourceDir() / "data/middlebury/RubberWhale";
  const cv::Mat a = cv::imread((dir / "frame10.png").string(), cv::IMREAD_COLOR);
  const cv::Mat b = cv::imread((dir / "frame11.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(a.empty());
  const cv::Mat truth = ReadFlo(dir / "flow10.flo");
  const double aepe = MiddleburyAepe(ComputeFlow(a, b, Options(GetParam())), truth);
  RecordProperty("aepe", std::to_string(aepe));
  // Measured: brox 0.088 px, fast 0.172 px (OpenCV DeepFlow: 0.120, DIS medium: 0.216).
  EXPECT_LT(aepe, GetParam() == FlowBackend::kBrox ? 0.10 : 0.18) << FlowBackendName(GetParam());
}

TEST_P(FlowBackends, FloatAndByteInputsAgree) {
  cv::Mat a, b, fa, fb;
  SyntheticPair(96, 80, 1, &a, &b);
  a.convertTo(fa, CV_32F);
  b.convertTo(fb, CV_32F);
  const FlowOptions options = Options(GetParam());
  EXPECT_LT(cv::norm(ComputeFlow(a, b, options), ComputeFlow(fa, fb, options), cv::NORM_INF), 1e-4);
}

INSTANTIATE_TEST_SUITE_P(Flow, FlowBackends,
                         ::testing::Values(FlowBackend::kBrox, FlowBackend::kFast),
                         [](const auto& info) { return std::string(FlowBackendName(info.param)); });

void ExpectInvalid(const std::function<void()>& call, const std::string& words) {
  try {
    call();
    FAIL() << "expected std::invalid_argument mentioning '" << words << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(ComputeFlow, RejectsBadInputsWithAClearMessage) {
  const cv::Mat a(40, 50, CV_8UC1, cv::Scalar(10)), b(41, 50, CV_8UC1, cv::Scalar(10));
  for (FlowBackend backend : {FlowBackend::kBrox, FlowBackend::kFast}) {
    const FlowOptions options = Options(backend);
    ExpectInvalid([&] { ComputeFlow(a, b, options); }, "differ in size");
    ExpectInvalid([&] { ComputeFlow(cv::Mat(), a, options); }, "image a is empty");
    ExpectInvalid([&] { ComputeFlow(a, cv::Mat(), options); }, "image b is empty");
    ExpectInvalid([&] { ComputeFlow(a, cv::Mat(40, 50, CV_8UC3), options); }, "type");
    ExpectInvalid([&] { ComputeFlow(cv::Mat(40, 50, CV_8UC2), cv::Mat(40, 50, CV_8UC2), options); },
                  "channels");
    cv::Mat nan_image(40, 50, CV_32FC1, cv::Scalar(1));
    nan_image.at<float>(3, 4) = std::numeric_limits<float>::quiet_NaN();
    ExpectInvalid([&] { ComputeFlow(nan_image, nan_image, options); }, "non-finite");
  }
}

TEST(FlowOptions, NonFiniteOrOutOfRangeParametersAreRejected) {
  const cv::Mat a(40, 50, CV_8UC1, cv::Scalar(10));
  FlowOptions options = Options(FlowBackend::kBrox);
  std::string error;
  EXPECT_TRUE(options.Check(&error)) << error;
  EXPECT_TRUE(Options(FlowBackend::kFast).Check(&error)) << error;

  options.alpha = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(options.Check(&error));
  EXPECT_NE(error.find("alpha"), std::string::npos) << error;
  ExpectInvalid([&] { ComputeFlow(a, a, options); }, "FlowOptions.alpha is not finite");

  options = Options(FlowBackend::kBrox);
  options.gamma = std::numeric_limits<double>::infinity();
  ExpectInvalid([&] { ComputeFlow(a, a, options); }, "FlowOptions.gamma is not finite");
  options = Options(FlowBackend::kBrox);
  options.eta = 0.4;
  ExpectInvalid([&] { ComputeFlow(a, a, options); }, "FlowOptions.eta");
  options = Options(FlowBackend::kBrox);
  options.omega = 2.0;
  ExpectInvalid([&] { ComputeFlow(a, a, options); }, "FlowOptions.omega");
  options = Options(FlowBackend::kBrox);
  options.median_size = 4;
  ExpectInvalid([&] { ComputeFlow(a, a, options); }, "FlowOptions.median_size");
  options = Options(FlowBackend::kFast);
  options.dis_refinement_alpha = -std::numeric_limits<double>::infinity();
  ExpectInvalid([&] { ComputeFlow(a, a, options); }, "dis_refinement_alpha");
}

TEST(SubjectOnly, SetsTheBackgroundToGreyAndKeepsTheSubject) {
  cv::Mat image(6, 8, CV_8UC3, cv::Scalar(10, 20, 30)), mask = cv::Mat::zeros(6, 8, CV_8UC1);
  mask(cv::Rect(2, 1, 3, 2)).setTo(255);
  const cv::Mat out = SubjectOnly(image, mask);
  EXPECT_EQ(out.at<cv::Vec3b>(1, 2), cv::Vec3b(10, 20, 30));
  EXPECT_EQ(out.at<cv::Vec3b>(0, 0), cv::Vec3b(128, 128, 128));
  EXPECT_EQ(cv::countNonZero(out.reshape(1) == 128), (48 - 6) * 3);
  EXPECT_EQ(image.at<cv::Vec3b>(0, 0), cv::Vec3b(10, 20, 30));  // the input is untouched
  ExpectInvalid([&] { SubjectOnly(image, cv::Mat::zeros(6, 7, CV_8UC1)); }, "silhouette");
}

TEST(FlowBackendName, ParsesBothWaysAndRejectsUnknownNames) {
  EXPECT_EQ(ParseFlowBackend("brox"), FlowBackend::kBrox);
  EXPECT_EQ(ParseFlowBackend("fast"), FlowBackend::kFast);
  EXPECT_STREQ(FlowBackendName(FlowBackend::kBrox), "brox");
  ExpectInvalid([] { ParseFlowBackend("tvl1"); }, "'tvl1'");
}

}  // namespace
}  // namespace meshcap

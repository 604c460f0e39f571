#include "io/flo.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "test_support.h"

namespace meshcap {
namespace {

cv::Mat RampFlow(int width, int height) {
  cv::Mat flow(height, width, CV_32FC2);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x)
      flow.at<cv::Vec2f>(y, x) = {0.25f * x - 1.0f, -0.5f * y + 0.125f};
  }
  return flow;
}

TEST(Flo, RoundTripKeepsSizeAndValues) {
  const cv::Mat flow = RampFlow(7, 5);
  const auto path = testing::ScratchDir("flo_roundtrip") / "a.flo";
  WriteFlo(path, flow);
  EXPECT_EQ(std::filesystem::file_size(path), 12u + 7 * 5 * 8);
  const cv::Mat read = ReadFlo(path);
  ASSERT_EQ(read.type(), CV_32FC2);
  ASSERT_EQ(read.size(), cv::Size(7, 5));
  EXPECT_EQ(cv::norm(read, flow, cv::NORM_INF), 0.0);
}

TEST(Flo, HeaderHoldsMagicWidthHeight) {
  const auto path = testing::ScratchDir("flo_header") / "a.flo";
  WriteFlo(path, RampFlow(3, 2));
  std::ifstream in(path, std::ios::binary);
  float magic = 0;
  int32_t width = 0, height = 0;
  in.read(reinterpret_cast<char*>(&magic), 4);
  in.read(reinterpret_cast<char*>(&width), 4);
  in.read(reinterpret_cast<char*>(&height), 4);
  EXPECT_EQ(magic, 202021.25f);
  EXPECT_EQ(width, 3);
  EXPECT_EQ(height, 2);
}

TEST(Flo, UnknownMarkerBecomesNanAndNanIsWrittenAsUnknown) {
  cv::Mat flow = RampFlow(4, 3);
  flow.at<cv::Vec2f>(1, 2) = {std::nanf(""), 0.0f};
  const auto dir = testing::ScratchDir("flo_unknown");
  WriteFlo(dir / "a.flo", flow);
  // The file holds the Middlebury marker (> 1e9), not a NaN.
  std::ifstream in(dir / "a.flo", std::ios::binary);
  in.seekg(12 + (1 * 4 + 2) * 8);
  float u = 0;
  in.read(reinterpret_cast<char*>(&u), 4);
  EXPECT_GT(u, 1e9f);
  const cv::Mat read = ReadFlo(dir / "a.flo");
  EXPECT_TRUE(std::isnan(read.at<cv::Vec2f>(1, 2)[0]));
  EXPECT_TRUE(std::isnan(read.at<cv::Vec2f>(1, 2)[1]));  // both components are unknown
  EXPECT_FLOAT_EQ(read.at<cv::Vec2f>(1, 1)[0], 0.25f - 1.0f);
}

TEST(Flo, MiddleburyGroundTruthHasUnknownPixels) {
  const cv::Mat gt = ReadFlo(testing::SourceDir() / "data/middlebury/RubberWhale/flow10.flo");
  ASSERT_EQ(gt.size(), cv::Size(584, 388));
  int unknown = 0;
  for (int y = 0; y < gt.rows; ++y) {
    for (int x = 0; x < gt.cols; ++x) unknown += std::isnan(gt.at<cv::Vec2f>(y, x)[0]);
  }
  // RubberWhale's ground truth leaves occluded/uncertain pixels unknown.
  EXPECT_GT(unknown, 1000);
  EXPECT_LT(unknown, gt.rows * gt.cols / 2);
}

TEST(Flo, TruncatedFileIsRejectedNamingTheFile) {
  const auto dir = testing::ScratchDir("flo_truncated");
  WriteFlo(dir / "t.flo", RampFlow(10, 10));
  std::filesystem::resize_file(dir / "t.flo", 12 + 10 * 8 * 5 + 3);
  try {
    ReadFlo(dir / "t.flo");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("t.flo"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
}

TEST(Flo, WrongMagicAndMissingFileAreRejected) {
  const auto dir = testing::ScratchDir("flo_magic");
  testing::WriteText(dir / "bad.flo", "this is not a flow file at all");
  EXPECT_THROW(ReadFlo(dir / "bad.flo"), std::invalid_argument);
  EXPECT_THROW(ReadFlo(dir / "missing.flo"), std::invalid_argument);
  EXPECT_THROW(WriteFlo(dir / "e.flo", cv::Mat()), std::invalid_argument);
  EXPECT_THROW(WriteFlo(dir / "e.flo", cv::Mat(2, 2, CV_32FC1, 0.0f)), std::invalid_argument);
}

}  // namespace
}  // namespace meshcap

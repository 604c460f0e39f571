// A JPEG whose compressed data is damaged but still ends in its end-of-image marker: cv::imdecode
// returns an image for each of these (checked below), so only JpegDataIsWhole can refuse them.
#include "io/jpeg_data.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

namespace meshcap {
namespace {

std::vector<unsigned char> Encoded() {
  cv::Mat image(96, 128, CV_8UC3);
  cv::RNG(7).fill(image, cv::RNG::UNIFORM, 0, 255);
  std::vector<unsigned char> bytes;
  cv::imencode(".jpg", image, bytes);
  return bytes;
}

// The problem JpegDataIsWhole gives a damaged file that OpenCV decodes.
std::string Refused(const std::vector<unsigned char>& bytes) {
  EXPECT_FALSE(cv::imdecode(bytes, cv::IMREAD_COLOR).empty()) << "OpenCV refuses it itself";
  std::string problem;
  EXPECT_FALSE(JpegDataIsWhole(bytes, &problem));
  return problem;
}

TEST(JpegData, AWholeFilePasses) {
  std::string problem;
  EXPECT_TRUE(JpegDataIsWhole(Encoded(), &problem)) << problem;
  EXPECT_EQ(problem, "");
}

TEST(JpegData, ACutFileThatEndsInAnEndMarkerIsRefused) {
  std::vector<unsigned char> bytes = Encoded();
  bytes.resize(bytes.size() / 2);
  bytes.push_back(0xFF);
  bytes.push_back(0xD9);
  EXPECT_EQ(Refused(bytes), "corrupt JPEG data: premature end of data segment");
}

TEST(JpegData, OverwrittenBytesAreRefused) {
  std::vector<unsigned char> bytes = Encoded();
  std::fill(bytes.begin() + bytes.size() / 2, bytes.begin() + bytes.size() / 2 + 200, 0x55);
  // libjpeg reads garbage as codes until the marker, then finds bytes left over.
  EXPECT_EQ(Refused(bytes).rfind("corrupt JPEG data: ", 0), 0u);
}

TEST(JpegData, ZeroPaddingBeforeTheEndMarkerPasses) {
  // Some cameras and MJPEG dumps pad whole data with zeros before FF D9: libjpeg warns of
  // extraneous bytes, but the pixels are the file's own.
  std::vector<unsigned char> bytes = Encoded();
  const cv::Mat whole = cv::imdecode(bytes, cv::IMREAD_COLOR);
  bytes.insert(bytes.end() - 2, 16, 0x00);
  EXPECT_EQ(cv::norm(cv::imdecode(bytes, cv::IMREAD_COLOR), whole, cv::NORM_INF), 0);
  std::string problem;
  EXPECT_TRUE(JpegDataIsWhole(bytes, &problem)) << problem;
  // The same count of other bytes there is damage.
  std::fill(bytes.end() - 18, bytes.end() - 2, 0x55);
  EXPECT_FALSE(JpegDataIsWhole(bytes, &problem));
}

TEST(JpegData, AWholeProgressiveFilePasses) {
  cv::Mat image(96, 128, CV_8UC3);
  cv::RNG(3).fill(image, cv::RNG::UNIFORM, 0, 255);
  std::vector<unsigned char> bytes;
  cv::imencode(".jpg", image, bytes, {cv::IMWRITE_JPEG_PROGRESSIVE, 1});
  std::string problem;
  EXPECT_TRUE(JpegDataIsWhole(bytes, &problem)) << problem;
}

TEST(JpegData, NotAJpegCannotBeDecoded) {
  std::string problem;
  EXPECT_FALSE(JpegDataIsWhole({0xFF, 0xD8, 0xFF, 0x00, 0x01}, &problem));
  EXPECT_EQ(problem.rfind("cannot decode (", 0), 0u) << problem;
}

}  // namespace
}  // namespace meshcap

#include "io/capture.h"

#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "test_support.h"

namespace meshcap {
namespace {

namespace fs = std::filesystem;

Camera SmallCamera(const std::string& name) {
  Camera camera;
  camera.name = name;
  camera.width = 32;
  camera.height = 24;
  camera.K << 40, 0, 15.5, 0, 40, 11.5, 0, 0, 1;
  camera.t << 0, 0, 3;
  return camera;
}

// A capture with `frames[i]` frames for camera i, 32x24 PNGs.
fs::path MakeCapture(const std::string& name, const std::vector<int>& frames) {
  const fs::path root = testing::ScratchDir(name);
  Calibration calibration;
  for (size_t i = 0; i < frames.size(); ++i) {
    const Camera camera = SmallCamera("cam" + std::to_string(i));
    calibration.cameras.push_back(camera);
    fs::create_directories(root / "cameras" / camera.name);
    for (int f = 0; f < frames[i]; ++f) {
      char file[32];
      std::snprintf(file, sizeof(file), "%06d.png", f);
      cv::imwrite((root / "cameras" / camera.name / file).string(),
                  cv::Mat(24, 32, CV_8UC3, cv::Scalar(10 * f, 20, 30)));
    }
  }
  WriteCalibrationJson(calibration, root / "calibration.json");
  return root;
}

std::string ErrorOf(const fs::path& root, CaptureOptions options = {}) {
  try {
    OpenCapture(root, options);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Capture, ListsCamerasFramesAndOptionalFolders) {
  const fs::path root = MakeCapture("capture_ok", {3, 3});
  fs::create_directories(root / "backgrounds");
  cv::imwrite((root / "backgrounds" / "cam1.png").string(), cv::Mat(24, 32, CV_8UC3));
  testing::WriteText(root / "scan.obj", "v 0 0 0\n");
  const Capture capture = OpenCapture(root);
  ASSERT_EQ(capture.cameras.size(), 2u);
  EXPECT_EQ(capture.frame_count, 3);
  EXPECT_EQ(capture.cameras[0].frames.size(), 3u);
  EXPECT_EQ(capture.cameras[0].frames[2].filename(), "000002.png");
  EXPECT_FALSE(capture.cameras[0].background.has_value());
  ASSERT_TRUE(capture.cameras[1].background.has_value());
  EXPECT_EQ(capture.cameras[1].background->filename(), "cam1.png");
  ASSERT_TRUE(capture.scan.has_value());
  EXPECT_FALSE(capture.has_ground_truth);
  EXPECT_EQ(capture.CameraIndex("cam1"), 1);
}

TEST(Capture, DifferentFrameCountsAreRejectedWithTheCounts) {
  const fs::path root = MakeCapture("capture_counts", {3, 2});
  const std::string message = ErrorOf(root);
  EXPECT_NE(message.find("different frame counts (cam0: 3, cam1: 2)"), std::string::npos)
      << message;
}

TEST(Capture, TrimmingKeepsTheShortestAndWarns) {
  const fs::path root = MakeCapture("capture_trim", {3, 2});
  const Capture capture = OpenCapture(root, {.trim = true});
  EXPECT_EQ(capture.frame_count, 2);
  EXPECT_EQ(capture.cameras[0].frames.size(), 2u);
  ASSERT_EQ(capture.warnings.size(), 1u);
  EXPECT_NE(capture.warnings[0].find("trimmed to 2"), std::string::npos);
}

TEST(Capture, CalibratedCameraWithoutFramesIsNamed) {
  const fs::path root = MakeCapture("capture_missing", {2, 2});
  fs::remove_all(root / "cameras" / "cam1");
  const std::string message = ErrorOf(root);
  EXPECT_NE(message.find("camera 'cam1' is calibrated but has no frame folder or video"),
            std::string::npos)
      << message;
}

TEST(Capture, FramesWithoutCalibrationAreNamed) {
  const fs::path root = MakeCapture("capture_extra", {2, 2});
  fs::create_directories(root / "cameras" / "cam7");
  const std::string message = ErrorOf(root);
  EXPECT_NE(message.find("camera 'cam7' has frames but no calibration"), std::string::npos)
      << message;
}

TEST(Capture, FrameOfTheWrongSizeNamesFileAndSizes) {
  const fs::path root = MakeCapture("capture_size", {2, 2});
  cv::imwrite((root / "cameras" / "cam1" / "000000.png").string(), cv::Mat(20, 30, CV_8UC3));
  const std::string message = ErrorOf(root);
  EXPECT_NE(message.find("cam1/000000.png"), std::string::npos) << message;
  EXPECT_NE(message.find("frame 0 is 30x20 but calibration.json says 32x24"), std::string::npos)
      << message;
}

TEST(Capture, TruncatedImageIsReportedAsUnreadable) {
  const fs::path root = MakeCapture("capture_truncated", {2, 2});
  testing::WriteText(root / "cameras" / "cam0" / "000000.png", "\x89PNG\r\n");
  const std::string message = ErrorOf(root);
  EXPECT_NE(message.find("cam0/000000.png: camera 'cam0': cannot read frame 0"),
            std::string::npos)
      << message;
}

TEST(Capture, PlateOfTheWrongSizeIsRejected) {
  const fs::path root = MakeCapture("capture_plate", {2, 2});
  fs::create_directories(root / "backgrounds");
  cv::imwrite((root / "backgrounds" / "cam0.png").string(), cv::Mat(10, 10, CV_8UC3));
  const std::string message = ErrorOf(root);
  EXPECT_NE(message.find((root / "backgrounds" / "cam0.png").string() +
                         ": camera 'cam0': background plate is 10x10 but calibration.json says"),
            std::string::npos)
      << message;
  // An unreadable plate: named too, with why.
  testing::WriteText(root / "backgrounds" / "cam0.png", "not a png");
  const std::string unreadable = ErrorOf(root);
  EXPECT_NE(unreadable.find("cam0.png: camera 'cam0': cannot read background plate"),
            std::string::npos)
      << unreadable;
}

TEST(Capture, CalibrationWarningsReachTheCapture) {
  const fs::path root = MakeCapture("capture_calibration_warning", {2});
  std::ifstream in(root / "calibration.json");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  text.replace(text.find("\"dist\""), 6, "\"dsit\"");
  testing::WriteText(root / "calibration.json", text);
  const Capture capture = OpenCapture(root);
  ASSERT_EQ(capture.warnings.size(), 1u);
  EXPECT_NE(capture.warnings[0].find("calibration.json: camera 'cam0': unknown field 'dsit' "
                                     "ignored (did you mean 'dist'?)"),
            std::string::npos)
      << capture.warnings[0];
}

TEST(Capture, MissingCalibrationIsNamed) {
  const fs::path root = MakeCapture("capture_nocalib", {1});
  fs::remove(root / "calibration.json");
  EXPECT_NE(ErrorOf(root).find("calibration.json: missing"), std::string::npos);
}

}  // namespace
}  // namespace meshcap

#include "io/capture.h"

#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "io/calibration_import.h"
#include "test_support.h"
#include "util/error.h"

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
  // ... and where the shorter camera ends.
  EXPECT_NE(message.find("cam1 ends at cam1/000001.png"), std::string::npos) << message;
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
  // A video in a container MeshCap does not read is named as the likely cause.
  std::ofstream(root / "cameras" / "cam1.webm") << "webm";
  const std::string webm = ErrorOf(root);
  EXPECT_NE(webm.find(".mp4, .avi, .mkv or .mov; cam1.webm is not one of those)"),
            std::string::npos)
      << webm;
}

TEST(Capture, FramesWithoutCalibrationAreNamed) {
  const fs::path root = MakeCapture("capture_extra", {2, 2});
  fs::create_directories(root / "cameras" / "cam7");
  const std::string message = ErrorOf(root);
  EXPECT_NE(message.find("camera 'cam7' has frames but no calibration"), std::string::npos)
      << message;
  // cam7 is no misspelling of cam0 or cam1 (other numbers): no guess.
  EXPECT_EQ(message.find("did you mean"), std::string::npos) << message;
}

TEST(Capture, AMisspeltCameraFolderNamesTheCalibratedCameraItLikelyIs) {
  const fs::path root = MakeCapture("capture_misspelt", {2, 2});
  fs::rename(root / "cameras" / "cam1", root / "cameras" / "cam01");
  const std::string message = ErrorOf(root);
  EXPECT_NE(message.find((root / "cameras" / "cam01").string() +
                         ": camera 'cam01' has frames but no calibration in " +
                         (root / "calibration.json").string() +
                         " (did you mean 'cam1'? It is calibrated and has no frames)"),
            std::string::npos)
      << message;
  // A plate whose name differs by case is ignored, and the warning names the camera.
  fs::rename(root / "cameras" / "cam01", root / "cameras" / "cam1");
  fs::create_directories(root / "backgrounds");
  cv::imwrite((root / "backgrounds" / "Cam1.png").string(), cv::Mat(24, 32, CV_8UC3));
  const Capture capture = OpenCapture(root);
  ASSERT_EQ(capture.warnings.size(), 1u);
  EXPECT_NE(capture.warnings[0].find("plate ignored (did you mean 'cam1'?)"), std::string::npos)
      << capture.warnings[0];
  // A camera asked for by a near name, or by a name near none.
  const std::string near = testing::InvalidArgumentMessage([&] { capture.CameraIndex("cam_1"); });
  EXPECT_NE(near.find("no camera named 'cam_1' (did you mean 'cam1'?)"), std::string::npos)
      << near;
  const std::string far = testing::InvalidArgumentMessage([&] { capture.CameraIndex("left"); });
  EXPECT_NE(far.find("no camera named 'left' (the cameras: cam0, cam1)"), std::string::npos)
      << far;
}

TEST(Capture, FrameOfTheWrongSizeNamesFileAndSizes) {
  const fs::path root = MakeCapture("capture_size", {2, 2});
  cv::imwrite((root / "cameras" / "cam1" / "000000.png").string(), cv::Mat(20, 30, CV_8UC3));
  const std::string message = ErrorOf(root);
  EXPECT_NE(message.find("cam1/000000.png"), std::string::npos) << message;
  EXPECT_NE(message.find("frame 0 is 30x20 but calibration.json says 32x24"), std::string::npos)
      << message;
  EXPECT_EQ(message.find("--resize"), std::string::npos) << message;  // another aspect ratio
  auto cam1_frames = [&](int cols, int rows) {
    for (int f = 0; f < 2; ++f)
      cv::imwrite((root / "cameras" / "cam1" / Concat("00000", f, ".png")).string(),
                  cv::Mat(rows, cols, CV_8UC3));
  };
  // Frames of the same aspect ratio look resized after calibrating: the fix is named.
  cam1_frames(16, 12);
  const std::string half = ErrorOf(root);
  EXPECT_NE(half.find("frame 0 is 16x12 but calibration.json says 32x24; the aspect ratio is the "
                      "same: if the frames were resized after calibrating, 'meshcap calib "
                      "convert calibration.json fitted.json --fit-frames .' in the capture "
                      "folder rescales each camera's intrinsics to its frames"),
            std::string::npos)
      << half;
  // Fitted to the frames: cam1 only, at half its K; cam0's frames are the size it says.
  Calibration calibration = ReadCalibrationJson(root / "calibration.json");
  EXPECT_EQ(FitCamerasToFrames(&calibration, root), std::vector<std::string>{"cam1"});
  EXPECT_EQ(calibration.cameras[0].K, SmallCamera("cam0").K);
  EXPECT_EQ(calibration.cameras[1].width, 16);
  EXPECT_EQ(calibration.cameras[1].K(0, 0), 20);
  EXPECT_EQ(calibration.cameras[1].K(0, 2), 7.5);  // (15.5 + 0.5) / 2 - 0.5
  // Frames of another aspect ratio are no resize: refused, naming the frame.
  cam1_frames(16, 16);
  Calibration other = ReadCalibrationJson(root / "calibration.json");
  const std::string cropped =
      testing::InvalidArgumentMessage([&] { FitCamerasToFrames(&other, root); });
  EXPECT_NE(cropped.find("cam1/000000.png: camera 'cam1' is 32x24: resizing it to 16x16 would "
                         "change its aspect ratio"),
            std::string::npos)
      << cropped;
  // Not for a plate: the frames are the right size.
  cam1_frames(32, 24);
  fs::create_directories(root / "backgrounds");
  cv::imwrite((root / "backgrounds" / "cam1.png").string(), cv::Mat(12, 16, CV_8UC3));
  const std::string plate = ErrorOf(root);
  EXPECT_NE(plate.find("background plate is 16x12 but calibration.json says 32x24"),
            std::string::npos)
      << plate;
  EXPECT_EQ(plate.find("--resize"), std::string::npos) << plate;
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

// Writes `count` frames of camera `camera` named by `name(f)`, replacing its folder.
template <typename Name>
void WriteFrames(const fs::path& root, const std::string& camera, int count, Name name) {
  const fs::path folder = root / "cameras" / camera;
  fs::remove_all(folder);
  fs::create_directories(folder);
  for (int f = 0; f < count; ++f)
    cv::imwrite((folder / name(f)).string(), cv::Mat(24, 32, CV_8UC3, cv::Scalar(10 * f, 20, 30)));
}

TEST(Capture, AGapInTheFrameNumbersNamesTheMissingFileAndCamera) {
  // One camera lost 000005.png: trimming to the shortest used to shift its frames 5.. by one.
  const fs::path root = MakeCapture("capture_gap", {8, 8});
  fs::remove(root / "cameras" / "cam1" / "000005.png");
  for (const bool trim : {false, true}) {
    const std::string message = ErrorOf(root, {.trim = trim});
    EXPECT_NE(message.find((root / "cameras" / "cam1").string() +
                           ": camera 'cam1': frame 5 (000005.png) is missing: cam1 goes from "
                           "000004.png to 000006.png"),
              std::string::npos)
        << message;
  }
  fs::remove(root / "cameras" / "cam1" / "000006.png");
  const std::string two = ErrorOf(root);
  EXPECT_NE(two.find("frames 5 to 6 (000005.png to 000006.png) are missing: cam1 goes from "
                     "000004.png to 000007.png"),
            std::string::npos)
      << two;
  // Numbers that start at 1 are consecutive all the same.
  WriteFrames(root, "cam1", 8, [](int f) { return Concat("take_", f + 1, ".png"); });
  WriteFrames(root, "cam0", 8, [](int f) { return Concat("take_", f + 1, ".png"); });
  EXPECT_EQ(OpenCapture(root).frame_count, 8);
}

// SPEC: a frame's index is its position. Numbers skipped by every camera alike (a render with a
// frame step, frames deleted from all cameras) shift nothing: accepted, with a warning; and a
// camera counting on its own (5..27 against 0..23) is trimmed, not refused for "missing" frames.
TEST(Capture, NumbersSkippedByEveryCameraAreAWarningNotAnError) {
  const fs::path root = MakeCapture("capture_step", {2, 2});
  for (const char* camera : {"cam0", "cam1"})
    WriteFrames(root, camera, 6, [](int f) { return Concat("f", 2 * f, ".png"); });
  const Capture stepped = OpenCapture(root);
  EXPECT_EQ(stepped.frame_count, 6);
  EXPECT_EQ(stepped.cameras[1].frames[3].filename(), "f6.png");
  int skipped = 0;
  for (const std::string& w : stepped.warnings)
    skipped += w.find("5 gaps in the frame numbers that no other camera fills, the first: "
                      "numbers 1 to 1 are skipped (f0.png is followed by f2.png)") !=
               std::string::npos;
  EXPECT_EQ(skipped, 2);  // one per camera

  WriteFrames(root, "cam0", 24, [](int f) { return Concat("img", f, ".png"); });
  WriteFrames(root, "cam1", 23, [](int f) { return Concat("img", f + 5, ".png"); });
  EXPECT_NE(ErrorOf(root).find("different frame counts"), std::string::npos);
  const Capture trimmed = OpenCapture(root, {.trim = true});
  EXPECT_EQ(trimmed.frame_count, 23);
  EXPECT_EQ(trimmed.cameras[1].frames.front().filename(), "img5.png");
}

TEST(Capture, AMissingFirstFrameIsNotTrimmedAwayAtTheEnd) {
  const fs::path root = MakeCapture("capture_first", {4, 4});
  fs::remove(root / "cameras" / "cam1" / "000000.png");
  const std::string message = ErrorOf(root, {.trim = true});
  EXPECT_NE(message.find("camera 'cam1': frame 0 (000000.png) is missing: cam1 starts at "
                         "000001.png but cam0 at 000000.png"),
            std::string::npos)
      << message;
  // Without numbers in common (each camera counting on its own), the shorter one is trimmed.
  WriteFrames(root, "cam1", 3, [](int f) { return Concat("IMG_", 7000 + f, ".png"); });
  const Capture trimmed = OpenCapture(root, {.trim = true});
  EXPECT_EQ(trimmed.frame_count, 3);
}

TEST(Capture, TwoFilesWithTheSameFrameNumberAreRefused) {
  const fs::path root = MakeCapture("capture_duplicate", {3, 3});
  cv::imwrite((root / "cameras" / "cam0" / "000001.jpg").string(), cv::Mat(24, 32, CV_8UC3));
  const std::string message = ErrorOf(root);
  EXPECT_NE(message.find("camera 'cam0': 000001.jpg and 000001.png are both frame number 1"),
            std::string::npos)
      << message;
}

TEST(Capture, ABrokenSymbolicLinkIsNamed) {
  const fs::path root = MakeCapture("capture_link", {3, 3});
  const fs::path frame = root / "cameras" / "cam1" / "000002.png";
  fs::remove(frame);
  fs::create_symlink(root / "elsewhere" / "000002.png", frame);
  const std::string message = ErrorOf(root);
  EXPECT_NE(message.find(frame.string() + ": camera 'cam1': broken symbolic link"),
            std::string::npos)
      << message;
  // A plate too: it used to be skipped as if there were none.
  fs::remove(frame);
  cv::imwrite(frame.string(), cv::Mat(24, 32, CV_8UC3));
  fs::create_directories(root / "backgrounds");
  fs::create_symlink(root / "gone.png", root / "backgrounds" / "cam0.png");
  const std::string plate = ErrorOf(root);
  EXPECT_NE(plate.find("cam0.png: camera 'cam0': broken symbolic link"), std::string::npos)
      << plate;
}

TEST(Capture, UnpaddedFrameNumbersAreInNumericOrder) {
  // 0.png .. 11.png: by file name, 10.png and 11.png came right after 1.png.
  const fs::path root = MakeCapture("capture_unpadded", {12, 12});
  WriteFrames(root, "cam0", 12, [](int f) { return Concat(f, ".png"); });
  WriteFrames(root, "cam1", 12, [](int f) { return Concat("s2_", f, "_cam1.png"); });
  const Capture capture = OpenCapture(root);
  ASSERT_EQ(capture.frame_count, 12);
  for (int f = 0; f < 12; ++f) {
    EXPECT_EQ(capture.cameras[0].frames[f].filename(), Concat(f, ".png"));
    EXPECT_EQ(capture.cameras[1].frames[f].filename(), Concat("s2_", f, "_cam1.png"));
  }
  // Names that do not differ only by a number stay in file-name order (SPEC.md).
  WriteFrames(root, "cam1", 12, [](int f) { return Concat(f % 2 ? "b" : "a", f, ".png"); });
  const Capture named = OpenCapture(root);
  EXPECT_EQ(named.cameras[1].frames[1].filename(), "a10.png");
}

TEST(Capture, HiddenFilesAreNotFramesPlatesOrMasks) {
  const fs::path root = MakeCapture("capture_hidden", {3, 3});
  // macOS resource forks: not images at all.
  testing::WriteText(root / "cameras" / "cam0" / "._000003.png", "\x00\x05\x16\x07");
  testing::WriteText(root / "cameras" / "._cam0.mp4", "\x00\x05\x16\x07");
  fs::create_directories(root / "cameras" / ".thumbnails");
  fs::create_directories(root / "masks" / "cam0");
  for (int f = 0; f < 3; ++f)
    cv::imwrite((root / "masks" / "cam0" / Concat("00000", f, ".png")).string(),
                cv::Mat(24, 32, CV_8U, cv::Scalar(255)));
  testing::WriteText(root / "masks" / "cam0" / "._000000.png", "junk");
  fs::create_directories(root / "masks" / ".cache");
  testing::WriteText(root / "backgrounds" / "._cam0.png", "junk");
  const Capture capture = OpenCapture(root);
  EXPECT_EQ(capture.frame_count, 3);
  EXPECT_EQ(capture.cameras[0].frames.size(), 3u);
  EXPECT_EQ(capture.cameras[0].masks.size(), 3u);
  EXPECT_FALSE(capture.cameras[0].background.has_value());
  EXPECT_TRUE(capture.warnings.empty()) << capture.warnings.front();
}

TEST(Capture, TwoSourcesForOneCameraAreRefusedNamingBoth) {
  const fs::path root = MakeCapture("capture_two_sources", {2, 2});
  fs::create_directories(root / "backgrounds");
  cv::imwrite((root / "backgrounds" / "cam1.png").string(), cv::Mat(24, 32, CV_8UC3));
  cv::imwrite((root / "backgrounds" / "cam1.jpg").string(), cv::Mat(24, 32, CV_8UC3));
  const std::string plates = ErrorOf(root);
  EXPECT_NE(plates.find("camera 'cam1' has 2 background plates: " +
                        (root / "backgrounds" / "cam1.jpg").string() + " and " +
                        (root / "backgrounds" / "cam1.png").string()),
            std::string::npos)
      << plates;
  fs::remove(root / "backgrounds" / "cam1.jpg");
  // A frame folder and a video (which is not opened: the choice is the error).
  testing::WriteText(root / "cameras" / "cam1.mp4", "video");
  const std::string folder_and_video = ErrorOf(root);
  EXPECT_NE(folder_and_video.find("camera 'cam1' has 2 sources of frames: " +
                                  (root / "cameras" / "cam1").string() + " and " +
                                  (root / "cameras" / "cam1.mp4").string()),
            std::string::npos)
      << folder_and_video;
  // Two videos.
  fs::remove_all(root / "cameras" / "cam1");
  testing::WriteText(root / "cameras" / "cam1.avi", "video");
  const std::string videos = ErrorOf(root);
  EXPECT_NE(videos.find("camera 'cam1' has 2 sources of frames: " +
                        (root / "cameras" / "cam1.avi").string() + " and " +
                        (root / "cameras" / "cam1.mp4").string()),
            std::string::npos)
      << videos;
}

TEST(Capture, MasksOrAPlateOfNoCalibratedCameraAreWarned) {
  const fs::path root = MakeCapture("capture_unknown", {2, 2});
  fs::create_directories(root / "masks" / "cam9");
  fs::create_directories(root / "backgrounds");
  cv::imwrite((root / "backgrounds" / "cam8.png").string(), cv::Mat(24, 32, CV_8UC3));
  const Capture capture = OpenCapture(root);
  ASSERT_EQ(capture.warnings.size(), 2u);
  auto warned = [&](const std::string& text) {
    for (const std::string& w : capture.warnings)
      if (w.find(text) != std::string::npos) return true;
    return false;
  };
  EXPECT_TRUE(warned((root / "backgrounds" / "cam8.png").string() + ": no camera 'cam8' in"));
  EXPECT_TRUE(warned((root / "masks" / "cam9").string() + ": no camera 'cam9' in"));
  EXPECT_TRUE(warned("masks ignored"));
  EXPECT_FALSE(warned("did you mean"));  // cam8 and cam9 are other cameras than cam0, cam1
}

TEST(Capture, AMaskCountMismatchNamesTheFirstMissingMask) {
  const fs::path root = MakeCapture("capture_mask_count", {4, 4});
  fs::create_directories(root / "masks" / "cam1");
  for (int f = 0; f < 3; ++f)
    cv::imwrite((root / "masks" / "cam1" / Concat("mask_", f, ".png")).string(),
                cv::Mat(24, 32, CV_8U, cv::Scalar(255)));
  const std::string fewer = ErrorOf(root);
  EXPECT_NE(fewer.find("camera 'cam1' has 3 masks for 4 frames: mask 3 (mask_3.png) is the "
                       "first missing, for frame 000003.png; the masks go from mask_0.png to "
                       "mask_2.png"),
            std::string::npos)
      << fewer;
  for (int f = 3; f < 5; ++f)
    cv::imwrite((root / "masks" / "cam1" / Concat("mask_", f, ".png")).string(),
                cv::Mat(24, 32, CV_8U, cv::Scalar(255)));
  const std::string more = ErrorOf(root);
  EXPECT_NE(more.find("has 5 masks for 4 frames: mask 4 (mask_4.png) is the first with no frame"),
            std::string::npos)
      << more;
  // A gap among the masks is named as one among frames.
  fs::remove(root / "masks" / "cam1" / "mask_4.png");
  fs::remove(root / "masks" / "cam1" / "mask_1.png");
  cv::imwrite((root / "masks" / "cam1" / "mask_4.png").string(),
              cv::Mat(24, 32, CV_8U, cv::Scalar(255)));
  const std::string gap = ErrorOf(root);
  EXPECT_NE(gap.find("camera 'cam1': mask 1 (mask_1.png) is missing: cam1's masks go from "
                     "mask_0.png to mask_2.png"),
            std::string::npos)
      << gap;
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

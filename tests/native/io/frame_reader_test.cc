#include "io/frame_reader.h"

#include "io/video_file.h"
#include "io/capture_check.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "test_support.h"

namespace meshcap {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 32, kHeight = 24;

Camera SmallCamera(const std::string& name) {
  Camera camera;
  camera.name = name;
  camera.width = kWidth;
  camera.height = kHeight;
  camera.K << 40, 0, 15.5, 0, 40, 11.5, 0, 0, 1;
  camera.t << 0, 0, 3;
  return camera;
}

// The colour of frame f of camera c: distinct per camera and frame, and far apart so that
// video compression keeps them distinguishable (unique for f < 200; blue wraps every 40 frames,
// red counts the wraps, so no channel saturates).
cv::Scalar FrameColour(int c, int f) {
  return cv::Scalar(6 * (f % 40) + 10, 60 * c + 30, 60 + 40 * (f / 40));
}

std::string FrameName(int f) {
  char file[32];
  std::snprintf(file, sizeof(file), "%06d.png", f);
  return file;
}

// Camera i gets frames[i] PNG frames; cameras listed in `videos` get an MJPEG .avi instead.
fs::path MakeCapture(const std::string& name, const std::vector<int>& frames,
                     const std::vector<int>& videos = {}) {
  const fs::path root = testing::ScratchDir(name);
  Calibration calibration;
  for (size_t i = 0; i < frames.size(); ++i) {
    const Camera camera = SmallCamera("cam" + std::to_string(i));
    calibration.cameras.push_back(camera);
    const bool video = std::find(videos.begin(), videos.end(), int(i)) != videos.end();
    if (video) {
      fs::create_directories(root / "cameras");
      cv::VideoWriter writer((root / "cameras" / (camera.name + ".avi")).string(), cv::CAP_FFMPEG,
                             cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25,
                             cv::Size(kWidth, kHeight));
      EXPECT_TRUE(writer.isOpened());
      for (int f = 0; f < frames[i]; ++f)
        writer.write(cv::Mat(kHeight, kWidth, CV_8UC3, FrameColour(int(i), f)));
    } else {
      fs::create_directories(root / "cameras" / camera.name);
      for (int f = 0; f < frames[i]; ++f)
        cv::imwrite((root / "cameras" / camera.name / FrameName(f)).string(),
                    cv::Mat(kHeight, kWidth, CV_8UC3, FrameColour(int(i), f)));
    }
  }
  WriteCalibrationJson(calibration, root / "calibration.json");
  return root;
}

// Mean BGR of an image.
cv::Vec3d Mean(const cv::Mat& image) {
  const cv::Scalar m = cv::mean(image);
  return {m[0], m[1], m[2]};
}

void ExpectColour(const cv::Mat& image, const cv::Scalar& colour, double tolerance) {
  ASSERT_FALSE(image.empty());
  const cv::Vec3d m = Mean(image);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(m[k], colour[k], tolerance) << "channel " << k;
}

TEST(FrameReader, ReadsImageFoldersAndCachesWithinTheByteLimit) {
  const fs::path root = MakeCapture("reader_folder", {6, 6});
  const Capture capture = OpenCapture(root);
  const size_t frame_bytes = kWidth * kHeight * 3;
  FrameReader reader(capture, {.cache_bytes = 3 * frame_bytes});
  for (int f = 0; f < 6; ++f) {
    const cv::Mat frame = reader.Frame(1, f);
    EXPECT_EQ(frame.type(), CV_8UC3);
    ExpectColour(frame, FrameColour(1, f), 0.5);
    EXPECT_LE(reader.cached_bytes(), 3 * frame_bytes);
  }
  EXPECT_EQ(reader.cached_bytes(), 3 * frame_bytes);
  // The cache hands out the same pixels for a hit (no copy).
  const cv::Mat a = reader.Frame(1, 5), b = reader.Frame(1, 5);
  EXPECT_EQ(a.data, b.data);
  // Least recently used goes first: touch 3, add 2 -> 4 is evicted, 3 stays.
  reader.Frame(1, 3);
  const uchar* kept = reader.Frame(1, 3).data;
  reader.Frame(1, 2);
  EXPECT_EQ(reader.Frame(1, 3).data, kept);
}

TEST(FrameReader, SeveralThreadsReadDifferentCameras) {
  const fs::path root = MakeCapture("reader_threads", {8, 8, 8}, {2});
  const Capture capture = OpenCapture(root);
  FrameReader reader(capture, {.cache_bytes = 4 * kWidth * kHeight * 3});
  std::vector<std::thread> threads;
  std::vector<int> wrong(3, 0);
  for (int c = 0; c < 3; ++c) {
    threads.emplace_back([&, c] {
      for (int repeat = 0; repeat < 5; ++repeat)
        for (int f = 0; f < 8; ++f) {
          const cv::Vec3d m = Mean(reader.Frame(c, (f * 3 + repeat) % 8));
          const cv::Scalar want = FrameColour(c, (f * 3 + repeat) % 8);
          if (std::abs(m[0] - want[0]) > 2.5 || std::abs(m[1] - want[1]) > 2.5) ++wrong[c];
        }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(wrong, std::vector<int>({0, 0, 0}));
}

TEST(FrameReader, VideoIsReadSequentiallyAndSeeksOnlyForJumps) {
  const fs::path root = MakeCapture("reader_video", {40}, {0});
  const Capture capture = OpenCapture(root);
  ASSERT_EQ(capture.cameras[0].kind, FrameSourceKind::kVideo);
  EXPECT_EQ(capture.frame_count, 40);
  EXPECT_TRUE(capture.warnings.empty()) << capture.warnings.front();  // decoded all it declares
  EXPECT_TRUE(capture.cameras[0].video_seekable);  // constant rate: seeks land where asked
  FrameReader reader(capture, {.cache_bytes = 0, .max_forward_decode = 4});
  for (int f = 0; f < 10; ++f) ExpectColour(reader.Frame(0, f), FrameColour(0, f), 2.5);
  EXPECT_EQ(reader.video_seeks(), 0);
  ExpectColour(reader.Frame(0, 12), FrameColour(0, 12), 2.5);  // short jump: decoded through
  EXPECT_EQ(reader.video_seeks(), 0);
  ExpectColour(reader.Frame(0, 30), FrameColour(0, 30), 2.5);  // long jump: seek
  EXPECT_EQ(reader.video_seeks(), 1);
  ExpectColour(reader.Frame(0, 3), FrameColour(0, 3), 2.5);  // backwards: seek
  EXPECT_EQ(reader.video_seeks(), 2);
  ExpectColour(reader.Frame(0, 4), FrameColour(0, 4), 2.5);
  EXPECT_EQ(reader.video_seeks(), 2);
}

// Backward (the tracker's second sweep) a seek lands some frames early and caches them: half of
// a camera's share of the cache, here 10 of 20 frames, so 40 frames read backward seek 5 times,
// not 40 (at 1004x1004 in H.264 with one keyframe: 16 ms a frame instead of 181).
TEST(FrameReader, ReadingAVideoBackwardSeeksOncePerWindow) {
  const fs::path root = MakeCapture("reader_video_backward", {40}, {0});
  const Capture capture = OpenCapture(root);
  FrameReader reader(capture, {.cache_bytes = 20 * kWidth * kHeight * 3, .max_forward_decode = 32});
  int wrong = 0;
  for (int f = 39; f >= 0; --f)
    wrong += std::abs(Mean(reader.Frame(0, f))[0] - FrameColour(0, f)[0]) > 2.5;
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(reader.video_seeks(), 5);  // 39, then 38 (from 28), 27 (from 17), 16 (6), 5 (0)
}

// Encodes the camera folder `frames` (its PNGs at 25 fps) into `video` with ffmpeg's `options`
// and removes the folder, so the capture reads the video; "" on success, else the command.
std::string EncodeFolder(const fs::path& frames, const std::string& options,
                         const fs::path& video) {
  const std::string command = "ffmpeg -v error -y -framerate 25 -i " +
                              (frames / "%06d.png").string() + " " + options + " " + video.string();
  if (std::system(command.c_str()) != 0) return command;
  fs::remove_all(frames);
  return "";
}

// A variable frame rate: from frame 10 on the frames are 80 ms apart instead of 40. OpenCV seeks
// by time at the nominal 25 fps: reading backward, 18 of 48 seeks landed on another frame. The
// reader must decode forward instead.
TEST(FrameReader, VariableFrameRateVideoIsReadExactlyBackwardAndWarned) {
  if (std::system("ffmpeg -version > /dev/null 2>&1") != 0) GTEST_SKIP() << "ffmpeg not installed";
  const fs::path root = MakeCapture("reader_video_vfr", {48});
  const fs::path frames = root / "cameras" / "cam0", video = root / "cameras" / "cam0.mkv";
  ASSERT_EQ(EncodeFolder(frames,
                         "-vf \"setpts='(N+if(gte(N,10),N-10,0))/25/TB'\" -fps_mode passthrough "
                         "-c:v ffv1",
                         video),
            "");
  const Capture capture = OpenCapture(root);
  ASSERT_EQ(capture.frame_count, 48);
  EXPECT_FALSE(capture.cameras[0].video_seekable);
  ASSERT_EQ(capture.warnings.size(), 1u);  // no "decoding stopped" beside it
  EXPECT_NE(capture.warnings[0].find(video.string() + ": camera 'cam0': variable frame rate: "
                                     "frame 11 is at 0.480 s where 25 fps puts it at 0.440 s"),
            std::string::npos)
      << capture.warnings[0];
  FrameReader reader(capture, {.cache_bytes = 0, .max_forward_decode = 4});
  int wrong = 0;
  for (int f = 47; f >= 0; --f)
    wrong += std::abs(Mean(reader.Frame(0, f))[0] - FrameColour(0, f)[0]) > 2.5;
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(reader.video_seeks(), 47);  // each step back restarts the video
  ExpectColour(reader.Frame(0, 40), FrameColour(0, 40), 2.5);  // long jump: decoded through
  EXPECT_EQ(reader.video_seeks(), 47);
}

TEST(FrameReader, VideoFramesDecodedOnTheWayAreCached) {
  const fs::path root = MakeCapture("reader_video_cache", {12}, {0});
  const Capture capture = OpenCapture(root);
  FrameReader reader(capture, {.max_forward_decode = 32});
  ExpectColour(reader.Frame(0, 5), FrameColour(0, 5), 2.5);
  EXPECT_EQ(reader.cached_bytes(), 6u * kWidth * kHeight * 3);
  ExpectColour(reader.Frame(0, 2), FrameColour(0, 2), 2.5);
  EXPECT_EQ(reader.video_seeks(), 0);
}

TEST(FrameReader, VideoFrameCountIsDecodedAndMismatchWithFoldersIsRejected) {
  const fs::path root = MakeCapture("reader_video_counts", {9, 7}, {1});
  const std::string message = testing::InvalidArgumentMessage([&] { OpenCapture(root); });
  EXPECT_NE(message.find("different frame counts (cam0: 9, cam1: 7)"), std::string::npos)
      << message;
  const Capture trimmed = OpenCapture(root, {.trim = true});
  EXPECT_EQ(trimmed.frame_count, 7);
  ASSERT_EQ(trimmed.warnings.size(), 1u);
}

TEST(FrameReader, VideoEndingEarlyNamesFileCameraAndFrame) {
  const fs::path root = MakeCapture("reader_video_short", {5}, {0});
  Capture capture = OpenCapture(root);
  capture.frame_count = 8;  // as if the container claimed more frames than it holds
  FrameReader reader(capture);
  const std::string message = testing::InvalidArgumentMessage([&] { reader.Frame(0, 6); });
  EXPECT_NE(message.find("cam0.avi: camera 'cam0': frame 5: cannot decode"), std::string::npos)
      << message;
}

TEST(FrameReader, MissingVideoIsNamed) {
  const fs::path root = MakeCapture("reader_video_missing", {5, 5}, {1});
  fs::remove(root / "cameras" / "cam1.avi");
  const std::string message = testing::InvalidArgumentMessage([&] { OpenCapture(root); });
  EXPECT_NE(message.find("camera 'cam1' is calibrated but has no frame folder or video"),
            std::string::npos)
      << message;
}

TEST(FrameReader, UnreadableVideoIsNamed) {
  const fs::path root = MakeCapture("reader_video_bad", {5}, {0});
  testing::WriteText(root / "cameras" / "cam0.avi", "not a video at all");
  const std::string message = testing::InvalidArgumentMessage([&] { OpenCapture(root); });
  EXPECT_NE(message.find("cam0.avi: camera 'cam0': cannot open the video (18 bytes: not a video "
                         "OpenCV's FFmpeg backend reads, or cut short"),
            std::string::npos)
      << message;
  testing::WriteText(root / "cameras" / "cam0.avi", "");
  const std::string empty = testing::InvalidArgumentMessage([&] { OpenCapture(root); });
  EXPECT_NE(empty.find("cam0.avi: camera 'cam0': cannot open the video (empty file, 0 bytes)"),
            std::string::npos)
      << empty;
}

TEST(FrameReader, TruncatedFrameReadLaterNamesFileCameraAndFrame) {
  const fs::path root = MakeCapture("reader_truncated", {4, 4});
  // OpenCapture checks frame 0 only: break frame 2, as a copy interrupted mid-file would.
  const fs::path bad = root / "cameras" / "cam1" / FrameName(2);
  std::ifstream in(bad, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  testing::WriteText(bad, bytes.substr(0, bytes.size() / 2));
  const Capture capture = OpenCapture(root);
  FrameReader reader(capture);
  const std::string message = testing::InvalidArgumentMessage([&] { reader.Frame(1, 2); });
  EXPECT_NE(message.find("cam1/000002.png: camera 'cam1': frame 2: truncated PNG"),
            std::string::npos)
      << message;
}

TEST(FrameReader, TruncatedJpegIsDetected) {
  const fs::path dir = testing::ScratchDir("reader_jpeg");
  cv::Mat image(64, 64, CV_8UC3);
  cv::randu(image, 0, 255);
  cv::imwrite((dir / "a.jpg").string(), image);
  std::string problem;
  EXPECT_FALSE(DecodeImageFile(dir / "a.jpg", cv::IMREAD_COLOR, &problem).empty());
  std::ifstream in(dir / "a.jpg", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  testing::WriteText(dir / "b.jpg", bytes.substr(0, bytes.size() - 100));
  EXPECT_TRUE(DecodeImageFile(dir / "b.jpg", cv::IMREAD_COLOR, &problem).empty());
  EXPECT_NE(problem.find("truncated JPEG"), std::string::npos) << problem;
  testing::WriteText(dir / "c.jpg", "garbage");
  EXPECT_TRUE(DecodeImageFile(dir / "c.jpg", cv::IMREAD_COLOR, &problem).empty());
  EXPECT_NE(problem.find("cannot decode"), std::string::npos) << problem;
}

TEST(FrameReader, FrameOfTheWrongSizeReadLaterIsNamed) {
  const fs::path root = MakeCapture("reader_size", {3, 3});
  cv::imwrite((root / "cameras" / "cam0" / FrameName(1)).string(), cv::Mat(20, 30, CV_8UC3));
  const Capture capture = OpenCapture(root);
  FrameReader reader(capture);
  const std::string message = testing::InvalidArgumentMessage([&] { reader.Frame(0, 1); });
  EXPECT_NE(message.find("cam0/000001.png: camera 'cam0': frame 1 is 30x20 but calibration.json "
                         "says 32x24"),
            std::string::npos)
      << message;
}

TEST(FrameReader, FrameIndexOutOfRangeIsNamed) {
  const fs::path root = MakeCapture("reader_range", {3});
  const Capture capture = OpenCapture(root);
  FrameReader reader(capture);
  const std::string message = testing::InvalidArgumentMessage([&] { reader.Frame(0, 3); });
  EXPECT_NE(message.find("camera 'cam0': frame 3 out of range (3 frames)"), std::string::npos)
      << message;
}

TEST(FrameReader, PlatesAndMasksAreRead) {
  const fs::path root = MakeCapture("reader_masks", {2, 2});
  fs::create_directories(root / "backgrounds");
  cv::imwrite((root / "backgrounds" / "cam0.png").string(),
              cv::Mat(kHeight, kWidth, CV_8UC3, cv::Scalar(1, 2, 3)));
  fs::create_directories(root / "masks" / "cam1");
  for (int f = 0; f < 2; ++f) {
    cv::Mat mask(kHeight, kWidth, CV_8U, cv::Scalar(0));
    mask(cv::Rect(0, 0, 8 * (f + 1), 4)) = 1;  // stored as 1: still subject
    cv::imwrite((root / "masks" / "cam1" / FrameName(f)).string(), mask);
  }
  const Capture capture = OpenCapture(root);
  FrameReader reader(capture);
  EXPECT_TRUE(reader.HasBackground(0));
  EXPECT_FALSE(reader.HasBackground(1));
  ExpectColour(reader.Background(0), cv::Scalar(1, 2, 3), 1e-9);
  EXPECT_TRUE(reader.Background(1).empty());
  EXPECT_FALSE(reader.HasMasks(0));
  EXPECT_TRUE(reader.Mask(0, 0).empty());
  const cv::Mat mask = reader.Mask(1, 1);
  ASSERT_EQ(mask.type(), CV_8U);
  EXPECT_EQ(cv::countNonZero(mask), 16 * 4);
  EXPECT_EQ(mask.at<uchar>(0, 0), 255);
}

TEST(FrameReader, SixteenBitMasksAreReadAtTheirDepth) {
  // A 16-bit mask of 0/1 lost its low byte in an 8-bit conversion and read as empty.
  const fs::path root = MakeCapture("reader_masks16", {2, 2});
  fs::create_directories(root / "masks" / "cam0");
  fs::create_directories(root / "masks" / "cam1");
  for (int f = 0; f < 2; ++f) {
    cv::Mat grey(kHeight, kWidth, CV_16U, cv::Scalar(0));
    grey(cv::Rect(0, 0, 10, 5)) = 1;
    ASSERT_TRUE(cv::imwrite((root / "masks" / "cam0" / FrameName(f)).string(), grey));
    cv::Mat colour(kHeight, kWidth, CV_16UC3, cv::Scalar(0, 0, 0));
    colour(cv::Rect(2, 2, 4, 3)) = cv::Scalar(1, 0, 0);  // blue only: grey would round it to 0
    ASSERT_TRUE(cv::imwrite((root / "masks" / "cam1" / FrameName(f)).string(), colour));
  }
  ASSERT_EQ(cv::imread((root / "masks" / "cam0" / FrameName(0)).string(), cv::IMREAD_UNCHANGED)
                .depth(),
            CV_16U);
  const Capture capture = OpenCapture(root);
  FrameReader reader(capture);
  const cv::Mat mask = reader.Mask(0, 1);
  ASSERT_EQ(mask.type(), CV_8U);
  EXPECT_EQ(cv::countNonZero(mask), 10 * 5);
  EXPECT_EQ(mask.at<uchar>(0, 0), 255);
  EXPECT_EQ(cv::countNonZero(reader.Mask(1, 0)), 4 * 3);
}

TEST(FrameReader, SixteenBitFramesAndPlatesReadAsEightBit) {
  const fs::path root = MakeCapture("reader_frames16", {2});
  const cv::Scalar colour(40, 80, 120);
  for (int f = 0; f < 2; ++f)
    cv::imwrite((root / "cameras" / "cam0" / FrameName(f)).string(),
                cv::Mat(kHeight, kWidth, CV_16UC3, colour * 257));
  fs::create_directories(root / "backgrounds");
  cv::imwrite((root / "backgrounds" / "cam0.png").string(),
              cv::Mat(kHeight, kWidth, CV_16UC3, colour * 257));
  const Capture capture = OpenCapture(root);
  FrameReader reader(capture);
  ASSERT_EQ(reader.Frame(0, 1).type(), CV_8UC3);
  ExpectColour(reader.Frame(0, 1), colour, 1e-9);
  ASSERT_EQ(reader.Background(0).type(), CV_8UC3);
  ExpectColour(reader.Background(0), colour, 1e-9);
}

TEST(FrameReader, AVideoCutShortSaysWhereDecodingStopped) {
  // A copy interrupted after about half of the file: the container still declares 24 frames.
  const fs::path root = MakeCapture("reader_video_cut", {24, 24}, {1});
  const fs::path video = root / "cameras" / "cam1.avi";
  fs::resize_file(video, fs::file_size(video) * 13 / 24);
  const std::string message = testing::InvalidArgumentMessage([&] { OpenCapture(root); });
  EXPECT_NE(message.find("different frame counts (cam0: 24, cam1: "), std::string::npos)
      << message;
  EXPECT_NE(message.find(video.string() + ": camera 'cam1': decoding stopped at frame "),
            std::string::npos)
      << message;
  EXPECT_NE(message.find(" of the expected 24, the count its container declares"),
            std::string::npos)
      << message;
  // Trimmed, the warning says so; alone, the camera's video is warned about.
  const Capture trimmed = OpenCapture(root, {.trim = true});
  ASSERT_EQ(trimmed.warnings.size(), 1u);
  EXPECT_NE(trimmed.warnings[0].find("decoding stopped at frame"), std::string::npos)
      << trimmed.warnings[0];
  fs::remove_all(root / "cameras" / "cam0");
  Calibration calibration = ReadCalibrationJson(root / "calibration.json");
  calibration.cameras.erase(calibration.cameras.begin());
  WriteCalibrationJson(calibration, root / "calibration.json");
  const Capture alone = OpenCapture(root);
  ASSERT_EQ(alone.warnings.size(), 1u);
  EXPECT_NE(alone.warnings[0].find(video.string() + ": camera 'cam1': decoding stopped at frame " +
                                   std::to_string(alone.frame_count) + " of the expected 24"),
            std::string::npos)
      << alone.warnings[0];
}

// A Matroska video whose first timestamp is 1 s: OpenCV declares 37 frames for its 12 (its
// duration at 25 fps, which the container measures from time 0), and a complete file was warned
// as "decoding stopped at frame 12 of the expected 37".
TEST(FrameReader, AVideoStartingAfterZeroIsCompleteAndReadsExactly) {
  if (std::system("ffmpeg -version > /dev/null 2>&1") != 0) GTEST_SKIP() << "ffmpeg not installed";
  const fs::path root = MakeCapture("reader_video_offset", {12});
  const fs::path frames = root / "cameras" / "cam0", video = root / "cameras" / "cam0.mkv";
  // Noise: each frame its own, and a file large enough for a cut to land among its frames.
  cv::RNG rng(7);
  for (int f = 0; f < 12; ++f) {
    cv::Mat noise(kHeight, kWidth, CV_8UC3);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
    cv::imwrite((frames / FrameName(f)).string(), noise);
  }
  // Lossless and RGB (bgr0), so that a decode through OpenCV and one through ffmpeg agree bit
  // for bit.
  ASSERT_EQ(EncodeFolder(frames, "-c:v ffv1 -pix_fmt bgr0 -output_ts_offset 1", video), "");
  // The same video decoded by ffmpeg into a frame folder: what every frame must read as.
  const fs::path decoded_root = testing::ScratchDir("reader_video_offset_frames");
  fs::copy_file(root / "calibration.json", decoded_root / "calibration.json");
  fs::create_directories(decoded_root / "cameras" / "cam0");
  const std::string decode = "ffmpeg -v error -y -i " + video.string() +
                             " -fps_mode passthrough -start_number 0 " +
                             (decoded_root / "cameras" / "cam0" / "%06d.png").string();
  ASSERT_EQ(std::system(decode.c_str()), 0) << decode;

  const Capture capture = OpenCapture(root);
  EXPECT_EQ(capture.frame_count, 12);
  EXPECT_TRUE(capture.cameras[0].video_seekable);
  EXPECT_TRUE(capture.warnings.empty()) << capture.warnings.front();
  EXPECT_EQ(OpenCapture(root, {.count_video_frames = false}).frame_count, 12);
  const Capture folder = OpenCapture(decoded_root);
  ASSERT_EQ(folder.frame_count, 12);
  FrameReader from_video(capture, {.cache_bytes = 0, .max_forward_decode = 2});
  FrameReader from_folder(folder, {.cache_bytes = 0});
  // Backward (a seek for each frame) and then forward.
  std::vector<int> order;
  for (int f = 11; f >= 0; --f) order.push_back(f);
  for (int f = 0; f < 12; ++f) order.push_back(f);
  for (const int f : order) {
    const cv::Mat a = from_video.Frame(0, f), b = from_folder.Frame(0, f);
    ASSERT_EQ(a.size(), b.size()) << "frame " << f;
    EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0) << "frame " << f;
  }
  EXPECT_GT(from_video.video_seeks(), 0);

  // Cut short, it is still warned, against the 12 frames it should have.
  fs::resize_file(video, fs::file_size(video) * 13 / 24);
  const Capture cut = OpenCapture(root);
  ASSERT_EQ(cut.warnings.size(), 1u);
  EXPECT_NE(cut.warnings[0].find(video.string() + ": camera 'cam0': decoding stopped at frame " +
                                 std::to_string(cut.frame_count) + " of the expected 12,"),
            std::string::npos)
      << cut.warnings[0];
  EXPECT_LT(cut.frame_count, 12);
}

// A fragmented MP4 (as streaming recorders write) has no stored frame count and starts at
// 0.08 s, but its duration already runs from there: counted as Matroska's, it lost 2 of 12.
TEST(FrameReader, AFragmentedMp4KeepsItsFrameCount) {
  if (std::system("ffmpeg -version > /dev/null 2>&1") != 0) GTEST_SKIP() << "ffmpeg not installed";
  const fs::path root = MakeCapture("reader_video_fragmented", {12});
  const fs::path frames = root / "cameras" / "cam0", video = root / "cameras" / "cam0.mp4";
  ASSERT_EQ(EncodeFolder(frames, "-c:v libx264 -pix_fmt yuv444p -movflags frag_keyframe+empty_moov",
                         video),
            "");
  const Capture capture = OpenCapture(root);
  EXPECT_EQ(capture.frame_count, 12);
  EXPECT_TRUE(capture.warnings.empty()) << capture.warnings.front();
  EXPECT_EQ(DeclaredFramesFromStart(video, 25), std::nullopt);
}

TEST(FrameReader, MaskOfTheWrongSizeReadLaterIsNamed) {
  const fs::path root = MakeCapture("reader_mask_size", {2});
  fs::create_directories(root / "masks" / "cam0");
  cv::imwrite((root / "masks" / "cam0" / FrameName(0)).string(),
              cv::Mat(kHeight, kWidth, CV_8U, cv::Scalar(0)));
  cv::imwrite((root / "masks" / "cam0" / FrameName(1)).string(),
              cv::Mat(kHeight + 1, kWidth, CV_8U, cv::Scalar(0)));
  const Capture capture = OpenCapture(root);
  FrameReader reader(capture);
  const std::string message = testing::InvalidArgumentMessage([&] { reader.Mask(0, 1); });
  EXPECT_NE(message.find("camera 'cam0': mask 1 is 32x25"), std::string::npos) << message;
}

TEST(CheckCaptureImages, ListsEveryUnusableImageWithFileCameraAndFrame) {
  const fs::path root = MakeCapture("check_images", {6, 6, 6}, {2});
  // cam0 frame 4 cut short, cam1 frame 2 of another size, cam1's mask 5 of another size; cam2
  // is a video and fine.
  const fs::path cut = root / "cameras" / "cam0" / FrameName(4);
  const auto size = fs::file_size(cut);
  fs::resize_file(cut, size / 2);
  cv::imwrite((root / "cameras" / "cam1" / FrameName(2)).string(),
              cv::Mat(kHeight + 1, kWidth, CV_8UC3, cv::Scalar(1, 2, 3)));
  fs::create_directories(root / "masks" / "cam1");
  for (int f = 0; f < 6; ++f)
    cv::imwrite((root / "masks" / "cam1" / FrameName(f)).string(),
                cv::Mat(kHeight, kWidth + (f == 5 ? 2 : 0), CV_8U, cv::Scalar(255)));
  const Capture capture = OpenCapture(root);
  int reports = 0;
  const std::vector<std::string> problems = CheckCaptureImages(capture, [&](const Progress& p) {
    EXPECT_EQ(p.stage, "check");
    ++reports;
    return true;
  });
  EXPECT_EQ(reports, 18);  // one per camera and frame
  ASSERT_EQ(problems.size(), 3u);
  auto has = [&](const std::string& a, const std::string& b) {
    for (const std::string& p : problems)
      if (p.find(a) != std::string::npos && p.find(b) != std::string::npos) return true;
    return false;
  };
  EXPECT_TRUE(has((root / "cameras" / "cam0" / FrameName(4)).string(), "camera 'cam0': frame 4"));
  EXPECT_TRUE(has((root / "cameras" / "cam1" / FrameName(2)).string(), "camera 'cam1': frame 2"));
  EXPECT_TRUE(has((root / "masks" / "cam1" / FrameName(5)).string(), "camera 'cam1': mask 5"));

  // Every image fine: nothing to report; a callback saying stop cancels.
  const Capture clean = OpenCapture(MakeCapture("check_images_clean", {3, 3}));
  EXPECT_TRUE(CheckCaptureImages(clean).empty());
  EXPECT_THROW(CheckCaptureImages(clean, [](const Progress&) { return false; }), Cancelled);
}

}  // namespace
}  // namespace meshcap

#include "eval/evaluate.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "camera/rasterize.h"
#include "io/calibration.h"
#include "io/npy.h"
#include "io/pc2.h"
#include "mesh/mesh_io.h"
#include "test_support.h"

namespace meshcap {
namespace {

namespace fs = std::filesystem;

// A run output built from the sample's ground truth: the "animation" is the truth moved 1 cm
// along x, and the tracks are true vertices, so every number is known.
TEST(EvaluateRun, MeasuresAKnownOffsetAndTracksOnTheSurface) {
  const fs::path sample = testing::SampleCapture();
  const NpyArray truth = ReadNpy(sample / "ground_truth" / "vertices.npy");
  const int V = static_cast<int>(truth.shape[1]);
  const std::vector<float> values = truth.ToFloat();
  const std::vector<int32_t> frames = {0, 5, 10};
  const int N = 4;
  const std::vector<int> track_vertices = {0, 100, 2000, 3000};
  const fs::path out = testing::ScratchDir("evaluate_run");

  std::vector<float> positions(frames.size() * N * 3);
  {
    Pc2Writer writer(out / "anim.pc2", V, 0.0f);
    for (size_t i = 0; i < frames.size(); ++i) {
      PointsF sample_points(V, 3);
      for (int v = 0; v < V; ++v)
        for (int k = 0; k < 3; ++k)
          sample_points(v, k) = values[(frames[i] * V + v) * 3 + k] + (k == 0 ? 0.01f : 0.0f);
      writer.Append(sample_points);
      for (int n = 0; n < N; ++n)
        for (int k = 0; k < 3; ++k)
          positions[(i * N + n) * 3 + k] = values[(frames[i] * V + track_vertices[n]) * 3 + k];
    }
  }
  positions[(1 * N + 2) * 3] = NAN;  // one unknown position
  // Track 3 is lifted 0.5 m off the surface at frame 0.
  positions[(0 * N + 3) * 3 + 2] += 0.5f;
  std::vector<float> confidence(frames.size() * N, 100.0f);
  const bool selected[N] = {true, true, false, false};
  WriteNpz(out / "tracks.npz",
           {{"positions", NpyArray::Float32({frames.size(), N, 3}, positions.data())},
            {"confidence", NpyArray::Float32({frames.size(), N}, confidence.data())},
            {"frames", NpyArray::Int32({frames.size()}, frames.data())},
            {"selected", NpyArray::Bool({N}, selected)}});

  const EvalReport report = EvaluateRun(out, sample / "ground_truth", sample / "scan.obj");
  ASSERT_EQ(report.frames.size(), 3u);
  EXPECT_EQ(report.frames[1].frame, 5);
  EXPECT_NEAR(report.mean, 0.01, 1e-6);
  EXPECT_NEAR(report.p95, 0.01, 1e-6);
  EXPECT_NEAR(report.max, 0.01, 1e-6);
  EXPECT_EQ(report.selected_tracks.count, 6);
  EXPECT_NEAR(report.selected_tracks.max, 0.0, 1e-6);  // true vertices lie on the surface
  EXPECT_EQ(report.all_tracks.count, 11);  // 12 positions, one unknown
  EXPECT_GT(report.all_tracks.max, 0.05);  // the lifted one
  EXPECT_NEAR(report.all_tracks.median, 0.0, 1e-6);
}

// A capture whose truth is the scan standing still and whose exact masks are the scan's own
// raster: the true mesh scores overlap 1 and no volume or quality change; the run's animation,
// the scan moved 5 cm sideways, loses overlap in every camera.
TEST(EvaluateRun, ScoresTheRunAndTheTruthAgainstTheExactMasks) {
  const fs::path sample = testing::SampleCapture();
  const fs::path root = testing::ScratchDir("evaluate_masks");
  const fs::path out = root / "out", ground_truth = root / "capture" / "ground_truth";
  fs::create_directories(out);
  fs::create_directories(ground_truth);
  fs::copy_file(sample / "calibration.json", root / "capture" / "calibration.json");
  const Calibration calibration = ReadCalibrationJson(sample / "calibration.json");
  const TriangleMesh scan = ReadTriangleMesh(sample / "scan.obj");
  const int V = static_cast<int>(scan.V.rows());
  const std::vector<int32_t> frames = {0, 1};

  std::vector<float> truth;
  for (int f = 0; f < 2; ++f)
    for (int v = 0; v < V; ++v)
      for (int k = 0; k < 3; ++k) truth.push_back(static_cast<float>(scan.V(v, k)));
  WriteNpy(ground_truth / "vertices.npy", NpyArray::Float32({2, size_t(V), 3}, truth.data()));
  {
    Pc2Writer writer(out / "anim.pc2", V, 0.0f);
    PointsF moved = scan.V.cast<float>();
    moved.col(0).array() += 0.05f;
    for (int f = 0; f < 2; ++f) writer.Append(moved);
  }
  std::vector<float> positions(2 * 3, NAN), confidence(2, 0.0f);
  const bool selected[1] = {false};
  WriteNpz(out / "tracks.npz",
           {{"positions", NpyArray::Float32({2, 1, 3}, positions.data())},
            {"confidence", NpyArray::Float32({2, 1}, confidence.data())},
            {"frames", NpyArray::Int32({2}, frames.data())},
            {"selected", NpyArray::Bool({1}, selected)}});

  // Without masks the report says so.
  EvalReport report = EvaluateRun(out, ground_truth, sample / "scan.obj");
  EXPECT_FALSE(report.truth.measured);
  EXPECT_NE(report.truth.note.find("masks"), std::string::npos) << report.truth.note;

  for (const Camera& camera : calibration.cameras) {
    fs::create_directories(ground_truth / "masks" / camera.name);
    const cv::Mat mask = RasterizeSilhouette(camera, scan.V, scan.F);
    for (int f = 0; f < 2; ++f)
      cv::imwrite((ground_truth / "masks" / camera.name / ("00000" + std::to_string(f) + ".png"))
                      .string(),
                  mask);
  }
  report = EvaluateRun(out, ground_truth, sample / "scan.obj");
  ASSERT_TRUE(report.truth.measured) << report.truth.note;
  EXPECT_DOUBLE_EQ(report.truth.truth_overlap, 1.0);
  EXPECT_NEAR(report.truth.truth_volume_change, 0.0, 1e-6);
  EXPECT_NEAR(report.truth.truth_triangle_quality_change, 0.0, 1e-6);
  EXPECT_LT(report.truth.overlap, 0.9);  // 5 cm is several pixels at 320 px
  EXPECT_GT(report.truth.overlap, 0.2);
  EXPECT_NEAR(report.mean, 0.05, 1e-6);

  // A mask of the wrong size leaves the mask measures out, naming its file, camera and frame;
  // the vertex errors stand.
  const Camera& first = calibration.cameras[0];
  cv::imwrite((ground_truth / "masks" / first.name / "000001.png").string(),
              cv::Mat(10, 10, CV_8U, cv::Scalar(255)));
  report = EvaluateRun(out, ground_truth, sample / "scan.obj");
  EXPECT_FALSE(report.truth.measured);
  EXPECT_EQ(report.truth.overlap, 0.0);
  const std::string& what = report.truth.note;
  EXPECT_NE(what.find("000001.png"), std::string::npos) << what;
  EXPECT_NE(what.find(first.name), std::string::npos) << what;
  EXPECT_NE(what.find("frame 1"), std::string::npos) << what;
  EXPECT_NEAR(report.mean, 0.05, 1e-6);
}

TEST(EvaluateRun, MissingOutputIsNamed) {
  const fs::path sample = testing::SampleCapture();
  const fs::path out = testing::ScratchDir("evaluate_missing");
  try {
    EvaluateRun(out, sample / "ground_truth", sample / "scan.obj");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tracks.npz"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(out.string() + ": not the output folder of `meshcap run`"),
              std::string::npos) << e.what();
  }
}

// A run folder whose animation is the ground truth itself at `frames`, with `run_json` (none
// when empty).
fs::path TruthRun(const std::string& name, const std::vector<int32_t>& frames,
                  const std::string& run_json) {
  const fs::path sample = testing::SampleCapture();
  const NpyArray truth = ReadNpy(sample / "ground_truth" / "vertices.npy");
  const int V = static_cast<int>(truth.shape[1]);
  const std::vector<float> values = truth.ToFloat();
  const fs::path out = testing::ScratchDir(name);
  {
    Pc2Writer writer(out / "anim.pc2", V, 0.0f);
    for (int32_t f : frames)
      writer.Append(Eigen::Map<const PointsF>(values.data() + static_cast<size_t>(f) * V * 3, V, 3));
  }
  const int N = 1;
  std::vector<float> positions(frames.size() * 3);
  for (size_t i = 0; i < frames.size(); ++i)
    for (int k = 0; k < 3; ++k) positions[i * 3 + k] = values[frames[i] * V * 3 + k];
  std::vector<float> confidence(frames.size(), 100.0f);
  const bool selected[N] = {true};
  WriteNpz(out / "tracks.npz",
           {{"positions", NpyArray::Float32({frames.size(), N, 3}, positions.data())},
            {"confidence", NpyArray::Float32({frames.size(), N}, confidence.data())},
            {"frames", NpyArray::Int32({frames.size()}, frames.data())},
            {"selected", NpyArray::Bool({N}, selected)}});
  if (!run_json.empty()) testing::WriteText(out / "run.json", run_json);
  return out;
}

// A capture with a frame dropped from every camera has 23 frames against the ground truth's 24:
// its frame 5 is the truth's frame 6, and every later one is off by one.
TEST(EvaluateRun, GroundTruthOfAnotherFrameCountThanTheCaptureIsRefused) {
  const fs::path sample = testing::SampleCapture();
  const fs::path out = TruthRun("evaluate_frame_count", {0, 1, 2},
                                R"({"capture": "/somewhere/c23", "capture_frames": 23})");
  const std::string message = testing::InvalidArgumentMessage(
      [&] { EvaluateRun(out, sample / "ground_truth", sample / "scan.obj"); });
  EXPECT_NE(message.find((sample / "ground_truth" / "vertices.npy").string() + ": 24 frames"),
            std::string::npos) << message;
  EXPECT_NE(message.find("/somewhere/c23 has 23"), std::string::npos) << message;
  // The same run against a capture of 24 frames measures: the animation is the truth.
  const fs::path fits = TruthRun("evaluate_frame_count_fits", {0, 1, 2},
                                 R"({"capture": "/somewhere/c24", "capture_frames": 24})");
  EXPECT_NEAR(EvaluateRun(fits, sample / "ground_truth", sample / "scan.obj").mean, 0, 1e-9);
}

TEST(EvaluateRun, NonFiniteGroundTruthIsRefusedNamingTheFile) {
  const fs::path sample = testing::SampleCapture();
  const fs::path out = TruthRun("evaluate_nan", {0, 1}, "");
  NpyArray truth = ReadNpy(sample / "ground_truth" / "vertices.npy");
  std::vector<float> values = truth.ToFloat();
  const size_t V = truth.shape[1];
  values[(3 * V + 10) * 3 + 1] = NAN;
  const fs::path ground_truth = testing::ScratchDir("evaluate_nan_truth");
  WriteNpy(ground_truth / "vertices.npy", NpyArray::Float32(truth.shape, values.data()));
  const std::string message = testing::InvalidArgumentMessage(
      [&] { EvaluateRun(out, ground_truth, sample / "scan.obj"); });
  EXPECT_EQ(message.find((ground_truth / "vertices.npy").string() +
                         ": frame 3, vertex 10 is not a finite number"), 0u) << message;
}

TEST(EvaluateRun, AMalformedRunJsonIsNamed) {
  const fs::path sample = testing::SampleCapture();
  const fs::path out = TruthRun("evaluate_bad_run_json", {0, 1}, "{\"scan\": ");
  const std::string message = testing::InvalidArgumentMessage(
      [&] { EvaluateRun(out, sample / "ground_truth", sample / "scan.obj"); });
  EXPECT_EQ(message.find((out / "run.json").string() + ": not valid JSON"), 0u) << message;
}

}  // namespace
}  // namespace meshcap

#include "eval/evaluate.h"

#include <gtest/gtest.h>

#include "io/npy.h"
#include "io/pc2.h"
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

TEST(EvaluateRun, MissingOutputIsNamed) {
  const fs::path sample = testing::SampleCapture();
  const fs::path out = testing::ScratchDir("evaluate_missing");
  try {
    EvaluateRun(out, sample / "ground_truth", sample / "scan.obj");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tracks.npz"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace meshcap

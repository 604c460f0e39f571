#include "eval/metrics.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "camera/rasterize.h"
#include "mesh/geometry.h"
#include "test_support.h"

namespace meshcap {
namespace {

// A closed unit cube centred at (0, 0, 2), outward faces.
void Cube(Eigen::MatrixXd* V, Eigen::MatrixXi* F) {
  V->resize(8, 3);
  *V << -0.5, -0.5, 1.5, 0.5, -0.5, 1.5, 0.5, 0.5, 1.5, -0.5, 0.5, 1.5, -0.5, -0.5, 2.5, 0.5,
      -0.5, 2.5, 0.5, 0.5, 2.5, -0.5, 0.5, 2.5;
  F->resize(12, 3);
  *F << 0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4, 1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6,
      3, 0, 4, 3, 4, 7;
}

TEST(Percentile, InterpolatesLinearly) {
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4, 5}, 50), 3);
  EXPECT_DOUBLE_EQ(Percentile({0, 10}, 95), 9.5);
  EXPECT_DOUBLE_EQ(Percentile({7}, 95), 7);
}

TEST(VertexError, MeanPercentileAndMax) {
  Eigen::MatrixXd truth = Eigen::MatrixXd::Zero(4, 3), deformed = truth;
  deformed(0, 0) = 0.01;
  deformed(1, 1) = 0.03;
  deformed(2, 2) = -0.04;
  const VertexError error = MeasureVertexError(3, deformed, truth);
  EXPECT_EQ(error.frame, 3);
  EXPECT_NEAR(error.mean, 0.02, 1e-15);
  EXPECT_NEAR(error.max, 0.04, 1e-15);
  EXPECT_NEAR(error.p95, 0.03 + 0.85 * 0.01, 1e-12);
  EXPECT_THROW(MeasureVertexError(0, deformed.topRows(3), truth), std::invalid_argument);
}

TEST(MeasureFrame, ScaledCubeChangesVolumeByTheCubeOfTheScale) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  Cube(&V, &F);
  const double scan_volume = SignedVolume(V, F);
  ASSERT_NEAR(scan_volume, 1.0, 1e-12);
  const Eigen::Vector3d centre(0, 0, 2);
  const Eigen::MatrixXd scaled = ((V.rowwise() - centre.transpose()) * 1.1).rowwise() +
                                 centre.transpose();
  // One camera in front, its "silhouette" is the unscaled cube's own rendering.
  Camera camera;
  camera.width = camera.height = 101;
  camera.K << 100, 0, 50, 0, 100, 50, 0, 0, 1;
  const FrameMetrics same = MeasureFrame(0, {camera}, {RasterizeSilhouette(camera, V, F)}, V, V, F);
  EXPECT_DOUBLE_EQ(same.overlap, 1.0);
  EXPECT_NEAR(same.volume_change, 0.0, 1e-12);
  EXPECT_NEAR(same.triangle_quality_change, 0.0, 1e-12);
  const FrameMetrics bigger =
      MeasureFrame(1, {camera}, {RasterizeSilhouette(camera, V, F)}, V, scaled, F);
  EXPECT_NEAR(bigger.volume_change, 1.1 * 1.1 * 1.1 - 1.0, 1e-12);
  // The front faces cover pixel centres 17..83 (67 x 67, z 1.5, 33.3 px) and, scaled, 13..87
  // (75 x 75, z 1.45, 37.9 px): 1 - mismatched / silhouette pixels.
  EXPECT_NEAR(bigger.overlap, 1.0 - (75.0 * 75 - 67.0 * 67) / (67.0 * 67), 1e-12);
  // Scaling keeps every triangle's shape.
  EXPECT_NEAR(bigger.triangle_quality, same.triangle_quality, 1e-12);
  EXPECT_NEAR(bigger.triangle_quality_change, 0.0, 1e-12);
}

TEST(WriteMetricsJson, WritesTheSpecFieldsAndTheSummary) {
  RunMetrics metrics;
  metrics.features = 1207;
  metrics.mean_confidence = 65.18;
  metrics.timing["flow"] = 1.5;
  for (int f = 0; f < 2; ++f) {
    FrameMetrics frame;
    frame.frame = f;
    frame.overlap = 0.9 + 0.05 * f;
    frame.overlap_per_camera = {frame.overlap, frame.overlap};
    frame.volume_change = f ? -0.02 : 0.04;
    metrics.frames.push_back(frame);
  }
  const auto path = testing::ScratchDir("metrics_json") / "metrics.json";
  WriteMetricsJson(metrics, path);
  nlohmann::json json;
  std::ifstream(path) >> json;
  EXPECT_EQ(json["features"], 1207);
  EXPECT_DOUBLE_EQ(json["mean_confidence"].get<double>(), 65.18);
  EXPECT_DOUBLE_EQ(json["timing"]["flow"].get<double>(), 1.5);
  ASSERT_EQ(json["frames"].size(), 2u);
  EXPECT_DOUBLE_EQ(json["frames"][1]["overlap_per_camera"][0].get<double>(), 0.95);
  EXPECT_DOUBLE_EQ(json["summary"]["overlap"].get<double>(), 0.925);
  EXPECT_DOUBLE_EQ(json["summary"]["volume_change"].get<double>(), 0.03);
}

}  // namespace
}  // namespace meshcap

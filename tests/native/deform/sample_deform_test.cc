// The Cesium Man sample (blend_samples/cesium_walk): deform scan.obj with ~40 ground-truth
// vertices as perfect constraints and compare every vertex with ground_truth/vertices.npy.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "deform/constraint_selection.h"
#include "deform/deform_metrics.h"
#include "deform/laplacian_deformer.h"
#include "io/npy.h"
#include "mesh/mesh_io.h"
#include "test_support.h"

namespace meshcap {
namespace {

TEST(SampleDeformation, FollowsTheGroundTruthWithFortyPerfectConstraints) {
  const auto dir = testing::SampleCapture();
  if (!std::filesystem::exists(dir / "scan.obj") ||
      !std::filesystem::exists(dir / "ground_truth" / "vertices.npy"))
    GTEST_SKIP() << "sample capture not rendered";
  const MeshReadResult scan = ReadMesh(dir / "scan.obj");
  const NpyArray truth = ReadNpy(dir / "ground_truth" / "vertices.npy");
  ASSERT_EQ(truth.shape.size(), 3u);
  const int frames = static_cast<int>(truth.shape[0]);
  const int n = static_cast<int>(truth.shape[1]);
  ASSERT_EQ(n, scan.mesh.V.rows()) << "vertices.npy follows scan.obj's vertex order";
  const std::vector<float> data = truth.ToFloat();
  auto frame = [&](int t) {
    Eigen::MatrixXd V(n, 3);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) V(i, k) = data[(size_t(t) * n + i) * 3 + k];
    return V;
  };
  // Frame 0 is the scan itself (same order, float32 precision).
  EXPECT_LT((frame(0) - scan.mesh.V).cwiseAbs().maxCoeff(), 1e-5);

  const ConstraintSelection selection = SelectConstraints(
      frame(0), Eigen::VectorXd::Ones(n), scan.mesh.V, {.t_dist = 0.15, .seed = 0});
  const int h = static_cast<int>(selection.tracks.size());
  EXPECT_GE(h, 30);
  EXPECT_LE(h, 55);
  LaplacianDeformer deformer;
  deformer.Precompute(scan.mesh.V, scan.mesh.F, selection.target_vertices);
  double sum = 0, worst = 0, worst_volume = 0;
  for (int t = 0; t < frames; ++t) {
    const Eigen::MatrixXd truth_t = frame(t);
    Eigen::MatrixXd P(h, 3);
    for (int k = 0; k < h; ++k) P.row(k) = truth_t.row(selection.tracks[k]);
    const Eigen::MatrixXd V = deformer.Solve(P, Eigen::VectorXd::Ones(h));
    const double mean = (V - truth_t).rowwise().norm().mean();
    sum += mean;
    worst = std::max(worst, mean);
    worst_volume = std::max(worst_volume,
                            std::abs(ComputeDeformMetrics(scan.mesh.V, V, scan.mesh.F).volume_change));
  }
  const double mean = sum / frames;
  std::printf("sample: %d constraints, %d frames, mean per-vertex error %.2f cm (worst frame %.2f "
              "cm), %d solver vertices of %d, largest |volume change| %.2f%%\n",
              h, frames, 100 * mean, 100 * worst, deformer.solver_vertex_count(), n,
              100 * worst_volume);
  // Measured 0.52 cm mean, 0.72 cm worst frame (42 constraints, defaults).
  EXPECT_LT(mean, 0.007);
  EXPECT_LT(worst, 0.009);
}

}  // namespace
}  // namespace meshcap

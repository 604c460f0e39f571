#include "deform/align.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>

#include "io/capture.h"
#include "io/npy.h"
#include "mesh/mesh_io.h"
#include "test_support.h"

namespace meshcap {
namespace {

TEST(PrincipalAxes, OfAnAxisAlignedBoxAreSortedByExtent) {
  // Points on a 3 x 2 x 1 grid box: the longest extent is x, then y, then z.
  Eigen::MatrixXd points(27, 3);
  int i = 0;
  for (int x = -1; x <= 1; ++x)
    for (int y = -1; y <= 1; ++y)
      for (int z = -1; z <= 1; ++z) points.row(i++) << 3.0 * x + 5, 2.0 * y, 1.0 * z;
  Eigen::Vector3d centroid;
  Eigen::Matrix3d axes;
  PrincipalAxes(points, Eigen::VectorXd(), &centroid, &axes);
  EXPECT_TRUE(centroid.isApprox(Eigen::Vector3d(5, 0, 0)));
  EXPECT_NEAR(std::abs(axes(0, 0)), 1.0, 1e-12);
  EXPECT_NEAR(std::abs(axes(1, 1)), 1.0, 1e-12);
  EXPECT_NEAR(axes.determinant(), 1.0, 1e-12);
}

struct SampleFrame0 {
  TriangleMesh scan;
  Eigen::MatrixXd truth;  // ground-truth vertices at frame 0
  std::vector<Camera> cameras;
  std::vector<cv::Mat> masks;
};

SampleFrame0 LoadSample() {
  SampleFrame0 sample;
  const Capture capture = OpenCapture(testing::SampleCapture());
  sample.scan = ReadTriangleMesh(*capture.scan);
  const NpyArray npy = ReadNpy(capture.root / "ground_truth" / "vertices.npy");
  const std::vector<float> values = npy.ToFloat();
  sample.truth.resize(npy.shape[1], 3);
  for (Eigen::Index v = 0; v < sample.truth.rows(); ++v)
    for (int k = 0; k < 3; ++k) sample.truth(v, k) = values[v * 3 + k];
  sample.cameras = capture.calibration.cameras;
  for (const Camera& camera : sample.cameras)
    sample.masks.push_back(cv::imread(
        (capture.root / "ground_truth" / "masks" / camera.name / "000000.png").string(),
        cv::IMREAD_GRAYSCALE));
  return sample;
}

double Rms(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return std::sqrt((a - b).rowwise().squaredNorm().mean());
}

// With the true surface as the "hull", alignment must undo a rigid move almost exactly; this
// isolates PCA, the sign choice by silhouette overlap and ICP from the hull's own error.
TEST(AlignScanToHull, UndoesARotationAboutZAndATranslation) {
  const SampleFrame0 sample = LoadSample();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(35.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ())
                                .toRotationMatrix();
  const Eigen::MatrixXd moved =
      (sample.scan.V * R.transpose()).rowwise() + Eigen::RowVector3d(0.5, 0.0, 0.0);
  const Alignment alignment = AlignScanToHull(moved, sample.scan.F, sample.truth, sample.cameras,
                                              sample.masks, AlignOptions{});
  const double rms = Rms(alignment.Apply(moved), sample.truth);
  EXPECT_LT(rms, 0.005) << "overlap " << alignment.overlap;
  EXPECT_GT(alignment.overlap, 0.9);
  EXPECT_EQ(alignment.candidates, 4);
}

TEST(AlignScanToHull, NoneKeepsTheScanWhereItIs) {
  const SampleFrame0 sample = LoadSample();
  AlignOptions options;
  options.mode = AlignMode::kNone;
  const Alignment alignment = AlignScanToHull(sample.scan.V, sample.scan.F, Eigen::MatrixXd(),
                                              sample.cameras, sample.masks, options);
  EXPECT_TRUE(alignment.R.isIdentity());
  EXPECT_TRUE(alignment.t.isZero());
  EXPECT_GT(alignment.overlap, 0.9);  // the scan is frame 0 of the sample
}

}  // namespace
}  // namespace meshcap

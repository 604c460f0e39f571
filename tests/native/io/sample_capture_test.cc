// The committed sample capture (blend_samples/cesium_walk) is consistent: its calibration maps
// the ground-truth vertices into the ground-truth silhouettes in every camera and frame.
// Outline vertices lie exactly on the silhouette's edge, so "inside" means that one of the four
// pixel centres around the projected point is in the mask (nearest-pixel rounding would put
// about half of the outline outside at any resolution).
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include "io/capture.h"
#include "io/npy.h"
#include "test_support.h"

namespace meshcap {
namespace {

TEST(SampleCapture, HasEightCamerasAndAtLeast24Frames) {
  const Capture capture = OpenCapture(testing::SampleCapture());
  EXPECT_EQ(capture.cameras.size(), 8u);
  EXPECT_GE(capture.frame_count, 24);
  EXPECT_TRUE(capture.scan.has_value());
  EXPECT_TRUE(capture.has_ground_truth);
  for (const CameraSource& source : capture.cameras) EXPECT_TRUE(source.background.has_value());
}

TEST(SampleCapture, GroundTruthVerticesProjectInsideTheGroundTruthMasks) {
  const Capture capture = OpenCapture(testing::SampleCapture());
  const NpyArray vertices_npy = ReadNpy(capture.root / "ground_truth" / "vertices.npy");
  ASSERT_EQ(vertices_npy.shape.size(), 3u);
  ASSERT_EQ(vertices_npy.shape[0], static_cast<size_t>(capture.frame_count));
  const std::vector<float> vertices = vertices_npy.ToFloat();
  const size_t vertex_count = vertices_npy.shape[1];

  for (size_t c = 0; c < capture.cameras.size(); ++c) {
    const Camera& camera = capture.calibration.cameras[c];
    double worst = 1.0;
    int worst_frame = -1;
    for (int f = 0; f < capture.frame_count; ++f) {
      const auto mask_path = capture.root / "ground_truth" / "masks" / camera.name /
                             capture.cameras[c].frames[f].filename().replace_extension(".png");
      const cv::Mat mask = cv::imread(mask_path.string(), cv::IMREAD_GRAYSCALE);
      ASSERT_FALSE(mask.empty()) << mask_path;
      size_t inside = 0;
      for (size_t v = 0; v < vertex_count; ++v) {
        const float* p = &vertices[(f * vertex_count + v) * 3];
        Eigen::Vector2d pixel;
        if (!camera.Project({p[0], p[1], p[2]}, &pixel)) continue;
        const int x0 = static_cast<int>(std::floor(pixel.x()));
        const int y0 = static_cast<int>(std::floor(pixel.y()));
        bool hit = false;
        for (int y = y0; y <= y0 + 1; ++y)
          for (int x = x0; x <= x0 + 1; ++x)
            hit |= x >= 0 && y >= 0 && x < mask.cols && y < mask.rows && mask.at<uint8_t>(y, x) > 127;
        inside += hit;
      }
      const double fraction = static_cast<double>(inside) / vertex_count;
      if (fraction < worst) worst = fraction, worst_frame = f;
    }
    EXPECT_GE(worst, 0.98) << camera.name << " frame " << worst_frame;
  }
}

}  // namespace
}  // namespace meshcap

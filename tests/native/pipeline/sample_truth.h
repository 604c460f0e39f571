// The sample's ground truth for the fit tests: vertices at a frame, the renderer's masks.
#pragma once

#include <Eigen/Core>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "camera/camera.h"
#include "io/npy.h"

namespace meshcap::testing {

// Frame t of ground_truth/vertices.npy (#frames x #V x 3), as #V x 3.
inline Eigen::MatrixXd TruthAt(const NpyArray& truth, const std::vector<float>& data, int t) {
  const int n = static_cast<int>(truth.shape[1]);
  Eigen::MatrixXd V(n, 3);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) V(i, k) = data[(size_t(t) * n + i) * 3 + k];
  return V;
}

// Mean distance between the rows `ids` of A and B [m].
inline double MeanDistance(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                           const std::vector<int>& ids) {
  double sum = 0;
  for (int i : ids) sum += (A.row(i) - B.row(i)).norm();
  return ids.empty() ? 0 : sum / ids.size();
}

// ground_truth/masks/<camera>/<frame>.png of every camera, grey.
inline std::vector<cv::Mat> TruthMasks(const std::filesystem::path& capture,
                                       const std::vector<Camera>& cameras, int frame) {
  char name[32];
  std::snprintf(name, sizeof name, "%06d.png", frame);
  std::vector<cv::Mat> masks;
  for (const Camera& camera : cameras)
    masks.push_back(cv::imread((capture / "ground_truth" / "masks" / camera.name / name).string(),
                               cv::IMREAD_GRAYSCALE));
  return masks;
}

}  // namespace meshcap::testing

// The sample's ground truth for the fit tests: vertices at a frame, the renderer's masks.
#pragma once

#include <Eigen/Core>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "camera/camera.h"
#include "deform/constraint_selection.h"
#include "io/calibration.h"
#include "io/npy.h"
#include "mesh/mesh_io.h"
#include "test_support.h"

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

// The fit tests' case: the sample at `frame` where the feature solve got everything right but
// one hand (the vertices within 12 cm of the largest y), shifted by `shift` along +y.
struct DisplacedHand {
  Eigen::MatrixXd reference, truth, wrong;  // frame 0, the true frame, the shifted frame
  Eigen::MatrixXi F;
  Calibration calibration;
  std::vector<cv::Mat> masks;  // the renderer's, at `frame`
  std::vector<int> hand;       // the shifted vertices
  std::vector<int> rest;       // vertices more than 30 cm from the hand's end
  // T_DIST 0.2 m constraint vertices of the reference (the track vertices of the fits).
  std::vector<int> Constraints() const {
    return SelectConstraints(reference, Eigen::VectorXd::Ones(reference.rows()), reference,
                             {.t_dist = 0.2})
        .target_vertices;
  }
};

inline DisplacedHand MakeDisplacedHand(double shift, int frame = 12) {
  const auto dir = SampleCapture();
  const NpyArray npy = ReadNpy(dir / "ground_truth" / "vertices.npy");
  const std::vector<float> data = npy.ToFloat();
  DisplacedHand c;
  c.F = ReadMesh(dir / "scan.obj").mesh.F;
  c.reference = TruthAt(npy, data, 0);
  c.truth = TruthAt(npy, data, frame);
  c.calibration = ReadCalibrationJson(dir / "calibration.json");
  c.masks = TruthMasks(dir, c.calibration.cameras, frame);
  const double y_max = c.truth.col(1).maxCoeff();
  c.wrong = c.truth;
  for (int i = 0; i < c.truth.rows(); ++i) {
    if (c.truth(i, 1) > y_max - 0.12) c.hand.push_back(i), c.wrong(i, 1) += shift;
    if (c.truth(i, 1) < y_max - 0.3) c.rest.push_back(i);
  }
  return c;
}

}  // namespace meshcap::testing

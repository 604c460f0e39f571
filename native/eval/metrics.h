// Quality measures of a run (SPEC.md section 3, metrics.json; the paper's Table 1 and Fig. 6):
// multi-view silhouette overlap, volume change, triangle quality; and errors against ground
// truth (section 4).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "camera/camera.h"

namespace meshcap {

struct FrameMetrics {
  int frame = 0;                            // capture frame index
  double overlap = 0;                       // mean over cameras, 0..1 (camera/rasterize.h)
  std::vector<double> overlap_per_camera;   // in calibration order
  double volume_change = 0;                 // (volume - scan volume) / scan volume, signed
  double triangle_quality = 0;              // mean Frobenius-norm distortion, 0 = equilateral
  double triangle_quality_change = 0;       // mean |quality - the scan's|, per triangle
};

struct RunMetrics {
  std::vector<FrameMetrics> frames;
  int features = 0;            // 3D trajectories found (the paper's FEAT)
  int selected = 0;            // trajectories used as constraints
  double mean_confidence = 0;  // 1/m, over known positions of all trajectories (the paper's CV)
  std::map<std::string, double> timing;  // seconds per stage
  double scan_volume = 0;      // m^3
  double scan_triangle_quality = 0;
};

// Metrics of one deformed frame. V_scan  #V x 3 the (aligned) scan; V  #V x 3 at that frame;
// F  #F x 3; silhouettes CV_8U per camera, in calibration order.
FrameMetrics MeasureFrame(int frame, const std::vector<Camera>& cameras,
                          const std::vector<cv::Mat>& silhouettes, const Eigen::MatrixXd& V_scan,
                          const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);

void WriteMetricsJson(const RunMetrics& metrics, const std::filesystem::path& path);

// Per-frame error of deformed vertices against ground_truth/vertices.npy (metres).
struct VertexError {
  int frame = 0;
  double mean = 0, p95 = 0, max = 0;
};
// deformed and truth: #V x 3 at the same frame, same vertex order.
VertexError MeasureVertexError(int frame, const Eigen::MatrixXd& deformed,
                               const Eigen::MatrixXd& truth);

// Percentile (0..100) of a sample by linear interpolation; NaN for an empty sample.
double Percentile(std::vector<double> values, double percent);

}  // namespace meshcap

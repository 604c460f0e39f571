#include "eval/metrics.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "camera/rasterize.h"
#include "deform/deform_metrics.h"
#include "mesh/geometry.h"
#include "util/error.h"
#include "util/output_files.h"

namespace meshcap {

FrameMetrics MeasureFrame(int frame, const std::vector<Camera>& cameras,
                          const std::vector<cv::Mat>& silhouettes, const Eigen::MatrixXd& V_scan,
                          const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  if (cameras.size() != silhouettes.size())
    ThrowInvalid("MeasureFrame: ", cameras.size(), " cameras but ", silhouettes.size(),
                 " silhouettes");
  FrameMetrics metrics;
  metrics.frame = frame;
  double sum = 0;
  for (size_t c = 0; c < cameras.size(); ++c) {
    const double overlap = SilhouetteOverlap(RasterizeSilhouette(cameras[c], V, F), silhouettes[c]);
    metrics.overlap_per_camera.push_back(overlap);
    sum += overlap;
  }
  metrics.overlap = cameras.empty() ? 0 : sum / cameras.size();
  const DeformMetrics shape = ComputeDeformMetrics(V_scan, V, F);
  metrics.volume_change = shape.volume_change;
  metrics.triangle_quality = shape.triangle_quality;
  const Eigen::VectorXd quality = TriangleQuality(V, F), scan_quality = TriangleQuality(V_scan, F);
  double change = 0;
  int counted = 0;
  for (Eigen::Index f = 0; f < quality.size() && f < scan_quality.size(); ++f) {
    if (!std::isfinite(scan_quality[f])) continue;  // degenerate in the scan: no shape to keep
    change += std::abs(std::min(quality[f], DegenerateTriangleQuality()) - scan_quality[f]);
    ++counted;
  }
  metrics.triangle_quality_change = counted ? change / counted : 0;
  return metrics;
}

void WriteMetricsJson(const RunMetrics& metrics, const std::filesystem::path& path) {
  nlohmann::json root;
  root["format"] = "meshcap.metrics.v1";
  nlohmann::json frames = nlohmann::json::array();
  double overlap = 0, volume = 0, quality = 0, quality_change = 0;
  for (const FrameMetrics& frame : metrics.frames) {
    frames.push_back({{"frame", frame.frame},
                      {"overlap", frame.overlap},
                      {"overlap_per_camera", frame.overlap_per_camera},
                      {"volume_change", frame.volume_change},
                      {"triangle_quality", frame.triangle_quality},
                      {"triangle_quality_change", frame.triangle_quality_change}});
    overlap += frame.overlap;
    volume += std::abs(frame.volume_change);
    quality += frame.triangle_quality;
    quality_change += frame.triangle_quality_change;
  }
  const double n = std::max<size_t>(1, metrics.frames.size());
  root["frames"] = frames;
  root["features"] = metrics.features;
  root["selected"] = metrics.selected;
  root["mean_confidence"] = metrics.mean_confidence;
  root["timing"] = metrics.timing;
  root["scan_volume"] = metrics.scan_volume;
  root["scan_triangle_quality"] = metrics.scan_triangle_quality;
  // The paper's Table 1 row, averaged over frames (VOL is the mean absolute change).
  root["summary"] = {{"overlap", overlap / n},
                     {"volume_change", volume / n},
                     {"triangle_quality", quality / n},
                     {"triangle_quality_change", quality_change / n}};
  WriteFileAtomically(path, root.dump(2) + "\n");
}

double Percentile(std::vector<double> values, double percent) {
  if (values.empty()) return NAN;
  std::sort(values.begin(), values.end());
  const double at = std::clamp(percent, 0.0, 100.0) / 100.0 * (values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(at));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (at - lo) * (values[hi] - values[lo]);
}

VertexError MeasureVertexError(int frame, const Eigen::MatrixXd& deformed,
                               const Eigen::MatrixXd& truth) {
  if (deformed.rows() != truth.rows() || deformed.cols() != 3 || truth.cols() != 3)
    ThrowInvalid("frame ", frame, ": the deformed mesh has ", deformed.rows(),
                 " vertices, the ground truth ", truth.rows());
  std::vector<double> errors(deformed.rows());
  for (Eigen::Index i = 0; i < deformed.rows(); ++i)
    errors[i] = (deformed.row(i) - truth.row(i)).norm();
  VertexError error;
  error.frame = frame;
  if (errors.empty()) return error;
  double sum = 0;
  for (double e : errors) sum += e;
  error.mean = sum / errors.size();
  error.p95 = Percentile(errors, 95);
  error.max = *std::max_element(errors.begin(), errors.end());
  return error;
}

}  // namespace meshcap

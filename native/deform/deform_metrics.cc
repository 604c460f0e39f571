#include "deform/deform_metrics.h"

#include <cmath>

#include "mesh/geometry.h"
#include "util/error.h"

namespace meshcap {

double VolumeChange(const Eigen::MatrixXd& V_scan, const Eigen::MatrixXd& V,
                    const Eigen::MatrixXi& F) {
  if (V_scan.rows() != V.rows() || V.cols() != 3 || V_scan.cols() != 3)
    ThrowInvalid("VolumeChange: scan has ", V_scan.rows(), " vertices, deformed mesh ", V.rows());
  const double reference = SignedVolume(V_scan, F);
  if (!(std::abs(reference) > 0)) return 0.0;
  return (SignedVolume(V, F) - reference) / std::abs(reference);
}

DeformMetrics ComputeDeformMetrics(const Eigen::MatrixXd& V_scan, const Eigen::MatrixXd& V,
                                   const Eigen::MatrixXi& F) {
  DeformMetrics metrics;
  metrics.volume = SignedVolume(V, F);
  metrics.volume_change = VolumeChange(V_scan, V, F);
  metrics.triangle_quality = MeanTriangleQuality(V, F, V_scan);
  return metrics;
}

}  // namespace meshcap

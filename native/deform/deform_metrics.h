// Per-frame shape measures of the deformed scan for metrics.json (SPEC section 3).
#pragma once

#include <Eigen/Core>

namespace meshcap {

struct DeformMetrics {
  double volume = 0;            // [m^3] signed enclosed volume of the deformed mesh
  double volume_change = 0;     // (volume - scan volume) / |scan volume|, signed; 0.015 = +1.5%
  double triangle_quality = 0;  // mean Frobenius-norm distortion (geometry.h), 0 = equilateral
};

// V_scan  #V x 3 the scan (reference) vertices; V  #V x 3 the deformed vertices; F  #F x 3.
// volume_change is 0 when the scan encloses no volume (open or flat mesh).
DeformMetrics ComputeDeformMetrics(const Eigen::MatrixXd& V_scan, const Eigen::MatrixXd& V,
                                   const Eigen::MatrixXi& F);
double VolumeChange(const Eigen::MatrixXd& V_scan, const Eigen::MatrixXd& V,
                    const Eigen::MatrixXi& F);

}  // namespace meshcap

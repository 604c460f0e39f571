// The silhouette of a triangle mesh seen by a calibrated camera (for multi-view overlap and for
// choosing among alignments).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "camera/camera.h"

namespace meshcap {

// V  #V x 3 world positions (metres); F  #F x 3 vertex indices.
// Returns CV_8U, camera.height x camera.width, 255 where a triangle covers the pixel centre.
// Vertices project with lens distortion; triangles with a vertex behind the camera are skipped.
cv::Mat RasterizeSilhouette(const Camera& camera, const Eigen::MatrixXd& V,
                            const Eigen::MatrixXi& F);

// 1 - |model XOR silhouette| / |silhouette|, clamped to [0, 1]: the paper's multi-view overlap
// for one camera (the share of silhouette pixels not contradicted by the model). Both CV_8U,
// non-zero = inside. An empty silhouette gives 1 when the model is empty too, else 0.
double SilhouetteOverlap(const cv::Mat& model, const cv::Mat& silhouette);

}  // namespace meshcap

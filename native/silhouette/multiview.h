// Multi-view recovery of what colour misses (beyond the paper's step 1).
//
// Surfaces lit only by the floor's bounce (the soles of a lifted foot seen from behind, shaded
// insteps) have the floor's colour: no per-pixel test against the plate finds them. The other
// cameras see them from the side, so the visual hull carved from the other cameras' silhouettes
// holds them. A pixel outside a camera's silhouette is added when its viewing ray runs at least
// SilhouetteOptions::multiview_depth inside that hull, within the lowest multiview_band of the
// subject's height. Higher up the other cameras' hull bulges where the body is concave (between
// arms and torso) and would add the background there; near the floor the feet are small and
// the hull is tight (docs/silhouette_errors.md).
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "camera/camera.h"
#include "silhouette/silhouette.h"

namespace meshcap {

// One frame's silhouettes (CV_8U, non-zero = subject, one per camera, each of its camera's
// size), modified in place: recovered pixels are set to 255 in the cameras whose `editable` is
// true (masks given by the user are not). Empty silhouettes are neither edited nor carved
// with. Returns the pixels added per camera; all zero when fewer than three cameras have a
// silhouette, when they do not intersect, or when options.multiview_depth is 0.
std::vector<int> RecoverFromOtherViews(const std::vector<Camera>& cameras,
                                       const std::vector<bool>& editable,
                                       const SilhouetteOptions& options,
                                       std::vector<cv::Mat>* silhouettes);

}  // namespace meshcap

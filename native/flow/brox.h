// The kBrox backend (see flow.h). Internal to the flow module.
#pragma once

#include <opencv2/core.hpp>

#include "flow/flow.h"

namespace meshcap::flow_internal {

// a, b: same size and type, CV_8UC1/3 or CV_32FC1/3 in grey levels (0..255); options
// already checked. init: optional CV_32FC2 flow at full resolution to start from; with it, the
// pyramid stops at first_level_max_scale (coarsest level at least this fraction of the image),
// as a refinement. Returns the CV_32FC2 flow a -> b.
cv::Mat BroxFlow(const cv::Mat& a, const cv::Mat& b, const FlowOptions& options,
                 const cv::Mat& init = cv::Mat(), double coarsest_scale = 0.0);

}  // namespace meshcap::flow_internal

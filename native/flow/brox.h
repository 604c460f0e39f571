// The kBrox backend (see flow.h). Internal to the flow module.
#pragma once

#include <functional>
#include <opencv2/core.hpp>

#include "flow/flow.h"

namespace meshcap::flow_internal {

// a, b: same size and type, CV_8UC1/3 or CV_32FC1/3 in grey levels (0..255); options
// already checked. init: optional CV_32FC2 flow at full resolution to start from; with it, the
// pyramid stops at first_level_max_scale (coarsest level at least this fraction of the image),
// as a refinement. coarse_sor_iterations > 0: SOR sweeps below full resolution (instead of
// options.sor_iterations). split_overlap > 0: each level is solved as two row bands on two
// threads that overlap by this many rows (approximate; faster for small images). Returns the
// CV_32FC2 flow a -> b.
cv::Mat BroxFlow(const cv::Mat& a, const cv::Mat& b, const FlowOptions& options,
                 const cv::Mat& init = cv::Mat(), double coarsest_scale = 0.0,
                 int coarse_sor_iterations = 0, int split_overlap = 0);

// BroxFlow from the flow make_init() returns (CV_32FC2, full resolution), which it computes on
// one thread while it builds the pyramid on another.
cv::Mat BroxRefine(const cv::Mat& a, const cv::Mat& b, const FlowOptions& options,
                   const std::function<cv::Mat()>& make_init, double coarsest_scale,
                   int coarse_sor_iterations, int split_overlap);

// A CV_32FC2 matrix of `size` for a result, reusing one that an earlier call on this thread
// returned once its caller has let go of it (fresh pages cost a fault each).
cv::Mat PooledFlow(cv::Size size);

}  // namespace meshcap::flow_internal

// Decoding every image of a capture up front, so a broken frame is found before a long run
// rather than at its frame (`meshcap info --check`).
#pragma once

#include <string>
#include <vector>

#include "io/capture.h"
#include "util/progress.h"

namespace meshcap {

// Decodes every frame, plate and mask of every camera as a run would (FrameReader: truncation,
// sizes against the calibration, videos that end early) and returns one message per problem,
// each naming the file, the camera and the frame; empty when every image is usable. A video
// camera stops at its first bad frame (its decoder cannot go on). Progress stage "check"; a
// callback returning false throws Cancelled.
std::vector<std::string> CheckCaptureImages(const Capture& capture,
                                            const ProgressCallback& progress = {});

}  // namespace meshcap

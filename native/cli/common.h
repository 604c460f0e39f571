// Helpers shared by the subcommands: frame ranges and progress on stderr.
#pragma once

#include <string>

#include "flow/flow.h"
#include "track/tracker.h"
#include "util/progress.h"

namespace meshcap::cli {

// "a:b" -> frames a .. b-1 (either side may be empty: "5:" to the end). Empty text = all.
void ParseFrameRange(const std::string& text, TrackRunOptions* run);

// "NAME=VALUE": sets a numeric FlowOptions field by its C++ name (flow.h); `flag` names the
// option in the error message.
void ApplyFlowSetting(FlowOptions* options, const std::string& assignment, const char* flag);

// A callback that redraws one status line on stderr: stage, percent, camera, frame, seconds.
ProgressCallback StderrProgress();

}  // namespace meshcap::cli

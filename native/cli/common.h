// Helpers shared by the subcommands: frame ranges and progress on stderr.
#pragma once

#include <string>

#include "track/tracker.h"
#include "util/progress.h"

namespace meshcap::cli {

// "a:b" -> frames a .. b-1 (either side may be empty: "5:" to the end). Empty text = all.
void ParseFrameRange(const std::string& text, TrackRunOptions* run);

// A callback that redraws one status line on stderr: stage, percent, camera, frame, seconds.
ProgressCallback StderrProgress();

}  // namespace meshcap::cli

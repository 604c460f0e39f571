// Ctrl-C during a long command (run, track): the first SIGINT asks the work to stop at its next
// progress report, which ends it with meshcap::Cancelled (exit status 130) after the outputs'
// temporaries are removed, so OUT keeps its previous files (util/output_files.h); a second
// SIGINT ends the program at once.
#pragma once

#include "util/progress.h"

namespace meshcap::cli {

// `inner` (may be empty: --quiet) behind the interrupt check; installs the SIGINT handler.
ProgressCallback CancelOnInterrupt(ProgressCallback inner);

}  // namespace meshcap::cli

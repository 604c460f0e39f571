// Ctrl-C during a command that writes (run, track, silhouettes, hull, calib convert): the first
// SIGINT, SIGTERM or SIGHUP asks the work to stop at its next progress report, which ends it with
// meshcap::Cancelled after the outputs' temporaries are removed, so OUT keeps its previous files
// (util/output_files.h); "meshcap: cancelling (Ctrl-C again to stop at once)" is printed on
// stderr as soon as the signal comes, --quiet or not. A second signal ends the program at once;
// what it leaves in OUT is removed by the next command that writes there (RemoveAbandonedOutputs).
#pragma once

#include <string>
#include <vector>

#include "util/progress.h"

namespace meshcap::cli {

// `inner` (may be empty: --quiet) behind the interrupt check; installs the signal handlers.
ProgressCallback CancelOnInterrupt(ProgressCallback inner);
// A long command's progress: the status line on stderr (none when `quiet`), cancelled by a
// signal as above.
ProgressCallback CommandProgress(bool quiet);
// Each note ("removed ... left by meshcap process N") on stderr, prefixed "meshcap: ".
void PrintNotes(const std::vector<std::string>& notes);
// The folder that the output file `file` goes into ("." for a bare name), checked before any
// work and cleared of the temporaries of `file` a killed command left there (only those: the
// folder may be anyone's; PrepareOutputFolder, notes printed).
void PrepareFolderOf(const std::string& file);

// Whether a signal above has come (an atomic load: callable anywhere).
bool InterruptReceived();

// The exit status of a cancelled command: 128 + the signal that cancelled it (130 for SIGINT,
// 143 for SIGTERM, 129 for SIGHUP), 130 when no signal did.
int CancelledExitStatus();

}  // namespace meshcap::cli

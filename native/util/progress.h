// Progress reporting and cancellation for long work (tracking, flow, baking).
#pragma once

#include <atomic>
#include <functional>
#include <mutex>
#include <string>

#include "util/error.h"

namespace meshcap {

struct Progress {
  std::string stage;   // e.g. "silhouettes", "flow", "features", "deform"
  std::string camera;  // empty when the stage is not per camera
  int frame = -1;      // capture frame index, -1 when not per frame
  double fraction = 0; // overall fraction of this stage done, 0..1
};

// Returns false to cancel. Called from worker threads, never concurrently (see ProgressReporter).
using ProgressCallback = std::function<bool(const Progress&)>;

// Serialises calls to a user callback from several threads and remembers a cancellation, so that
// every worker stops at its next check.
class ProgressReporter {
 public:
  explicit ProgressReporter(ProgressCallback callback) : callback_(std::move(callback)) {}

  // Reports and throws Cancelled when the callback (now or earlier) asked to stop.
  void Report(const Progress& progress);
  // Throws Cancelled when an earlier report was answered with false.
  void ThrowIfCancelled() const;
  bool cancelled() const { return cancelled_; }

 private:
  ProgressCallback callback_;
  std::mutex mutex_;
  std::atomic<bool> cancelled_ = false;
};

}  // namespace meshcap

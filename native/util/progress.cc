#include "util/progress.h"

namespace meshcap {

void ProgressReporter::Report(const Progress& progress) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!cancelled_ && callback_ && !callback_(progress)) cancelled_ = true;
  }
  if (cancelled_) throw Cancelled("cancelled during " + progress.stage);
}

void ProgressReporter::ThrowIfCancelled() const {
  if (cancelled_) throw Cancelled();
}

}  // namespace meshcap

#include "cli/interrupt.h"

#include <atomic>
#include <csignal>
#include <iostream>

namespace meshcap::cli {

namespace {

std::atomic<bool> interrupted{false};
static_assert(std::atomic<bool>::is_always_lock_free, "set from a signal handler");

extern "C" void OnInterrupt(int) {
  interrupted.store(true);
  std::signal(SIGINT, SIG_DFL);  // the second Ctrl-C is not caught
}

}  // namespace

ProgressCallback CancelOnInterrupt(ProgressCallback inner) {
  struct sigaction action = {};
  action.sa_handler = OnInterrupt;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  return [inner = std::move(inner)](const Progress& progress) {
    if (interrupted.load()) return false;
    return inner ? inner(progress) : true;
  };
}

}  // namespace meshcap::cli

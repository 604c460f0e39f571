#include "deform/thread_pair.h"

#include <chrono>

#include <immintrin.h>

namespace meshcap {

namespace {
// Spin this long for the next task before sleeping: a frame issues several tasks a fraction of
// a millisecond apart, and waking a sleeping thread costs tens of microseconds.
// Spinning pauses rather than yields: sched_yield hands the core to any other runnable process
// (a niced compiler) for its whole time slice, milliseconds, longer than the task.
constexpr auto kSpin = std::chrono::microseconds(200);
}  // namespace

ThreadPair::ThreadPair() : worker_([this] { Loop(); }) {}

ThreadPair::~ThreadPair() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    generation_.fetch_add(1);
  }
  wake_.notify_one();
  worker_.join();
}

void ThreadPair::Run(const std::function<void(int)>& part) {
  unsigned generation;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    task_ = &part;
    error_ = nullptr;
    generation = generation_.fetch_add(1) + 1;
  }
  wake_.notify_one();
  std::exception_ptr own;
  try {
    part(0);
  } catch (...) {
    own = std::current_exception();
  }
  // The worker's half takes about as long as ours: spin, then give way if it was descheduled.
  const auto spin_end = std::chrono::steady_clock::now() + 4 * kSpin;
  while (finished_.load(std::memory_order_acquire) != generation) {
    if (std::chrono::steady_clock::now() < spin_end) _mm_pause();
    else std::this_thread::yield();
  }
  if (error_) std::rethrow_exception(error_);
  if (own) std::rethrow_exception(own);
}

void ThreadPair::Loop() {
  unsigned seen = 0;
  for (;;) {
    const auto spin_end = std::chrono::steady_clock::now() + kSpin;
    while (generation_.load(std::memory_order_acquire) == seen &&
           std::chrono::steady_clock::now() < spin_end)
      _mm_pause();
    const std::function<void(int)>* task;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return generation_.load() != seen; });
      if (stop_) return;
      seen = generation_.load();
      task = task_;
    }
    try {
      (*task)(1);
    } catch (...) {
      error_ = std::current_exception();
    }
    finished_.store(seen, std::memory_order_release);
  }
}

}  // namespace meshcap

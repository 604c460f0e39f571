#include "deform/thread_pair.h"

#include <chrono>

#include <immintrin.h>

namespace meshcap {

namespace {
// Spin this long for the next Run before sleeping: a frame issues several a fraction of a
// millisecond apart, and waking a sleeping thread costs tens of microseconds. Spinning pauses
// rather than yields: sched_yield hands the core to any other runnable process for its whole
// time slice, milliseconds, longer than the task.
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

void ThreadPair::Work(uint32_t generation) {
  for (;;) {
    uint64_t claim = next_.load(std::memory_order_acquire);
    int index;
    for (;;) {
      if (uint32_t(claim >> 32) != generation) return;
      index = int(uint32_t(claim));
      if (index >= count_) return;
      if (next_.compare_exchange_weak(claim, claim + 1, std::memory_order_acq_rel)) break;
    }
    try {
      (*task_)(index);
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex_);
      if (!error_) error_ = std::current_exception();
    }
    done_.fetch_add(1, std::memory_order_acq_rel);
  }
}

void ThreadPair::Run(int count, const std::function<void(int)>& task) {
  if (count <= 0) return;
  uint32_t generation;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    task_ = &task;
    count_.store(count);
    error_ = nullptr;
    done_.store(0);
    generation = generation_.load() + 1;
    next_.store(uint64_t(generation) << 32, std::memory_order_release);
    generation_.store(generation, std::memory_order_release);
  }
  wake_.notify_one();
  Work(generation);
  // Only tasks the worker is running remain.
  const auto spin_end = std::chrono::steady_clock::now() + 4 * kSpin;
  while (done_.load(std::memory_order_acquire) != count) {
    if (std::chrono::steady_clock::now() < spin_end) _mm_pause();
    else std::this_thread::yield();
  }
  if (error_) std::rethrow_exception(error_);
}

void ThreadPair::Loop() {
  uint32_t seen = 0;
  for (;;) {
    const auto spin_end = std::chrono::steady_clock::now() + kSpin;
    while (generation_.load(std::memory_order_acquire) == seen &&
           std::chrono::steady_clock::now() < spin_end)
      _mm_pause();
    uint32_t generation;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return generation_.load() != seen; });
      if (stop_) return;
      generation = seen = generation_.load();
    }
    Work(generation);
  }
}

}  // namespace meshcap

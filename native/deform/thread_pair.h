// A persistent second thread for splitting per-frame loops (the target machine has 2 cores; a
// frame lasts a few milliseconds, so starting threads per call would cost too much). The
// machine is shared: when the second core is busy elsewhere the worker may start late, so work
// is handed out as tasks that either thread claims, and the caller never waits for a task the
// worker has not begun.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

namespace meshcap {

class ThreadPair {
 public:
  ThreadPair();
  ~ThreadPair();
  ThreadPair(const ThreadPair&) = delete;
  ThreadPair& operator=(const ThreadPair&) = delete;

  // Runs task(0) .. task(count - 1), each once, on the calling thread and the worker; returns
  // when all are done. The first exception thrown by a task is rethrown here. Not reentrant.
  void Run(int count, const std::function<void(int)>& task);

 private:
  void Loop();
  // Claims and runs tasks of `generation` until none is left.
  void Work(uint32_t generation);

  std::mutex mutex_;
  std::condition_variable wake_;
  const std::function<void(int)>* task_ = nullptr;
  std::atomic<int> count_{0};
  std::atomic<uint32_t> generation_{0};  // bumped per Run
  // (generation << 32) | next unclaimed task: a late worker cannot claim a newer Run's tasks.
  std::atomic<uint64_t> next_{0};
  std::atomic<int> done_{0};
  std::mutex error_mutex_;
  std::exception_ptr error_;
  bool stop_ = false;
  std::thread worker_;  // last: it starts running Loop() once constructed
};

}  // namespace meshcap

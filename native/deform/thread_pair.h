// A persistent second thread for splitting per-frame loops in two (the target machine has 2
// cores; a frame lasts a few milliseconds, so starting threads per call would cost too much).
#pragma once

#include <atomic>
#include <condition_variable>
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

  // Runs part(0) on the calling thread and part(1) on the worker; returns when both are done.
  // An exception from either part is rethrown here (the worker's first). Not reentrant.
  void Run(const std::function<void(int)>& part);

 private:
  void Loop();

  std::thread worker_;
  std::mutex mutex_;
  std::condition_variable wake_;
  const std::function<void(int)>* task_ = nullptr;
  std::atomic<unsigned> generation_{0};  // bumped per task
  std::atomic<unsigned> finished_{0};    // generation the worker last completed
  std::exception_ptr error_;
  bool stop_ = false;
};

}  // namespace meshcap

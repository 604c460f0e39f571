#include "cli/interrupt.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <mutex>
#include <thread>

#include "cli/common.h"
#include "util/output_files.h"

namespace meshcap::cli {

namespace {

constexpr int kSignals[] = {SIGINT, SIGTERM, SIGHUP};

std::atomic<int> received{0};  // the first signal, 0 before it
std::atomic<bool> announced{false};
int wake_fd = -1;  // the write end of the pipe the announcing thread waits on
static_assert(std::atomic<int>::is_always_lock_free, "set from a signal handler");

// Only async-signal-safe calls: the message is printed by the thread waiting on the pipe.
extern "C" void OnSignal(int signal) {
  const int saved_errno = errno;
  int none = 0;
  received.compare_exchange_strong(none, signal);
  struct sigaction action = {};
  action.sa_handler = SIG_DFL;  // the second signal, any of them, is not caught
  sigemptyset(&action.sa_mask);
  for (int s : kSignals) sigaction(s, &action, nullptr);
  if (wake_fd >= 0) {
    const char byte = 1;
    [[maybe_unused]] const ssize_t ignored = write(wake_fd, &byte, 1);
  }
  errno = saved_errno;
}

// Once, from the announcing thread or else from the next progress report; never from the
// signal handler (PrintLine takes a mutex).
void Announce() {
  static std::mutex mutex;  // the second caller waits for the line: it precedes "cancelled"
  const std::lock_guard<std::mutex> lock(mutex);
  const int signal = received.load();
  if (signal == 0 || announced.exchange(true)) return;
  PrintLine(std::string("meshcap: cancelling (") +
            (signal == SIGINT ? "Ctrl-C" : signal == SIGTERM ? "SIGTERM" : "SIGHUP") +
            " again to stop at once)");
}

void Install() {
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) == 0) {
    wake_fd = fds[1];
    std::thread([read_fd = fds[0]] {
      char byte;
      while (read(read_fd, &byte, 1) < 0 && errno == EINTR) {
      }
      Announce();
    }).detach();
  }
  struct sigaction action = {};
  action.sa_handler = OnSignal;
  sigemptyset(&action.sa_mask);
  for (int s : kSignals) sigaction(s, &action, nullptr);
}

}  // namespace

ProgressCallback CancelOnInterrupt(ProgressCallback inner) {
  static std::once_flag installed;
  std::call_once(installed, Install);
  return [inner = std::move(inner)](const Progress& progress) {
    if (received.load() != 0) {
      Announce();
      return false;
    }
    return inner ? inner(progress) : true;
  };
}

bool InterruptReceived() { return received.load() != 0; }

int CancelledExitStatus() {
  const int signal = received.load();
  return signal == 0 ? 130 : 128 + signal;
}

ProgressCallback CommandProgress(bool quiet) {
  return CancelOnInterrupt(quiet ? ProgressCallback() : StderrProgress());
}

void PrintNotes(const std::vector<std::string>& notes) { PrintLines("meshcap: ", notes); }

void PrepareFolderOf(const std::string& file) {
  const std::filesystem::path path(file);
  const std::filesystem::path folder = path.parent_path();
  PrintNotes(PrepareOutputFolder(folder.empty() ? "." : folder, "output folder",
                                 path.filename().string()));
  // Through a symbolic link the temporaries are beside the file it names: a killed write's
  // are there.
  const std::filesystem::path target = WriteTarget(path);
  if (target != path) {
    const std::filesystem::path target_folder = target.parent_path();
    PrintNotes(RemoveAbandonedOutputs(target_folder.empty() ? "." : target_folder,
                                      target.filename().string()));
  }
}

}  // namespace meshcap::cli

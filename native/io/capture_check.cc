#include "io/capture_check.h"

#include <mutex>
#include <opencv2/core.hpp>
#include <stdexcept>

#include "io/frame_reader.h"

namespace meshcap {

std::vector<std::string> CheckCaptureImages(const Capture& capture,
                                            const ProgressCallback& progress) {
  // Nothing is kept: each image is decoded once and dropped.
  FrameReader reader(capture, {.cache_bytes = 0});
  ProgressReporter reporter(progress);
  const int cameras = reader.camera_count();
  const int frames = reader.frame_count();
  std::vector<std::vector<std::string>> problems(cameras);
  long long done = 0;
  std::mutex count_mutex;  // counted and reported together, or the percent goes back
  const double total = static_cast<double>(cameras) * frames;

  // Cameras in parallel (the reader is thread-safe; a video decodes one frame at a time).
  cv::parallel_for_(cv::Range(0, cameras), [&](const cv::Range& range) {
    for (int c = range.start; c < range.end; ++c) {
      auto attempt = [&](auto&& read) {
        try {
          read();
          return true;
        } catch (const std::invalid_argument& e) {
          problems[c].push_back(e.what());
          return false;
        }
      };
      if (reader.HasBackground(c)) attempt([&] { reader.Background(c); });
      const bool video = capture.cameras[c].kind == FrameSourceKind::kVideo;
      for (int f = 0; f < frames; ++f) {
        if (reporter.cancelled()) return;
        const bool ok = attempt([&] { reader.Frame(c, f); });
        if (reader.HasMasks(c)) attempt([&] { reader.Mask(c, f); });
        if (progress) {
          try {
            const std::lock_guard<std::mutex> lock(count_mutex);
            reporter.Report({"check", capture.cameras[c].name, f, ++done / total});
          } catch (const Cancelled&) {
            return;  // thrown again below, outside the workers
          }
        }
        if (!ok && video) break;
      }
    }
  });
  reporter.ThrowIfCancelled();
  std::vector<std::string> all;
  for (auto& list : problems) all.insert(all.end(), list.begin(), list.end());
  return all;
}

}  // namespace meshcap

// On-demand decoding of a capture's pixels: camera frames (image folders or videos), clean plates
// and masks, behind a bounded, thread-safe LRU cache.
//
// Images are returned as they are stored (no undistortion): lens distortion is applied where
// pixels become rays and back (Camera::Project / Camera::RayDirection).
#pragma once

#include <cstddef>
#include <filesystem>
#include <list>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <unordered_map>
#include <vector>

#include "io/capture.h"

namespace meshcap {

struct FrameReaderOptions {
  // Upper bound of the decoded images kept in memory, bytes (default 512 MiB: about 170 RGB
  // frames at 1004x1004). 0 disables caching.
  size_t cache_bytes = size_t{512} << 20;
  // Videos: a forward jump of at most this many frames is decoded through (sequential reads are
  // cheap); longer jumps, and any backward jump, seek (CAP_PROP_POS_FRAMES). Frames, default 32.
  // A backward seek lands up to min(this, half a camera's share of cache_bytes) frames early.
  // A video with a variable frame rate (!CameraSource::video_seekable) always decodes forward.
  int max_forward_decode = 32;

  bool Check(std::string* error) const;
};

// Decodes an image file, detecting truncation (a JPEG without its EOI marker, a PNG without its
// IEND chunk) and damaged JPEG data (JpegDataIsWhole), which cv::imread accepts silently.
// `flags` as for cv::imdecode. Returns an empty Mat and sets *problem when the file is missing,
// unreadable, truncated, damaged or not an image.
cv::Mat DecodeImageFile(const std::filesystem::path& path, int flags, std::string* problem);

// Thread-safe: several threads may read (different or the same) cameras at once. A video camera
// decodes one frame at a time (its own lock); image folders decode in parallel.
//
// Errors throw std::invalid_argument naming the file, the camera and the frame: an unreadable or
// truncated image, a frame/plate/mask whose size differs from the calibration, a video that ends
// before the capture's frame count, a frame index out of range.
class FrameReader {
 public:
  explicit FrameReader(const Capture& capture, FrameReaderOptions options = {});
  ~FrameReader();
  FrameReader(const FrameReader&) = delete;
  FrameReader& operator=(const FrameReader&) = delete;

  const Capture& capture() const { return capture_; }
  int camera_count() const { return static_cast<int>(capture_.cameras.size()); }
  int frame_count() const { return capture_.frame_count; }

  // Colour frame, CV_8UC3 BGR, height x width of the camera. The returned Mat shares the cached
  // pixels: treat it as read-only (clone before modifying).
  cv::Mat Frame(int camera, int frame);
  // Clean plate, CV_8UC3 BGR; empty Mat when the camera has no backgrounds/<name> image.
  cv::Mat Background(int camera);
  bool HasBackground(int camera) const;
  // Mask from masks/<name>/, CV_8U with 255 = subject (any non-zero stored value, in any colour
  // channel, read at the file's bit depth: 16-bit masks of 0/1 too), 0 elsewhere; empty Mat when
  // the camera has no masks.
  cv::Mat Mask(int camera, int frame);
  bool HasMasks(int camera) const;

  // Bytes of decoded pixels currently cached (<= options.cache_bytes, except that one image
  // larger than the limit is handed out uncached).
  size_t cached_bytes() const;
  // How many video seeks were made (random access; for a video that cannot seek, restarts from
  // its first frame), for tests and tuning.
  long long video_seeks() const;

 private:
  enum class Kind : int { kFrame = 0, kBackground = 1, kMask = 2 };
  struct Key {
    int kind, camera, frame;
    bool operator==(const Key& other) const {
      return kind == other.kind && camera == other.camera && frame == other.frame;
    }
  };
  struct KeyHash {
    size_t operator()(const Key& k) const {
      return (static_cast<size_t>(k.kind) * 1000003u + static_cast<size_t>(k.camera)) *
                 2000003u +
             static_cast<size_t>(k.frame);
    }
  };
  struct Entry {
    cv::Mat image;
    std::list<Key>::iterator position;  // in lru_, most recent first
  };
  struct VideoState;  // one open decoder per video camera

  void CheckIndex(int camera, int frame, const char* what) const;
  bool Lookup(const Key& key, cv::Mat* image);
  void Insert(const Key& key, const cv::Mat& image);
  cv::Mat ReadImage(const std::filesystem::path& path, int camera, int frame, const char* what,
                    bool as_mask);
  cv::Mat ReadVideoFrame(int camera, int frame);

  const Capture& capture_;
  FrameReaderOptions options_;

  mutable std::mutex cache_mutex_;
  std::list<Key> lru_;
  std::unordered_map<Key, Entry, KeyHash> cache_;
  size_t cached_bytes_ = 0;

  std::vector<std::unique_ptr<VideoState>> videos_;  // per camera; null for image folders
};

}  // namespace meshcap

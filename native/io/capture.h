// The capture folder (SPEC.md section 1): calibration, per-camera frames or videos, optional
// clean plates, masks, scan and ground truth. Opening a capture lists and validates its files;
// pixels are decoded later, on demand.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "io/calibration.h"

namespace meshcap {

enum class FrameSourceKind { kImageFolder, kVideo };

struct CameraSource {
  std::string name;
  FrameSourceKind kind = FrameSourceKind::kImageFolder;
  std::vector<std::filesystem::path> frames;  // kImageFolder: frame files sorted by file name
  std::filesystem::path video;                // kVideo: the video file
  std::optional<std::filesystem::path> background;  // backgrounds/<name>.png|.jpg
  std::vector<std::filesystem::path> masks;         // masks/<name>/*, sorted; empty when none
  int frame_count = 0;  // as found on disk, before trimming
  // kVideo: every frame's timestamp is its index over the frame rate. OpenCV seeks by turning a
  // frame number into a time, so only then does a seek land on the frame asked for; otherwise
  // (variable frame rate) FrameReader decodes forward, from the start for a backward jump.
  // Checked while counting the frames (CaptureOptions::count_video_frames); assumed otherwise.
  bool video_seekable = true;
};

struct CaptureOptions {
  // Cameras with different frame counts: false rejects the capture, true trims every camera to
  // the shortest and adds a warning.
  bool trim = false;
  // Decode the first frame (and plate, first mask) of every camera to check its size against
  // the calibration.
  bool check_frame_sizes = true;
  // Count a video's frames by decoding it (grab only, no colour conversion) instead of trusting
  // CAP_PROP_FRAME_COUNT, which comes from container metadata and is often off by a few frames
  // (or 0 for some streams). Costs one pass over each video when the capture is opened.
  bool count_video_frames = true;
};

struct Capture {
  std::filesystem::path root;
  Calibration calibration;
  std::vector<CameraSource> cameras;  // in calibration order
  int frame_count = 0;                // common to all cameras (after trimming)
  std::optional<std::filesystem::path> scan;  // scan.obj or scan.ply
  bool has_ground_truth = false;
  std::vector<std::string> warnings;

  // Index of a camera by name; throws std::invalid_argument when there is none.
  int CameraIndex(const std::string& name) const;
};

// Opens and validates a capture folder. Throws std::invalid_argument naming the file, camera and
// frame for: no calibration.json, a calibrated camera without frames, frames without
// calibration, an empty camera, cameras with different frame counts (unless trimming), a frame,
// plate or mask of the wrong size, masks whose count differs from the frames'.
Capture OpenCapture(const std::filesystem::path& root, const CaptureOptions& options = {});

// File extensions accepted for frames and videos (lower case, with the dot).
bool IsImageFile(const std::filesystem::path& path);
bool IsVideoFile(const std::filesystem::path& path);

}  // namespace meshcap

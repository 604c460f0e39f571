// Benchmark inputs of a chosen size made from an existing capture (no rendering): frames
// resized, the sequence extended by ping-pong (0 .. n-1 .. 1 0 1 ..), a subset of the cameras.
// The calibration is scaled with the frames; plates and the scan are carried over; ground truth
// is not (its frames would not match).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace meshcap::bench {

struct ScaledCaptureOptions {
  int size = 0;              // output width in pixels (height in proportion); 0 keeps the size
  int frames = 0;            // output frame count; 0 keeps the source's, more ping-pongs
  std::vector<int> cameras;  // source camera indices in output order; empty = all
  int jpeg_quality = 95;     // frames are written as JPEG
  bool copy_scan = true;     // scan.obj / scan.ply (+ .mtl and textures beside it)
};

// Source frame shown at output frame `i` when a sequence of `n` frames is extended by ping-pong.
int PingPongFrame(int i, int n);

// Writes the capture into `out` (replaced if it exists). Throws std::invalid_argument naming
// the folder for an unreadable source or options that do not fit it (a camera index out of
// range, fewer than two cameras).
void WriteScaledCapture(const std::filesystem::path& source, const std::filesystem::path& out,
                        const ScaledCaptureOptions& options);

// "0,2,4,6" -> {0, 2, 4, 6}; throws std::invalid_argument for anything else.
std::vector<int> ParseIndexList(const std::string& text);

}  // namespace meshcap::bench

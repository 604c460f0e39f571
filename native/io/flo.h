// Middlebury .flo optical flow files (Baker et al., IJCV 2011; data/middlebury/README.md).
//
// Layout: float32 magic 202021.25, int32 width, int32 height, then width*height float32 (u, v)
// pairs, row-major, little-endian. A component above 1e9 in magnitude marks an unknown pixel.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>

namespace meshcap {

// Value written for unknown flow (any component above kFloUnknownThreshold means unknown).
constexpr float kFloUnknownValue = 1e10f;
constexpr float kFloUnknownThreshold = 1e9f;

// Reads a .flo file into a height x width CV_32FC2 matrix (u right, v down, pixels). Unknown
// pixels (|u| or |v| > 1e9) come back as NaN in both components. Throws std::invalid_argument
// naming the file when it cannot be opened, has a wrong magic, an implausible size or is truncated.
cv::Mat ReadFlo(const std::filesystem::path& path);

// Writes a CV_32FC2 flow as .flo; non-finite components (NaN, inf) are written as unknown
// (kFloUnknownValue). Throws std::invalid_argument naming the file for an empty or non-CV_32FC2
// matrix, or when the file cannot be written.
void WriteFlo(const std::filesystem::path& path, const cv::Mat& flow);

}  // namespace meshcap

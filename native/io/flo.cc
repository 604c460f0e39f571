#include "io/flo.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <vector>

#include "util/error.h"
#include "util/output_files.h"

namespace meshcap {

namespace {

constexpr float kFloMagic = 202021.25f;
// Guards against reading garbage as a size: larger than any camera we handle.
constexpr int32_t kMaxFloSide = 1 << 16;

}  // namespace

cv::Mat ReadFlo(const std::filesystem::path& path) {
  const std::string where = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInvalid(where, ": cannot open .flo file");
  float magic = 0;
  int32_t width = 0, height = 0;
  in.read(reinterpret_cast<char*>(&magic), 4);
  in.read(reinterpret_cast<char*>(&width), 4);
  in.read(reinterpret_cast<char*>(&height), 4);
  if (!in) ThrowInvalid(where, ": truncated .flo header");
  if (magic != kFloMagic) ThrowInvalid(where, ": not a .flo file (magic ", magic, ")");
  if (width <= 0 || height <= 0 || width > kMaxFloSide || height > kMaxFloSide) {
    ThrowInvalid(where, ": implausible .flo size ", width, "x", height);
  }
  cv::Mat flow(height, width, CV_32FC2);
  const std::streamsize row_bytes = static_cast<std::streamsize>(width) * 2 * sizeof(float);
  for (int y = 0; y < height; ++y) {
    in.read(reinterpret_cast<char*>(flow.ptr<float>(y)), row_bytes);
    if (in.gcount() != row_bytes) {
      ThrowInvalid(where, ": truncated .flo data (", y, " of ", height, " rows)");
    }
  }
  constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
  for (int y = 0; y < height; ++y) {
    float* row = flow.ptr<float>(y);
    for (int x = 0; x < width; ++x) {
      if (!(std::fabs(row[2 * x]) <= kFloUnknownThreshold) ||
          !(std::fabs(row[2 * x + 1]) <= kFloUnknownThreshold)) {
        row[2 * x] = row[2 * x + 1] = kNan;
      }
    }
  }
  return flow;
}

void WriteFlo(const std::filesystem::path& path, const cv::Mat& flow) {
  const std::string where = path.string();
  if (flow.empty()) ThrowInvalid(where, ": cannot write an empty flow");
  if (flow.type() != CV_32FC2) ThrowInvalid(where, ": flow must be CV_32FC2");
  AtomicFile file(path);
  std::ofstream& out = file.stream();
  const int32_t width = flow.cols, height = flow.rows;
  out.write(reinterpret_cast<const char*>(&kFloMagic), 4);
  out.write(reinterpret_cast<const char*>(&width), 4);
  out.write(reinterpret_cast<const char*>(&height), 4);
  std::vector<float> row(2 * static_cast<size_t>(width));
  for (int y = 0; y < height; ++y) {
    std::memcpy(row.data(), flow.ptr<float>(y), row.size() * sizeof(float));
    for (float& value : row) {
      if (!std::isfinite(value)) value = kFloUnknownValue;
    }
    out.write(reinterpret_cast<const char*>(row.data()),
              static_cast<std::streamsize>(row.size() * sizeof(float)));
  }
  file.Commit();
}

}  // namespace meshcap

// PC2 point caches (SPEC.md section 3, anim.pc2): the format of Blender's Mesh Cache modifier.
// Little endian: "POINTCACHE2\0", int32 version = 1, int32 points, float32 start frame,
// float32 sample rate (frames between samples), int32 samples; then samples x points x 3 float32.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <fstream>
#include <vector>

namespace meshcap {

using PointsF = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;  // #V x 3

// Writes samples one at a time, so a long sequence never has to be held in memory. The header's
// sample count is patched by Close() (or the destructor).
class Pc2Writer {
 public:
  Pc2Writer(const std::filesystem::path& path, int points, float start_frame,
            float sample_rate = 1.0f);
  ~Pc2Writer();
  void Append(const PointsF& points);
  void Close();
  int samples() const { return samples_; }

 private:
  std::filesystem::path path_;
  std::ofstream out_;
  int points_ = 0;
  int samples_ = 0;
};

struct Pc2 {
  float start_frame = 0;
  float sample_rate = 1;
  std::vector<PointsF> samples;
};

Pc2 ReadPc2(const std::filesystem::path& path);

}  // namespace meshcap

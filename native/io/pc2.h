// PC2 point caches (SPEC.md section 3, anim.pc2): the format of Blender's Mesh Cache modifier.
// Little endian: "POINTCACHE2\0", int32 version = 1, int32 points, float32 start frame,
// float32 sample rate (frames between samples), int32 samples; then samples x points x 3 float32.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <fstream>
#include <vector>

#include "util/output_files.h"

namespace meshcap {

using PointsF = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;  // #V x 3

// Writes samples one at a time, so a long sequence never has to be held in memory. The samples
// go to a temporary file (util/output_files.h); Close() patches the header's sample count and
// renames it to `path`, checking every write. The destructor closes it too, unless it runs
// because of an exception (a failed or cancelled run): then the temporary is removed and a
// previous file at `path` stays as it was.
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
  AtomicFile file_;
  int points_ = 0;
  int samples_ = 0;
  bool closed_ = false;
  int exceptions_ = 0;  // std::uncaught_exceptions() at construction
};

struct Pc2 {
  float start_frame = 0;
  float sample_rate = 1;
  std::vector<PointsF> samples;
};

Pc2 ReadPc2(const std::filesystem::path& path);

}  // namespace meshcap

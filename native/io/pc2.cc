#include "io/pc2.h"

#include <cstdint>
#include <cstring>
#include <exception>

#include "util/error.h"

namespace meshcap {

namespace {
constexpr char kMagic[12] = {'P', 'O', 'I', 'N', 'T', 'C', 'A', 'C', 'H', 'E', '2', '\0'};
constexpr std::streamoff kSampleCountOffset = 12 + 4 + 4 + 4 + 4;

template <typename T>
void Put(std::ofstream& out, T value) {
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}
}  // namespace

Pc2Writer::Pc2Writer(const std::filesystem::path& path, int points, float start_frame,
                     float sample_rate)
    : path_(path), file_(path), points_(points), exceptions_(std::uncaught_exceptions()) {
  std::ofstream& out = file_.stream();
  out.write(kMagic, sizeof(kMagic));
  Put<int32_t>(out, 1);
  Put<int32_t>(out, points);
  Put<float>(out, start_frame);
  Put<float>(out, sample_rate);
  Put<int32_t>(out, 0);
}

Pc2Writer::~Pc2Writer() {
  if (closed_) return;
  if (std::uncaught_exceptions() > exceptions_) return;  // file_ removes the temporary
  try {
    Close();
  } catch (...) {  // destructors must not throw; Close() reports errors when called directly
  }
}

void Pc2Writer::Append(const PointsF& points) {
  if (closed_) throw Error(path_.string() + ": point cache already closed");
  if (points.rows() != points_)
    ThrowInvalid(path_.string(), ": sample has ", points.rows(), " points, the cache ", points_);
  file_.stream().write(reinterpret_cast<const char*>(points.data()), sizeof(float) * 3 * points_);
  ++samples_;
}

void Pc2Writer::Close() {
  if (closed_) return;
  closed_ = true;
  std::ofstream& out = file_.stream();
  out.seekp(kSampleCountOffset);
  Put<int32_t>(out, samples_);
  file_.Commit();  // throws std::invalid_argument naming the file; the temporary is gone
}

Pc2 ReadPc2(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInvalid(path.string(), ": cannot open");
  char magic[12];
  int32_t version = 0, points = 0, samples = 0;
  Pc2 pc2;
  in.read(magic, 12);
  in.read(reinterpret_cast<char*>(&version), 4);
  in.read(reinterpret_cast<char*>(&points), 4);
  in.read(reinterpret_cast<char*>(&pc2.start_frame), 4);
  in.read(reinterpret_cast<char*>(&pc2.sample_rate), 4);
  in.read(reinterpret_cast<char*>(&samples), 4);
  if (!in || std::memcmp(magic, kMagic, 12) != 0 || version != 1 || points < 0 || samples < 0)
    ThrowInvalid(path.string(), ": not a PC2 point cache");
  pc2.samples.resize(samples, PointsF(points, 3));
  for (PointsF& sample : pc2.samples) {
    in.read(reinterpret_cast<char*>(sample.data()), sizeof(float) * 3 * points);
    if (!in) ThrowInvalid(path.string(), ": truncated (", samples, " samples expected)");
  }
  return pc2;
}

}  // namespace meshcap

// NumPy .npy / .npz files (tracks.npz and ground_truth/vertices.npy in SPEC.md).
// Only little-endian, C-order arrays of bool, int32, float32 and float64.
#pragma once

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace meshcap {

struct NpyArray {
  std::string dtype;           // NumPy descr: "<f4", "<f8", "<i4", "|b1"
  std::vector<size_t> shape;   // C order
  std::vector<uint8_t> bytes;  // raw little-endian data
  std::string source;          // where it was read from (file, archive member), for errors

  size_t size() const;  // number of elements
  // Copies the data as float (from <f4 or <f8); throws std::invalid_argument for other types.
  std::vector<float> ToFloat() const;

  static NpyArray Float32(std::vector<size_t> shape, const float* data);
  static NpyArray Int32(std::vector<size_t> shape, const int32_t* data);
  static NpyArray Bool(std::vector<size_t> shape, const bool* data);
};

NpyArray ReadNpy(const std::filesystem::path& path);
// The shape from the header alone (the data is not read).
std::vector<size_t> ReadNpyShape(const std::filesystem::path& path);
void WriteNpy(const std::filesystem::path& path, const NpyArray& array);
// An uncompressed .npz (a zip of .npy members); names without the ".npy".
void WriteNpz(const std::filesystem::path& path,
              const std::vector<std::pair<std::string, NpyArray>>& arrays);
// Reads every member of an uncompressed .npz (as written by WriteNpz or numpy.savez).
std::vector<std::pair<std::string, NpyArray>> ReadNpz(const std::filesystem::path& path);
// The array called `name` of an archive read from `file`; throws std::invalid_argument naming
// the file when it is missing.
const NpyArray& NpzMember(const std::vector<std::pair<std::string, NpyArray>>& arrays,
                          const std::string& name, const std::filesystem::path& file);

}  // namespace meshcap

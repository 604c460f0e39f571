// Helpers shared by the GoogleTest suites: paths to the source tree and scratch folders.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace meshcap::testing {

inline std::filesystem::path SourceDir() { return MESHCAP_SOURCE_DIR; }
// The committed sample capture (blend_samples/README.md).
inline std::filesystem::path SampleCapture() {
  return SourceDir() / "blend_samples" / "cesium_walk";
}

// A fresh, empty folder for one test (removed and re-created on every call).
inline std::filesystem::path ScratchDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("meshcap_test_" + std::to_string(getpid()) + "_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// The message of the std::invalid_argument that f() throws, or "(no error)".
template <typename F>
std::string InvalidArgumentMessage(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

inline void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

}  // namespace meshcap::testing

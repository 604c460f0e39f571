#include "eval/run_folder.h"

#include <fstream>

#include "util/error.h"

namespace meshcap {

namespace fs = std::filesystem;

void CheckRunFolder(const fs::path& out_dir) {
  if (!fs::is_directory(out_dir))
    ThrowInvalid(out_dir.string(), ": not the output folder of `meshcap run` (",
                 fs::exists(out_dir) ? "not a folder" : "missing", ")");
  for (const char* name : {"run.json", "anim.pc2", "tracks.npz"})
    if (fs::exists(out_dir / name)) return;
  ThrowInvalid(out_dir.string(), ": not the output folder of `meshcap run` (it has no run.json, "
               "anim.pc2 or tracks.npz)");
}

nlohmann::json ReadRunJsonFile(const fs::path& path) {
  std::ifstream in(path);
  if (!in) ThrowInvalid(path.string(), ": missing (is this the output folder of `meshcap run`?)");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    ThrowInvalid(path.string(), ": not valid JSON: ", e.what());
  }
}

}  // namespace meshcap

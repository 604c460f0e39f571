// Reading a run's output folder (SPEC section 3: tracks.npz, anim.pc2, metrics.json, run.json),
// shared by `meshcap eval` and `meshcap report`, so both name the folder or file that is wrong.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>

namespace meshcap {

// Throws std::invalid_argument naming `out_dir` when it is not the output folder of `meshcap
// run`: not a folder, or none of run.json, anim.pc2 and tracks.npz in it.
void CheckRunFolder(const std::filesystem::path& out_dir);

// One JSON file of a run folder (run.json, metrics.json). Throws std::invalid_argument naming
// the file when it is missing or is not valid JSON.
nlohmann::json ReadRunJsonFile(const std::filesystem::path& path);

}  // namespace meshcap

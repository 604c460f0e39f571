#include "cli/common.h"

#include <chrono>
#include <iomanip>
#include <iostream>
#include <memory>

#include "util/error.h"

namespace meshcap::cli {

void ParseFrameRange(const std::string& text, TrackRunOptions* run) {
  if (text.empty()) return;
  const size_t colon = text.find(':');
  try {
    if (colon == std::string::npos) throw std::invalid_argument("no colon");
    const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
    run->frame_begin = a.empty() ? 0 : std::stoi(a);
    run->frame_end = b.empty() ? -1 : std::stoi(b);
  } catch (const std::exception&) {
    ThrowInvalid("--frames '", text, "': expected a:b (frames a .. b-1; either may be empty)");
  }
}

void ApplyFlowSetting(FlowOptions* options, const std::string& assignment, const char* flag) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos) ThrowInvalid(flag, " '", assignment, "': expected NAME=VALUE");
  const std::string name = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  double value = 0;
  try {
    size_t used = 0;
    value = std::stod(text, &used);
    if (used != text.size()) throw std::invalid_argument("trailing characters");
  } catch (const std::exception&) {
    ThrowInvalid(flag, " ", name, ": '", text, "' is not a number");
  }
  SetFlowOption(options, name, value);
}

ProgressCallback StderrProgress() {
  struct State {
    std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
    std::string stage;
    int percent = -1;
  };
  auto state = std::make_shared<State>();
  return [state](const Progress& p) {
    const int percent = static_cast<int>(p.fraction * 100);
    if (p.stage == state->stage && percent == state->percent) return true;
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - state->start).count();
    if (p.stage != state->stage && !state->stage.empty()) std::cerr << "\n";
    std::cerr << "\r" << std::left << std::setw(16) << p.stage << std::right << std::setw(4)
              << percent << "%";
    if (!p.camera.empty()) std::cerr << "  " << p.camera;
    if (p.frame >= 0) std::cerr << "  frame " << p.frame;
    std::cerr << "  " << std::fixed << std::setprecision(1) << seconds << " s   " << std::flush;
    state->stage = p.stage;
    state->percent = percent;
    return true;
  };
}

}  // namespace meshcap::cli

#include "pipeline/run_options.h"

#include <cctype>
#include <stdexcept>
#include <type_traits>

#include "util/error.h"

namespace meshcap {

namespace {

bool IsNameChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

// The value as the flag takes it: enums by their names, 0/1 options as true/false.
template <typename T>
nlohmann::json Value(const T& value) {
  if constexpr (std::is_same_v<T, FlowBackend>) {
    return FlowBackendName(value);
  } else if constexpr (std::is_same_v<T, AlignMode>) {
    return AlignModeName(value);
  } else {
    return value;
  }
}

}  // namespace

nlohmann::json RunOptionsJson(const PipelineOptions& options) {
  nlohmann::json out = nlohmann::json::object();
  auto record = [&](const char* name, const char*, const auto& value) { out[name] = Value(value); };
  VisitTrackOptions(options.track, record);
  VisitPipelineOptions(options, record);
  const TrackRunOptions& run = options.run;
  out["frames"] = std::to_string(run.frame_begin) + ":" +
                  (run.frame_end < 0 ? std::string() : std::to_string(run.frame_end));
  nlohmann::json flow = nlohmann::json::object();
  for (const auto& [name, value] : FlowOptionValues(options.track.flow)) flow[name] = value;
  out["flow-set"] = flow;
  out["cache"] = run.cache_dir.string();
  out["no-report"] = !options.report;
  out["seed"] = options.selection.seed;
  out["flow-margin"] = options.track.flow_margin_px;
  return out;
}

std::string NameFieldIn(const std::string& message, const FieldNames& names) {
  for (size_t at = 0; at < message.size();) {
    for (const auto& [field, name] : names) {
      if (message.compare(at, field.size(), field) != 0) continue;
      const size_t end = at + field.size();
      const bool family = field.back() == '.';
      // "TrackOptions.tr_sil" is no match at the start of "TrackOptions.tr_sil_fraction".
      if (!family && end < message.size() && IsNameChar(message[end])) continue;
      return name + (family ? " " : "") + message.substr(end);
    }
    const size_t next = message.find(": ", at);
    if (next == std::string::npos) break;
    at = next + 2;
  }
  return message;
}

int ParseWholeInt(const std::string& text) {
  size_t used = 0;
  const int value = std::stoi(text, &used);  // throws on no digits and on overflow
  if (used != text.size()) throw std::invalid_argument("trailing characters");
  return value;
}

void ParseFrameRange(const std::string& text, TrackRunOptions* run) {
  if (text.empty()) return;
  const size_t colon = text.find(':');
  int begin = 0, end = -1;
  try {
    if (colon == std::string::npos) throw std::invalid_argument("no colon");
    const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
    begin = a.empty() ? 0 : ParseWholeInt(a);
    end = b.empty() ? -1 : ParseWholeInt(b);
  } catch (const std::exception&) {
    ThrowInvalid("--frames '", text, "': expected a:b (frames a .. b-1; either may be empty)");
  }
  // -1 is "to the end": "0:-1" must not read as "0:".
  if (begin < 0 || (colon + 1 < text.size() && end < 0))
    ThrowInvalid("--frames '", text, "': frames are numbered from 0 (no negative frame)");
  run->frame_begin = begin;
  run->frame_end = end;
}

}  // namespace meshcap

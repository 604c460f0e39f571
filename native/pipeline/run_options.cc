#include "pipeline/run_options.h"

#include <type_traits>

namespace meshcap {

namespace {

// The value as the flag takes it: enums by their names, 0/1 options as true/false.
template <typename T>
nlohmann::json Value(const T& value) {
  if constexpr (std::is_same_v<T, FlowBackend>) {
    return FlowBackendName(value);
  } else if constexpr (std::is_same_v<T, AlignMode>) {
    return value == AlignMode::kAuto ? "auto" : value == AlignMode::kPca ? "pca" : "none";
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

}  // namespace meshcap

// Helpers shared by the subcommands: frame ranges and progress on stderr.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "flow/flow.h"
#include "pipeline/run_options.h"
#include "track/tracker.h"
#include "util/progress.h"

namespace meshcap {
struct PipelineOptions;
}

namespace meshcap::cli {

// ParseWholeInt and ParseFrameRange (--frames): pipeline/run_options.h.
// --frames (text for ParseFrameRange) and --trim, as `meshcap run` and `meshcap track` take them.
void AddFrameOptions(CLI::App* command, std::string& frames, TrackRunOptions& run);

// "NAME=VALUE": sets a numeric FlowOptions field by its C++ name (flow.h); `flag` names the
// option in the error message.
void ApplyFlowSetting(FlowOptions* options, const std::string& assignment, const char* flag);

// --recover-depth / --recover-band: the multi-view recovery of the silhouettes
// (silhouette/multiview.h).
void AddRecoveryOptions(CLI::App* command, SilhouetteOptions& o);

// The tracking options `meshcap run` and `meshcap track` share (the paper's thresholds, the
// features, the matching, the flow and its validity, the patch alignments, the trajectories'
// filters and threads), bound to `options`; the flow
// backend's name and the --flow-set assignments go to `flow`, which ApplyFlowArguments turns
// into options.flow after parsing.
struct FlowArguments {
  std::string backend = "fast";
  std::vector<std::string> sets;
};
void AddTrackingOptions(CLI::App* command, TrackOptions& options, FlowArguments& flow);
void ApplyFlowArguments(const FlowArguments& flow, TrackOptions* options);
// After `meshcap run`'s own flags are added: their fields and 0/1 checks (run_options.h).
void AddPipelineOptionsTable(CLI::App* command, PipelineOptions& options);

// Check() messages name a field ("TrackOptions.t_conf must be >= 0 (1/m)"; run_options.h);
// when `command` runs, FlagMessage names the flag instead ("--t-conf must be >= 0 (1/m)"). A
// `field` ending in "." names a family ("FlowOptions."): the flag is then followed by the rest
// of the field's name ("--set alpha must be > 0").
void NameField(CLI::App* command, const std::string& field, const std::string& flag);
// add_option(flags, value, help) whose Check() field is `field` (NameField with the option's
// long name): each flag's name is written once.
template <typename T>
CLI::Option* AddFieldOption(CLI::App* command, const std::string& flags, T& value,
                            const std::string& field, const std::string& help) {
  CLI::Option* option = command->add_option(flags, value, help);
  NameField(command, field, "--" + option->get_lnames().front());
  return option;
}
// `message` with its first named field (and the "...: " prefixes before it) replaced by the
// flag of the subcommand `app` ran, as NameField registered; unchanged when it names none.
std::string FlagMessage(const CLI::App& app, const std::string& message);

// A callback that redraws one status line on stderr: stage, percent, camera, frame, seconds.
ProgressCallback StderrProgress();
// Ends the status line, if one is drawn, so that what follows on stderr (an error, a warning)
// starts a line of its own; the next report draws a new one. Thread-safe.
void EndProgressLine();
// `text` and a newline on stderr, on a line of its own: the status line is ended under the
// same lock, so a report from another thread cannot land between the two. Every message
// printed while a status line may be drawn goes through it. Not for a signal handler.
void PrintLine(std::string_view text);
// PrintLine(prefix + line) for each of `lines` ("warning: ", capture.warnings).
void PrintLines(std::string_view prefix, const std::vector<std::string>& lines);

// `image` as a PNG at `path`, whole or not at all (util/output_files.h): a full disk is an
// error naming the file, never a truncated mask.
void WritePng(const std::filesystem::path& path, const cv::Mat& image);

}  // namespace meshcap::cli

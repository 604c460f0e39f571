#include "cli/common.h"

#include <chrono>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <type_traits>

#include "cli/interrupt.h"
#include "pipeline/run_options.h"
#include "util/error.h"
#include "util/output_files.h"

namespace meshcap::cli {

namespace {

std::map<const CLI::App*, FieldNames>& FieldFlags() {
  static std::map<const CLI::App*, FieldNames> flags;
  return flags;
}

// The rows of run_options.h that are options of `command`: their fields name the flags, and
// the 0/1 ones (bool, given a value) take nothing else (CLI11 read "2" as true).
template <typename Options, typename Visitor>
void BindTable(CLI::App* command, Options& options, Visitor visitor) {
  visitor(options, [&](const char* name, const char* field, auto& value) {
    const std::string flag = std::string("--") + name;
    CLI::Option* option = command->get_option_no_throw(flag);
    if (!option) return;
    if (field) NameField(command, field, flag);
    if constexpr (std::is_same_v<std::remove_reference_t<decltype(value)>, bool>) {
      if (option->get_expected_min() > 0) option->check(CLI::IsMember({"0", "1"}));
    }
  });
}

}  // namespace

void NameField(CLI::App* command, const std::string& field, const std::string& flag) {
  FieldFlags()[command].emplace_back(field, flag);
}

std::string FlagMessage(const CLI::App& app, const std::string& message) {
  const CLI::App* command = &app;
  while (!command->get_subcommands().empty()) command = command->get_subcommands().front();
  const auto found = FieldFlags().find(command);
  if (found == FieldFlags().end()) return message;
  return NameFieldIn(message, found->second);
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
  try {
    SetFlowOption(options, name, value);
  } catch (const std::invalid_argument& e) {
    ThrowInvalid(flag, " ", assignment, ": ", e.what());
  }
}

void AddRecoveryOptions(CLI::App* command, SilhouetteOptions& o) {
  AddFieldOption(command, "--recover-depth", o.multiview_depth,
                 "SilhouetteOptions.multiview_depth",
                 "Beyond the paper: add a pixel missed by colour when its ray runs this far "
                 "inside the other cameras' visual hull, near the floor [m] (0 = off)")
      ->capture_default_str();
  AddFieldOption(command, "--recover-band", o.multiview_band, "SilhouetteOptions.multiview_band",
                 "Fraction of the subject's height, from the floor, where pixels are recovered")
      ->capture_default_str();
}

void AddFrameOptions(CLI::App* command, std::string& frames, TrackRunOptions& run) {
  command->add_option("--frames", frames,
                      "Frames a:b to process (a .. b-1, either side may be empty), default all");
  command->add_flag("--trim", run.trim,
                    "Cut cameras with different frame counts to the shortest (with a warning) "
                    "instead of rejecting the capture");
}

void AddTrackingOptions(CLI::App* command, TrackOptions& o, FlowArguments& flow) {
  AddRecoveryOptions(command, o.silhouettes);
  command->add_option("--flow", flow.backend, "Flow backend: brox (the paper's) or fast (DIS)")
      ->capture_default_str();
  command->add_option("--t-match", o.matching.ratio,
                      "T_MATCH: SIFT distance-ratio threshold (lower = stricter)")
      ->capture_default_str();
  command->add_option("--t-conf", o.t_conf, "T_CONF: minimum confidence 1/ray distance [1/m]")
      ->capture_default_str();
  command->add_option("--t-sil", o.tr_sil_fraction,
                      "TR_SIL as a fraction of frames x cameras (silhouette consistency)")
      ->capture_default_str();
  command->add_option("--guided", o.matching.guided,
                      "Epipolar-guided matching: 1 on, 0 off (the paper's: whole image, then "
                      "the epipolar test)")
      ->capture_default_str();
  command->add_option("--visibility-slack", o.visibility_slack_m,
                      "Drop correspondences with the visual hull in front of them beyond this "
                      "[m] (0 = off)")
      ->capture_default_str();
  command->add_option("--corners", o.features.corners,
                      "Extra corner keypoints (upright SIFT descriptors) per camera and frame "
                      "(0 = none)")
      ->capture_default_str();
  command->add_option("--fb-error", o.flow_validity.max_fb_error,
                      "Flow validity: largest forward-backward error [px]")
      ->capture_default_str();
  AddFieldOption(command, "--flow-set", flow.sets, "FlowOptions.",
                 "FlowOptions field NAME=VALUE, as meshcap flow --set (e.g. fast_brox_warps=1)");
  command->add_option("--flow-subject", o.flow_subject_only,
                      "Beyond the paper: flow between the subject's pixels alone (background "
                      "set to grey): 1 on, 0 off (the paper's, the whole image)")
      ->capture_default_str();
  command->add_option("--patch-refine", o.patch_refine,
                      "Beyond the paper: align each flow step of a track with a small window: "
                      "1 on, 0 off (the flow alone)")
      ->capture_default_str();
  command->add_option("--patch-anchor", o.patch_anchor,
                      "Beyond the paper: align each tracked pixel with its first frame's window: "
                      "1 on, 0 off")
      ->capture_default_str();
  command->add_option("--cross-view", o.cross_view_refine,
                      "Beyond the paper: move the second camera's pixel along its epipolar line "
                      "to the first camera's window before triangulating: 1 on, 0 off")
      ->capture_default_str();
  command->add_option("--median-conf", o.min_median_confidence,
                      "Drop trajectories whose median confidence is below this [1/m]")
      ->capture_default_str();
  command->add_option("--tr-sil", o.tr_sil,
                      "TR_SIL as an absolute count (overrides --t-sil when >= 0)")
      ->capture_default_str();
  command->add_option("--sil-consistency", o.min_silhouette_consistency,
                      "Fraction of a trajectory's projections that must fall in silhouettes")
      ->capture_default_str();
  command->add_option("--epipolar-px", o.matching.max_epipolar_px,
                      "Largest epipolar distance of a match [px]")
      ->capture_default_str();
  command->add_option("--max-features", o.features.max_features,
                      "SIFT keypoints per camera and frame (0 = all)")
      ->capture_default_str();
  command->add_option("--corner-quality", o.features.corner_quality,
                      "Corner response relative to the strongest")
      ->capture_default_str();
  command->add_option("--corner-size", o.features.corner_size_px,
                      "Descriptor size of a corner keypoint [px]")
      ->capture_default_str();
  command->add_option("--contrast", o.features.contrast_threshold, "SIFT contrast threshold")
      ->capture_default_str();
  command->add_option("--warp-error", o.flow_validity.max_warp_error,
                      "Flow validity: largest warp error [grey levels]")
      ->capture_default_str();
  command->add_option("--merge-distance", o.merge_distance_m,
                      "Merge trajectories closer than this [m] (0 = keep apart)")
      ->capture_default_str();
  command->add_flag("--multi-view", o.multi_view,
                    "Triangulate merged trajectories from all cameras that see them");
  command->add_option("--threads", o.threads, "Worker threads across cameras (0 = OpenCV's)")
      ->capture_default_str();
  BindTable(command, o, [](auto& options, auto&& visit) { VisitTrackOptions(options, visit); });
}

void AddPipelineOptionsTable(CLI::App* command, PipelineOptions& o) {
  BindTable(command, o, [](auto& options, auto&& visit) { VisitPipelineOptions(options, visit); });
}

void ApplyFlowArguments(const FlowArguments& flow, TrackOptions* options) {
  options->flow.backend = ParseFlowBackend(flow.backend);
  for (const std::string& s : flow.sets) ApplyFlowSetting(&options->flow, s, "--flow-set");
}

namespace {

std::mutex line_mutex;   // the status line is drawn and ended from different threads
bool line_open = false;  // a status line without its newline is on stderr

}  // namespace

void EndProgressLine() {
  const std::lock_guard<std::mutex> lock(line_mutex);
  if (line_open) std::cerr << "\n" << std::flush;
  line_open = false;
}

void PrintLine(std::string_view text) {
  // One lock for ending the line and the text: a worker cannot redraw in between.
  const std::lock_guard<std::mutex> lock(line_mutex);
  if (line_open) std::cerr << "\n";
  line_open = false;
  std::cerr << text << "\n" << std::flush;
}

void PrintLines(std::string_view prefix, const std::vector<std::string>& lines) {
  for (const std::string& line : lines) PrintLine(std::string(prefix) + line);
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
    const std::lock_guard<std::mutex> lock(line_mutex);
    // Checked under the lock "cancelling" is printed with: nothing is drawn after it.
    if (InterruptReceived()) return true;
    if (p.stage != state->stage && line_open) std::cerr << "\n";
    std::cerr << "\r" << std::left << std::setw(16) << p.stage << std::right << std::setw(4)
              << percent << "%";
    if (!p.camera.empty()) std::cerr << "  " << p.camera;
    if (p.frame >= 0) std::cerr << "  frame " << p.frame;
    std::cerr << "  " << std::fixed << std::setprecision(1) << seconds << " s   " << std::flush;
    line_open = true;
    state->stage = p.stage;
    state->percent = percent;
    return true;
  };
}

void WritePng(const std::filesystem::path& path, const cv::Mat& image) {
  std::vector<uchar> png;
  if (!cv::imencode(".png", image, png)) ThrowInvalid(path.string(), ": cannot encode the image");
  WriteFileAtomically(path,
                      std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

}  // namespace meshcap::cli

// meshcap info CAPTURE: what a capture folder holds, or why it is not valid.
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "cli/common.h"
#include "io/capture.h"
#include "io/capture_check.h"

namespace meshcap::cli {

namespace {

struct InfoArgs {
  std::string capture;
  bool trim = false;
  bool json = false;
  bool check = false;
  bool quiet = false;
};

std::string SourceText(const CameraSource& source) {
  if (source.kind == FrameSourceKind::kVideo) return "video " + source.video.filename().string();
  return "frames (" + source.frames.front().extension().string().substr(1) + ")";
}

// --check: every image decoded; each problem on stderr, then bad input (status 2) if any.
std::vector<std::string> CheckImages(const Capture& capture, bool quiet_progress) {
  std::vector<std::string> problems =
      CheckCaptureImages(capture, quiet_progress ? ProgressCallback{} : StderrProgress());
  PrintLines("problem: ", problems);
  return problems;
}

void ThrowIfProblems(const Capture& capture, const std::vector<std::string>& problems) {
  if (problems.empty()) return;
  ThrowInvalid(capture.root.string(), ": ", problems.size(), " unusable image",
               problems.size() == 1 ? "" : "s", " (listed above); the first: ", problems.front());
}

void PrintInfo(const InfoArgs& args) {
  // With --check, frame 0, the plates and mask 0 are judged with the rest (OpenCapture would
  // stop at the first of them).
  const Capture capture =
      OpenCapture(args.capture, {.trim = args.trim, .check_frame_sizes = !args.check});
  const Calibration& calibration = capture.calibration;
  PrintLines("warning: ", capture.warnings);
  std::vector<std::string> problems;
  if (args.check) problems = CheckImages(capture, args.json || args.quiet);

  if (args.json) {
    nlohmann::json out;
    out["capture"] = capture.root.string();
    out["fps"] = calibration.fps;
    out["frames"] = capture.frame_count;
    out["scan"] = capture.scan ? capture.scan->string() : "";
    out["ground_truth"] = capture.has_ground_truth;
    for (size_t i = 0; i < capture.cameras.size(); ++i) {
      const CameraSource& source = capture.cameras[i];
      out["cameras"].push_back({{"name", source.name},
                                {"width", calibration.cameras[i].width},
                                {"height", calibration.cameras[i].height},
                                {"source", SourceText(source)},
                                {"frames", source.frame_count},
                                {"background", source.background.has_value()},
                                {"masks", !source.masks.empty()}});
    }
    if (args.check) out["problems"] = problems;
    std::cout << out.dump(2) << "\n";
    ThrowIfProblems(capture, problems);
    return;
  }

  std::cout << "capture:      " << capture.root.string() << "\n"
            << "cameras:      " << capture.cameras.size() << "\n"
            << "frames:       " << capture.frame_count << " at " << calibration.fps << " fps ("
            << std::fixed << std::setprecision(2) << capture.frame_count / calibration.fps
            << " s)\n"
            << "scan:         " << (capture.scan ? capture.scan->filename().string() : "none")
            << "\n"
            << "ground truth: " << (capture.has_ground_truth ? "yes" : "no") << "\n\n";
  std::cout << std::left << std::setw(12) << "camera" << std::setw(12) << "resolution"
            << std::setw(22) << "source" << std::setw(8) << "frames" << std::setw(12)
            << "background" << "masks\n";
  for (size_t i = 0; i < capture.cameras.size(); ++i) {
    const CameraSource& source = capture.cameras[i];
    const Camera& camera = calibration.cameras[i];
    std::cout << std::left << std::setw(12) << source.name << std::setw(12)
              << (std::to_string(camera.width) + "x" + std::to_string(camera.height))
              << std::setw(22) << SourceText(source) << std::setw(8) << source.frame_count
              << std::setw(12) << (source.background ? "plate" : "estimated")
              << (source.masks.empty() ? "no" : "yes") << "\n";
  }
  if (args.check && problems.empty())
    std::cout << "\nchecked:      every frame, plate and mask decodes at its camera's size\n";
  ThrowIfProblems(capture, problems);
}

}  // namespace

void AddInfoCommand(CLI::App& app) {
  auto args = std::make_shared<InfoArgs>();
  CLI::App* command = app.add_subcommand("info", "Print the cameras, resolution, frames and "
                                                 "files of a capture folder");
  command->add_option("capture", args->capture, "Capture folder (see SPEC: calibration.json, "
                                                "cameras/, ...)")
      ->required();
  command->add_flag("--trim", args->trim, "Trim cameras to the shortest instead of rejecting");
  command->add_flag("--json", args->json, "Print JSON instead of a table");
  command->add_flag("--check", args->check,
                    "Decode every frame, plate and mask (as a run would) and list each unusable "
                    "one; exit status 2 if any");
  command->add_flag("-q,--quiet", args->quiet, "No progress line (--check)");
  command->callback([args] { PrintInfo(*args); });
}

}  // namespace meshcap::cli

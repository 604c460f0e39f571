// meshcap info CAPTURE: what a capture folder holds, or why it is not valid.
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "io/capture.h"

namespace meshcap::cli {

namespace {

struct InfoArgs {
  std::string capture;
  bool trim = false;
  bool json = false;
};

std::string SourceText(const CameraSource& source) {
  if (source.kind == FrameSourceKind::kVideo) return "video " + source.video.filename().string();
  return "frames (" + source.frames.front().extension().string().substr(1) + ")";
}

void PrintInfo(const InfoArgs& args) {
  const Capture capture = OpenCapture(args.capture, {.trim = args.trim});
  const Calibration& calibration = capture.calibration;
  for (const std::string& warning : capture.warnings) std::cerr << "warning: " << warning << "\n";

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
    std::cout << out.dump(2) << "\n";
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
  command->callback([args] { PrintInfo(*args); });
}

}  // namespace meshcap::cli

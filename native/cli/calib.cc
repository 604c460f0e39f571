// meshcap calib convert IN OUT.json: Pose2Sim/Anipose .toml or EasyMocap intri.yml + extri.yml
// (or calibration.json) to calibration.json (SPEC section 2), written atomically.
#include <iostream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/interrupt.h"
#include "io/calibration_import.h"
#include "util/error.h"

namespace meshcap::cli {

namespace {

struct CalibArgs {
  std::string in;
  std::string out;
  std::string size;    // "WxH"
  std::string resize;  // "WxH"
  CalibrationImportOptions options;
};

// "WxH" of `flag` into *width, *height (left alone when empty).
void ParseSize(const std::string& text, const char* flag, int* width, int* height) {
  if (text.empty()) return;
  const size_t x = text.find('x');
  try {
    if (x == std::string::npos) throw std::invalid_argument("no x");
    *width = ParseWholeInt(text.substr(0, x));
    *height = ParseWholeInt(text.substr(x + 1));
    if (*width <= 0 || *height <= 0) throw std::invalid_argument("");
  } catch (const std::exception&) {
    ThrowInvalid(flag, " '", text, "': expected WxH, e.g. 1004x1004");
  }
}

void Convert(CalibArgs& args) {
  ParseSize(args.size, "--size", &args.options.width, &args.options.height);
  ParseSize(args.resize, "--resize", &args.options.resize_width, &args.options.resize_height);
  std::string error;
  if (!args.options.Check(&error)) ThrowInvalid(error);
  // From here Ctrl-C only asks to stop: OUT is never left half written, nor its temporary.
  const ProgressCallback interrupted = CancelOnInterrupt(nullptr);
  const Calibration calibration = ReadCalibrationAny(args.in, args.options);
  PrintLines("warning: ", calibration.warnings);
  PrepareFolderOf(args.out);
  if (!interrupted({.stage = "calib"})) throw Cancelled();
  WriteCalibrationJson(calibration, args.out);  // complete or not at all
  std::cout << "wrote " << args.out << ": " << calibration.cameras.size() << " cameras (";
  for (size_t i = 0; i < calibration.cameras.size(); ++i)
    std::cout << (i ? ", " : "") << calibration.cameras[i].name << " "
              << calibration.cameras[i].width << "x" << calibration.cameras[i].height;
  std::cout << ")\n";
}

}  // namespace

void AddCalibCommand(CLI::App& app) {
  CLI::App* calib = app.add_subcommand("calib", "Convert calibration files to calibration.json");
  calib->require_subcommand(1);
  auto args = std::make_shared<CalibArgs>();
  CLI::App* convert = calib->add_subcommand(
      "convert", "Pose2Sim/Anipose .toml, EasyMocap intri.yml + extri.yml (or their folder) to "
                 "meshcap's calibration.json");
  convert->add_option("in", args->in, "Calibration file or folder")->required();
  convert->add_option("out", args->out, "calibration.json to write")->required();
  AddFieldOption(convert, "--fps", args->options.fps, "CalibrationImportOptions.fps",
                 "Frames per second to record")
      ->capture_default_str();
  AddFieldOption(convert, "--scale", args->options.translation_scale,
                 "CalibrationImportOptions.translation_scale",
                 "Multiply translations, e.g. 0.001 for millimetres")
      ->capture_default_str();
  convert->add_option("--size", args->size,
                      "Image size WxH for EasyMocap files that do not store it");
  convert->add_option("--resize", args->resize,
                      "Rescale every camera's intrinsics to frames resized to WxH (also for a "
                      "calibration.json)");
  convert->add_option("--fit-frames", args->options.fit_frames,
                      "Capture folder: rescale each camera whose frames there are of another "
                      "size to them (also for a calibration.json)");
  convert->callback([args] { Convert(*args); });
}

}  // namespace meshcap::cli

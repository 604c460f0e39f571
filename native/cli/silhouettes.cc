// meshcap silhouettes CAPTURE -o DIR [--frames a:b]: each camera's silhouettes (paper step 1) as
// DIR/<camera>/<frame>.png, 255 = subject (copy DIR to CAPTURE/masks to use them instead). Each
// DIR/<camera> is replaced whole, all of them together at the end.
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <mutex>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/interrupt.h"
#include "io/capture.h"
#include "io/frame_reader.h"
#include "silhouette/silhouette.h"
#include "util/error.h"
#include "util/output_files.h"
#include "util/progress.h"

namespace meshcap::cli {

namespace fs = std::filesystem;

namespace {

struct SilhouetteArgs {
  std::string capture;
  std::string out;
  std::string frames;
  bool trim = false;
  bool quiet = false;
  SilhouetteOptions options;
};

void ParseRange(const std::string& text, int count, int* begin, int* end) {
  TrackRunOptions range;
  ParseFrameRange(text, &range);
  *begin = range.frame_begin;
  *end = range.frame_end < 0 ? count : range.frame_end;
  if (*begin < 0 || *end > count || *begin >= *end)
    ThrowInvalid("--frames '", text, "': the capture has frames 0:", count);
}

// Every mask of frames begin..end-1 into stage.dir()/<camera>/.
void WriteSilhouettes(const Capture& capture, int begin, int end, SilhouetteExtractor& extractor,
                      const StagedOutputs& stage, const ProgressCallback& progress) {
  const int cameras = static_cast<int>(capture.cameras.size());
  for (int c = 0; c < cameras; ++c) fs::create_directories(stage.dir() / capture.cameras[c].name);
  ProgressReporter reporter(progress);
  const int jobs = cameras * (end - begin);
  int done = 0;
  std::mutex count_mutex;  // counted and reported together, or the percent goes back
  // Frame by frame: the extractor computes a frame's cameras together (in parallel, for the
  // multi-view recovery), then they are written in parallel; each camera's video is still read
  // forward.
  for (int f = begin; f < end; ++f) {
    const std::vector<cv::Mat> silhouettes = extractor.ComputeFrame(f);
    cv::parallel_for_(cv::Range(0, cameras), [&](const cv::Range& range) {
      for (int c = range.start; c < range.end; ++c) {
        reporter.ThrowIfCancelled();
        char name[32];
        std::snprintf(name, sizeof(name), "%06d.png", f);
        const fs::path file = stage.dir() / capture.cameras[c].name / name;
        WritePng(file, silhouettes[c]);
        const std::lock_guard<std::mutex> lock(count_mutex);
        reporter.Report({"silhouettes", capture.cameras[c].name, f, ++done / double(jobs)});
      }
    });
  }
}

void RunSilhouettes(const SilhouetteArgs& args) {
  const Capture capture = OpenCapture(args.capture, {.trim = args.trim});
  PrintLines("warning: ", capture.warnings);
  int begin, end;
  ParseRange(args.frames, capture.frame_count, &begin, &end);
  // All or nothing, as run's outputs: the masks go into a stage folder inside DIR (the same
  // file system) and each camera's folder replaces its previous one only once every mask was
  // written; a failure or Ctrl-C (interrupt.h) leaves DIR as it was.
  const ProgressCallback progress = CommandProgress(args.quiet);
  PrintNotes(PrepareOutputFolder(args.out, "output folder"));
  FrameReader reader(capture);
  SilhouetteExtractor extractor(capture, reader, args.options);
  StagedOutputs stage(args.out);
  std::vector<std::string> names;
  for (const CameraSource& camera : capture.cameras) names.push_back(camera.name);
  try {
    WriteSilhouettes(capture, begin, end, extractor, stage, progress);
    stage.Commit(names);
  } catch (const std::invalid_argument& e) {
    // A mask that could not be written is named where it was going, not in the stage.
    const std::string named = stage.Named(e.what());
    if (named != e.what()) throw std::invalid_argument(named);
    throw;
  }
  EndProgressLine();
  PrintLines("warning: ", extractor.warnings());
  const int cameras = static_cast<int>(capture.cameras.size());
  std::cout << "wrote " << cameras * (end - begin) << " silhouettes (" << cameras
            << " cameras, frames " << begin << ":" << end << ") to " << args.out << "\n";
  for (int c = 0; c < cameras; ++c)
    std::cout << "  " << capture.cameras[c].name << ": " << extractor.Source(c) << "\n";
}

}  // namespace

void AddSilhouettesCommand(CLI::App& app) {
  auto args = std::make_shared<SilhouetteArgs>();
  CLI::App* command = app.add_subcommand(
      "silhouettes", "Write each camera's silhouettes (paper step 1) as DIR/<camera>/<frame>.png");
  command->add_option("capture", args->capture, "Capture folder")->required();
  command->add_option("-o,--out", args->out, "Output folder")->required();
  command->add_option("--frames", args->frames, "Frames a:b (b exclusive; default all)");
  command->add_flag("--trim", args->trim, "Trim cameras to the shortest instead of rejecting");
  command->add_flag("-q,--quiet", args->quiet, "No progress line");
  SilhouetteOptions& o = args->options;
  AddFieldOption(command, "--min-difference", o.min_difference, "SilhouetteOptions.min_difference",
                 "Noise floor, 8-bit BGR distance")
      ->capture_default_str();
  AddFieldOption(command, "--chroma", o.chroma_threshold, "SilhouetteOptions.chroma_threshold",
                 "Chromaticity distortion threshold")
      ->capture_default_str();
  AddFieldOption(command, "--shadow-min", o.shadow_min_brightness,
                 "SilhouetteOptions.shadow_min_brightness",
                 "Darkest brightness ratio still taken for a shadow")
      ->capture_default_str();
  AddFieldOption(command, "--highlight-max", o.highlight_max_brightness,
                 "SilhouetteOptions.highlight_max_brightness",
                 "Brightest ratio still background")
      ->capture_default_str();
  AddFieldOption(command, "--blur", o.blur_sigma, "SilhouetteOptions.blur_sigma",
                 "Pre-blur sigma, pixels")
      ->capture_default_str();
  AddFieldOption(command, "--background-samples", o.background_samples,
                 "SilhouetteOptions.background_samples",
                 "Frames in the temporal median without a plate")
      ->capture_default_str();
  AddRecoveryOptions(command, o);
  command->callback([args] { RunSilhouettes(*args); });
}

}  // namespace meshcap::cli

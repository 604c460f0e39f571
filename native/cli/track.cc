// meshcap track CAPTURE -o OUT: hybrid SIFT + flow 3D point tracking (paper section 4), written
// as OUT/tracks.npz (SPEC section 3; `selected` all false).
#include <chrono>
#include <iomanip>
#include <iostream>
#include <mutex>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/interrupt.h"
#include "track/tracker.h"
#include "util/output_files.h"

namespace meshcap::cli {

namespace {

struct TrackArgs {
  std::string capture;
  std::string out;
  std::string frames;
  FlowArguments flow;
  std::string cache;
  TrackOptions options;
  TrackRunOptions run;
  bool quiet = false;
};

void RunTrack(TrackArgs& args) {
  TrackRunOptions& run = args.run;
  ParseFrameRange(args.frames, &run);
  run.cache_dir = args.cache;
  ApplyFlowArguments(args.flow, &args.options);

  // The output folder is checked before the tracking, not after it.
  // What a killed command left in OUT or the cache (TrackCapture removes it there silently).
  PrintNotes(PrepareOutputFolder(args.out, "output folder"));
  PrintNotes(RemoveAbandonedOutputs(args.cache));
  const TrackResult result =
      TrackCapture(args.capture, args.options, run, CommandProgress(args.quiet));
  EndProgressLine();
  const std::filesystem::path out = std::filesystem::path(args.out) / "tracks.npz";
  WriteTracksNpz(out, result);  // complete or not at all: the previous one stays on failure

  int long_tracks = 0;
  const size_t F = result.frames.size(), N = result.trajectory_count;
  for (size_t n = 0; n < N; ++n) {
    size_t known = 0;
    for (size_t t = 0; t < F; ++t) known += result.confidence[t * N + n] > 0;
    if (known >= 0.8 * F) ++long_tracks;
  }
  const auto& s = result.stats;
  PrintLines("warning: ", s.warnings);
  std::cerr << "camera pairs " << s.camera_pairs << ", SIFT keypoints " << s.features
            << ", correspondences " << s.correspondences << ", 2D tracks " << s.tracks_2d
            << ", above T_CONF " << s.tracks_confident << ", above TR_SIL (" << TrSilText(s)
            << ") " << s.tracks_silhouette << ", trajectories " << N << " (" << long_tracks
            << " span >= 80% of " << F << " frames), mean confidence " << std::fixed
            << std::setprecision(1)
            << s.mean_confidence << " 1/m" << (s.resumed ? ", 2D tracks from the cache" : "")
            << "\n";
  std::cout << out.string() << "\n";
}

}  // namespace

void AddTrackCommand(CLI::App& app) {
  auto args = std::make_shared<TrackArgs>();
  TrackOptions& o = args->options;
  CLI::App* command =
      app.add_subcommand("track", "Hybrid SIFT + flow 3D point tracking (paper section 4)");
  command->add_option("capture", args->capture, "Capture folder")->required();
  command->add_option("-o,--out", args->out, "Output folder (receives tracks.npz)")->required();
  AddFrameOptions(command, args->frames, args->run);
  AddTrackingOptions(command, o, args->flow);
  command->add_option("--cache", args->cache,
                      "Cache folder: features, silhouettes, 2D tracks; resumes a cancelled run");
  command->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
  command->callback([args] { RunTrack(*args); });
}

}  // namespace meshcap::cli

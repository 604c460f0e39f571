// meshcap run CAPTURE --scan SCAN -o OUT: capture to animation (SPEC section 3).
#include <chrono>
#include <iomanip>
#include <iostream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/interrupt.h"
#include "pipeline/pipeline.h"
#include "util/error.h"
#include "util/output_files.h"

namespace meshcap::cli {

namespace {

struct RunArgs {
  std::string capture;
  std::string scan;
  std::string out;
  std::string frames;
  FlowArguments flow;
  std::string align = "auto";
  std::string cache;
  PipelineOptions options;
  bool quiet = false;
};

void Run(RunArgs& args) {
  PipelineOptions& options = args.options;
  ParseFrameRange(args.frames, &options.run);
  options.run.cache_dir = args.cache;
  ApplyFlowArguments(args.flow, &options.track);
  options.align.mode = ParseAlignMode(args.align);
  std::string scan = args.scan;
  if (scan.empty()) {
    const Capture capture = OpenCapture(args.capture, {.trim = options.run.trim});
    if (!capture.scan) ThrowInvalid(args.capture, ": no scan.obj or scan.ply; give --scan");
    scan = capture.scan->string();
  }
  // What a killed run left in OUT or the cache (RunPipeline removes it too, without a word).
  for (const std::string& folder : {args.out, args.cache})
    PrintNotes(RemoveAbandonedOutputs(folder));
  const RunResult result =
      RunPipeline(args.capture, scan, args.out, options, CommandProgress(args.quiet));
  EndProgressLine();
  PrintLines("warning: ", result.tracks.stats.warnings);
  double overlap = 0, volume = 0;
  for (const FrameMetrics& frame : result.metrics.frames)
    overlap += frame.overlap, volume += std::abs(frame.volume_change);
  const double n = std::max<size_t>(1, result.metrics.frames.size());
  std::cout << std::fixed << std::setprecision(3) << "trajectories " << result.metrics.features
            << ", constraints " << result.metrics.selected << " ("
            << result.deform.late_constraints << " late), mean confidence "
            << std::setprecision(1) << result.metrics.mean_confidence << " 1/m, alignment overlap "
            << std::setprecision(3) << result.alignment.overlap << ", mean overlap "
            << overlap / n << ", mean |volume change| " << volume / n << "\n";
  std::cout << "timing [s]:";
  for (const auto& [stage, seconds] : result.metrics.timing)
    std::cout << " " << stage << " " << std::setprecision(2) << seconds;
  std::cout << "\nwrote " << args.out << "/{";
  for (size_t i = 0; i < result.written.size(); ++i)
    std::cout << (i ? "," : "") << result.written[i];
  std::cout << "}\n";
}

}  // namespace

void AddRunCommand(CLI::App& app) {
  auto args = std::make_shared<RunArgs>();
  PipelineOptions& o = args->options;
  CLI::App* command = app.add_subcommand(
      "run", "Capture to animation: tracking, alignment, Laplacian deformation, metrics");
  command->add_option("capture", args->capture, "Capture folder")->required();
  command->add_option("--scan", args->scan, "Scan to animate (default: the capture's scan)");
  command->add_option("-o,--out", args->out, "Output folder")->required();
  AddFrameOptions(command, args->frames, o.run);
  AddTrackingOptions(command, o.track, args->flow);
  command->add_option("--select-over-time", o.select_over_time,
                      "Beyond the paper: choose constraints frame by frame among the "
                      "trajectories known there: 1 on, 0 off (once, at the first frame)")
      ->capture_default_str();
  command->add_option("--t-dist", o.selection.t_dist, "T_DIST: constraint spacing [m]")
      ->capture_default_str();
  command->add_option("--weight", o.deform.weight, "Positional weight c of the constraints")
      ->capture_default_str();
  command->add_option("--rigid-iterations", o.deform.rigid_iterations,
                      "Beyond the paper: as-rigid-as-possible rounds after each frame's solve "
                      "(0 = the paper's solve only)")
      ->capture_default_str();
  command->add_option("--twist-planarity", o.deform.twist_planarity,
                      "Beyond the paper: a constraint point whose tree edges hardly span a plane "
                      "(second over first singular value below 1) takes only part of its twist, "
                      "none below this (0 = the full Kabsch rotation, the paper's)")
      ->capture_default_str();
  command->add_option("--preserve-volume", o.deform.preserve_volume,
                      "Beyond the paper: scale each frame's differential coordinates to keep "
                      "the scan's volume (1 on, 0 off)")
      ->capture_default_str();
  command->add_option("--align", args->align, "Scan alignment: auto, pca or none")
      ->capture_default_str();
  command->add_option("--voxel", o.hull.voxel_size, "Visual hull voxel size [m]")
      ->capture_default_str();
  command->add_option("--fit", o.fit.enabled,
                      "Silhouette fit after the feature solve: 1 on, 0 off (the paper's method)")
      ->capture_default_str();
  command->add_option("--fit-weight", o.fit.weight, "Silhouette fit: weight of a hull point")
      ->capture_default_str();
  command->add_option("--fit-spacing", o.fit.spacing, "Silhouette fit: vertex spacing [m]")
      ->capture_default_str();
  command->add_option("--fit-iterations", o.fit.iterations, "Silhouette fit: rounds per frame")
      ->capture_default_str();
  command->add_option("--fit-tolerance", o.fit.tolerance,
                      "Silhouette fit: distance outside the hull still taken as inside [m]")
      ->capture_default_str();
  command->add_option("--contour", o.contour.enabled,
                      "Contour fit: outlines pulled onto the silhouettes after the feature solve "
                      "(1 on, 0 off: the paper's method)")
      ->capture_default_str();
  command->add_option("--contour-iterations", o.contour.iterations, "Contour fit: rounds per frame")
      ->capture_default_str();
  command->add_option("--contour-search", o.contour.search,
                      "Contour fit: farthest the silhouette boundary is sought [px]")
      ->capture_default_str();
  command->add_option("--contour-weight", o.contour.weight, "Contour fit: weight of a rim point")
      ->capture_default_str();
  command->add_option("--contour-track-weight", o.contour.track_weight,
                      "Contour fit: weight holding each track constraint vertex where the "
                      "feature solve put it")
      ->capture_default_str();
  command->add_option("--contour-proxy", o.contour.proxy_vertices,
                      "Contour fit: scans with more vertices are fitted on a decimated copy with "
                      "this many, carried to every vertex (0 = always the whole scan)")
      ->capture_default_str();
  command->add_option("--contour-rim", o.contour.rim_cosine,
                      "Contour fit: largest |cos| between a rim vertex's normal and its ray")
      ->capture_default_str();
  command->add_option("--part-fit", o.part_fit.enabled,
                      "Beyond the paper: each mesh part holding no constraint (a scan of loose "
                      "parts) gets the rigid pose that best fits the silhouettes (1 on, 0 off)")
      ->capture_default_str();
  command->add_option("--late-tracks", o.late_tracks,
                      "Constrain trajectories that start after the first frame too (two passes): "
                      "1 on, 0 off (the paper's method)")
      ->capture_default_str();
  command->add_option("--late-rounds", o.late_rounds,
                      "Late trajectories: association rounds (each one more pass)")
      ->capture_default_str();
  command->add_option("--late-window", o.late_window,
                      "Late trajectories: frames over which each one's vertex is chosen")
      ->capture_default_str();
  command->add_option("--missing-weight", o.missing_weight,
                      "Share of its last weight a constraint keeps where its track is unknown")
      ->capture_default_str();
  command->add_option("--carry-radius", o.carry_radius,
                      "Metres: a constraint whose track is unknown moves with the constraints "
                      "this near it (0 = stays where last seen)")
      ->capture_default_str();
  command->add_option("--cache", args->cache, "Cache folder for tracking (re-runs, resume)");
  // A callback, not "!--no-report": CLI11's help showed that as --no-report{false}.
  command->add_flag_callback("--no-report", [&o] { o.report = false; },
                             "Do not write report.html");
  command->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
  AddPipelineOptionsTable(command, o);
  command->callback([args] { Run(*args); });
}

}  // namespace meshcap::cli

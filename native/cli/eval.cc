// meshcap eval OUT --ground-truth DIR: per-vertex error per frame and the tracks' error.
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "eval/evaluate.h"
#include "eval/run_folder.h"
#include "util/error.h"

namespace meshcap::cli {

namespace {

struct EvalArgs {
  std::string out;
  std::string ground_truth;
  std::string scan;
};

// The scan a run animated is recorded in OUT/run.json; --scan overrides it.
std::filesystem::path ScanOf(const EvalArgs& args) {
  CheckRunFolder(args.out);
  if (!args.scan.empty()) return args.scan;
  const std::filesystem::path run = std::filesystem::path(args.out) / "run.json";
  if (!std::filesystem::exists(run)) ThrowInvalid(run.string(), ": missing; give the scan with --scan");
  const nlohmann::json json = ReadRunJsonFile(run);
  if (!json.contains("scan") || !json["scan"].is_string())
    ThrowInvalid(run.string(), ": no 'scan'; give it with --scan");
  return json["scan"].get<std::string>();
}

void Evaluate(const EvalArgs& args) {
  const EvalReport report = EvaluateRun(args.out, args.ground_truth, ScanOf(args));
  std::cout << std::fixed << std::setprecision(1) << "frame   mean [mm]   p95 [mm]   max [mm]\n";
  for (const VertexError& e : report.frames)
    std::cout << std::setw(5) << e.frame << std::setw(12) << 1000 * e.mean << std::setw(11)
              << 1000 * e.p95 << std::setw(11) << 1000 * e.max << "\n";
  std::cout << "  all" << std::setw(12) << 1000 * report.mean << std::setw(11) << 1000 * report.p95
            << std::setw(11) << 1000 * report.max << "\n\n";
  auto tracks = [](const char* name, const PointError& e) {
    std::cout << name << ": " << e.count << " positions, distance to the true surface median "
              << 1000 * e.median << " mm, p95 " << 1000 * e.p95 << " mm, max " << 1000 * e.max
              << " mm\n";
  };
  tracks("selected tracks", report.selected_tracks);
  tracks("all tracks     ", report.all_tracks);
  const TruthMetrics& t = report.truth;
  if (t.measured) {
    std::cout << std::setprecision(3) << "against the exact masks: overlap " << t.overlap
              << " (the true mesh: " << t.truth_overlap << ")\n"
              << "the true mesh against the scan: volume change " << 100 * t.truth_volume_change
              << " %, triangle quality change " << t.truth_triangle_quality_change << "\n";
  } else {
    std::cout << "no overlap against exact masks: " << t.note << "\n";
  }
  const auto json = std::filesystem::path(args.out) / "eval.json";
  WriteEvalJson(report, json);
  std::cout << "wrote " << json.string() << "\n";
}

}  // namespace

void AddEvalCommand(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* command = app.add_subcommand(
      "eval", "Compare a run's output (anim.pc2, tracks.npz) with ground truth");
  command->add_option("out", args->out, "Output folder of `meshcap run`")->required();
  command->add_option("--ground-truth", args->ground_truth,
                      "ground_truth/ folder of the capture (vertices.npy)")
      ->required();
  command->add_option("--scan", args->scan, "Scan the run animated (default: from OUT/run.json)");
  command->callback([args] { Evaluate(*args); });
}

}  // namespace meshcap::cli

// meshcap report OUT [--ground-truth DIR]: (re)writes OUT/report.html from a run's output.
#include <chrono>
#include <iomanip>
#include <iostream>

#include "cli/commands.h"
#include "cli/common.h"
#include "report/report.h"

namespace meshcap::cli {

namespace {

struct ReportArgs {
  std::string out;
  std::string ground_truth;
  std::string html;
  ReportOptions options;
};

void Report(const ReportArgs& args) {
  const auto start = std::chrono::steady_clock::now();
  const ReportData data = LoadReportData(args.out, args.ground_truth);
  const auto loaded = std::chrono::steady_clock::now();
  const std::filesystem::path html =
      args.html.empty() ? std::filesystem::path(args.out) / "report.html"
                        : std::filesystem::path(args.html);
  const size_t bytes = WriteReport(data, html, args.options);
  const auto end = std::chrono::steady_clock::now();
  const double seconds = std::chrono::duration<double>(end - start).count();
  const double load = std::chrono::duration<double>(loaded - start).count();
  if (!data.ground_truth) PrintLine("note: " + data.ground_truth_note);
  std::cout << "wrote " << html.string() << " (" << (bytes + 512) / 1024 << " KiB) in "
            << std::fixed << std::setprecision(2) << seconds << " s (reading and ground truth "
            << load << " s, page " << seconds - load << " s)\n";
}

}  // namespace

void AddReportCommand(CLI::App& app) {
  auto args = std::make_shared<ReportArgs>();
  CLI::App* command = app.add_subcommand(
      "report", "Write OUT/report.html: summary, overlap and error plots, pictures");
  command->add_option("out", args->out, "Output folder of `meshcap run`")->required();
  command->add_option("--ground-truth", args->ground_truth,
                      "ground_truth/ folder (default: the capture's, when it has one)");
  command->add_option("-o,--html", args->html, "Page to write (default: OUT/report.html)");
  AddFieldOption(command, "--frames", args->options.shown_frames, "shown_frames",
                 "Frames pictured")
      ->capture_default_str();
  AddFieldOption(command, "--cameras", args->options.shown_cameras, "shown_cameras",
                 "Cameras pictured per frame")
      ->capture_default_str();
  AddFieldOption(command, "--size", args->options.picture_size, "picture_size",
                 "Longest side of a picture [px]")
      ->capture_default_str();
  command->callback([args] { Report(*args); });
}

}  // namespace meshcap::cli

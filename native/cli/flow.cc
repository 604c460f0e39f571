// meshcap flow A B -o OUT.flo: dense optical flow between two images.
// meshcap flow-eval: our backends and OpenCV's DeepFlow, Farneback and DIS on Middlebury ground
// truth, side by side in one run (AEPE, angular error, seconds, ratios vs DeepFlow).
#include "flow/flow.h"

#include <chrono>
#include <cmath>
#include <ctime>
#include <sys/resource.h>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/optflow.hpp>
#include <opencv2/video/tracking.hpp>
#include <sstream>
#include <tuple>

#include "cli/commands.h"
#include "cli/common.h"
#include "io/flo.h"
#include "io/frame_reader.h"
#include "util/error.h"
#include "util/output_files.h"

namespace meshcap::cli {

namespace {

namespace fs = std::filesystem;

// `flag`: the option that gave `sets`.
FlowOptions MakeOptions(const std::string& backend, const std::vector<std::string>& sets,
                        const char* flag) {
  FlowOptions options;
  options.backend = ParseFlowBackend(backend);
  for (const std::string& s : sets) ApplyFlowSetting(&options, s, flag);
  std::string error;
  if (!options.Check(&error)) ThrowInvalid(flag, ": ", error);
  return options;
}

// Checked and decoded by us: cv::imread would print its own warning before our error.
cv::Mat ReadImage(const fs::path& path) {
  if (!fs::is_regular_file(path)) ThrowInvalid(path.string(), ": no such file");
  std::string problem;
  cv::Mat image = DecodeImageFile(path, cv::IMREAD_COLOR, &problem);
  if (image.empty()) ThrowInvalid(path.string(), ": ", problem);
  return image;
}

// ---- meshcap flow

struct FlowArgs {
  std::string a, b, out, backend = "fast", backward, valid;
  std::vector<std::string> sets;
  double max_fb_error = FlowValidityOptions().max_fb_error;
  double max_warp_error = FlowValidityOptions().max_warp_error;
};

void RunFlow(const FlowArgs& args) {
  const FlowOptions options = MakeOptions(args.backend, args.sets, "--set");
  FlowValidityOptions validity;
  validity.max_fb_error = args.max_fb_error;
  validity.max_warp_error = args.max_warp_error;
  std::string error;
  if (!validity.Check(&error)) ThrowInvalid(error);  // before the flow, not after it
  const cv::Mat a = ReadImage(args.a), b = ReadImage(args.b);
  if (a.size() != b.size()) {
    ThrowInvalid(args.a, " (", a.cols, "x", a.rows, ") and ", args.b, " (", b.cols, "x", b.rows,
                 ") differ in size");
  }
  const auto start = std::chrono::steady_clock::now();
  const cv::Mat forward = ComputeFlow(a, b, options);
  WriteFlo(args.out, forward);
  cv::Mat backward;
  if (!args.backward.empty() || !args.valid.empty()) backward = ComputeFlow(b, a, options);
  if (!args.backward.empty()) WriteFlo(args.backward, backward);
  if (!args.valid.empty()) {
    const cv::Mat mask = FlowValidityMask(forward, backward, a, b, validity);
    WritePng(args.valid, mask);
    std::cout << "valid: " << std::fixed << std::setprecision(1)
              << 100.0 * cv::countNonZero(mask) / mask.total() << "% of pixels\n";
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "flow (" << args.backend << ") " << a.cols << "x" << a.rows << " in "
            << std::setprecision(3) << seconds << " s -> " << args.out << "\n";
}

// ---- meshcap flow-eval

struct EvalArgs {
  std::string data;
  std::string json;
  std::string methods = "brox,fast,deepflow,farneback,dis";
  std::vector<std::string> brox_sets, fast_sets;
  int repeat = 1;
  bool large = true;
};

struct Errors {
  double aepe = 0, aae = 0;
};

// Average end-point error [px] and angular error [deg] over pixels with known ground truth.
Errors Compare(const cv::Mat& flow, const cv::Mat& truth) {
  double epe = 0, ae = 0;
  long count = 0;
  for (int y = 0; y < truth.rows; ++y) {
    for (int x = 0; x < truth.cols; ++x) {
      const cv::Vec2f t = truth.at<cv::Vec2f>(y, x);
      if (!std::isfinite(t[0]) || !std::isfinite(t[1])) continue;
      const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
      epe += std::hypot(double(f[0]) - t[0], double(f[1]) - t[1]);
      const double dot = double(f[0]) * t[0] + double(f[1]) * t[1] + 1.0;
      const double norms = std::sqrt((double(f[0]) * f[0] + double(f[1]) * f[1] + 1.0) *
                                     (double(t[0]) * t[0] + double(t[1]) * t[1] + 1.0));
      ae += std::acos(std::clamp(dot / norms, -1.0, 1.0)) * 180.0 / M_PI;
      ++count;
    }
  }
  if (count == 0) throw Error("flow-eval: ground truth has no known pixel");
  return {epe / count, ae / count};
}

using Method = std::function<cv::Mat(const cv::Mat& a, const cv::Mat& b)>;

cv::Mat Grey(const cv::Mat& image) {
  cv::Mat grey;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

std::vector<std::pair<std::string, Method>> Methods(const EvalArgs& args) {
  const FlowOptions brox = MakeOptions("brox", args.brox_sets, "--brox");
  const FlowOptions fast = MakeOptions("fast", args.fast_sets, "--fast");
  std::vector<std::pair<std::string, Method>> all = {
      {"brox", [brox](const cv::Mat& a, const cv::Mat& b) { return ComputeFlow(a, b, brox); }},
      {"fast", [fast](const cv::Mat& a, const cv::Mat& b) { return ComputeFlow(a, b, fast); }},
      {"deepflow",
       [](const cv::Mat& a, const cv::Mat& b) {
         cv::Mat flow;
         cv::optflow::createOptFlow_DeepFlow()->calc(Grey(a), Grey(b), flow);
         return flow;
       }},
      {"farneback",
       [](const cv::Mat& a, const cv::Mat& b) {
         cv::Mat flow;
         cv::calcOpticalFlowFarneback(Grey(a), Grey(b), flow, 0.5, 3, 15, 3, 5, 1.2, 0);
         return flow;
       }},
      {"dis", [](const cv::Mat& a, const cv::Mat& b) {
         cv::Mat flow;
         cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM)
             ->calc(Grey(a), Grey(b), flow);
         return flow;
       }}};
  std::vector<std::pair<std::string, Method>> chosen;
  std::stringstream list(args.methods);
  for (std::string name; std::getline(list, name, ',');) {
    auto it = std::find_if(all.begin(), all.end(), [&](const auto& m) { return m.first == name; });
    if (it == all.end()) {
      ThrowInvalid("--methods: '", name, "' is not one of brox, fast, deepflow, farneback, dis");
    }
    chosen.push_back(*it);
  }
  return chosen;
}

// Process CPU seconds so far, all threads (getrusage: user + system).
double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * double(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

// Best of `repeat` runs [s wall clock], and the flow of the last; *cpu: the least process CPU
// seconds of one of those runs (all threads; taken on its own, since the run with the best
// wall clock need not be the one the machine's other work disturbed least).
double Time(const Method& method, const cv::Mat& a, const cv::Mat& b, int repeat, cv::Mat* flow,
            double* cpu = nullptr) {
  double best = 1e30, best_cpu = 1e30;
  for (int i = 0; i < repeat; ++i) {
    const double cpu_start = ProcessCpuSeconds();
    const auto start = std::chrono::steady_clock::now();
    *flow = method(a, b);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    best_cpu = std::min(best_cpu, ProcessCpuSeconds() - cpu_start);
    best = std::min(best, wall);
  }
  if (cpu) *cpu = best_cpu;
  return best;
}

const std::vector<std::string> kSequences = {"RubberWhale", "Dimetrodon", "Grove2", "Venus"};

// The first file of the Middlebury data that `data` lacks, empty when it has them all.
std::string MissingDataFile(const fs::path& data) {
  for (const std::string& seq : kSequences)
    for (const char* file : {"frame10.png", "frame11.png", "flow10.flo"})
      if (!fs::is_regular_file(data / seq / file)) return (fs::path(seq) / file).string();
  return "";
}

// data/middlebury of the repository: sought up from the current folder, then up from the
// executable (a build inside the checkout, run from anywhere), then in the source tree it was
// built from.
fs::path FindDataDir() {
  std::vector<fs::path> starts = {fs::current_path()};
  std::error_code error;
  const fs::path exe = fs::read_symlink("/proc/self/exe", error);
  if (!error) starts.push_back(exe.parent_path());
  starts.push_back(MESHCAP_SOURCE_DIR);
  std::string searched;
  for (const fs::path& start : starts) {
    for (fs::path dir = start; !dir.empty(); dir = dir.parent_path()) {
      const fs::path data = dir / "data" / "middlebury";
      if (MissingDataFile(data).empty()) return data;
      if (dir == dir.parent_path()) break;
    }
    searched += (searched.empty() ? "" : ", ") + start.string();
  }
  ThrowInvalid("flow-eval: no data/middlebury with RubberWhale/ Dimetrodon/ Grove2/ Venus/ in ",
               searched, " or their parent folders; pass --data FOLDER");
}

void RunFlowEval(const EvalArgs& args) {
  const fs::path data = args.data.empty() ? FindDataDir() : fs::path(args.data);
  if (const std::string missing = MissingDataFile(data); !missing.empty())
    ThrowInvalid("--data ", data.string(), ": no ", missing,
                 " (expected RubberWhale/ Dimetrodon/ Grove2/ Venus/, each with frame10.png, "
                 "frame11.png and flow10.flo)");
  const std::vector<std::string>& sequences = kSequences;
  const auto methods = Methods(args);
  nlohmann::json out;
  out["data"] = data.string();
  out["threads"] = cv::getNumThreads();
  std::map<std::string, Errors> sum_errors;
  std::map<std::string, double> sum_seconds, sum_cpu;

  std::cout << std::left << std::setw(13) << "sequence" << std::setw(11) << "method" << std::right
            << std::setw(8) << "AEPE" << std::setw(9) << "AAE[deg]" << std::setw(10) << "seconds"
            << std::setw(9) << "cpu[s]" << std::setw(12) << "AEPE/deep" << std::setw(12)
            << "time/deep"
            << "\n";
  auto print_row = [&](const std::string& seq, const std::string& name, Errors e, double s,
                       double cpu, const Errors* deep, const double* deep_s) {
    std::cout << std::left << std::setw(13) << seq << std::setw(11) << name << std::right
              << std::fixed << std::setprecision(3) << std::setw(8) << e.aepe
              << std::setprecision(2) << std::setw(9) << e.aae << std::setprecision(3)
              << std::setw(10) << s << std::setw(9) << cpu;
    if (deep && deep_s) {
      std::cout << std::setprecision(2) << std::setw(12) << e.aepe / deep->aepe << std::setw(12)
                << s / *deep_s;
    }
    std::cout << "\n";
  };
  for (const std::string& seq : sequences) {
    const fs::path dir = data / seq;
    const cv::Mat a = ReadImage(dir / "frame10.png"), b = ReadImage(dir / "frame11.png");
    const cv::Mat truth = ReadFlo(dir / "flow10.flo");
    if (truth.size() != a.size())
      ThrowInvalid((dir / "flow10.flo").string(), ": size differs from frame10.png");
    std::map<std::string, std::tuple<Errors, double, double>> results;
    for (const auto& [name, method] : methods) {
      cv::Mat flow;
      double cpu = 0;
      const double seconds = Time(method, a, b, args.repeat, &flow, &cpu);
      const Errors errors = Compare(flow, truth);
      results[name] = {errors, seconds, cpu};
      sum_cpu[name] += cpu / sequences.size();
      sum_errors[name].aepe += errors.aepe / sequences.size();
      sum_errors[name].aae += errors.aae / sequences.size();
      sum_seconds[name] += seconds / sequences.size();
      out["sequences"][seq][name] = {
          {"aepe", errors.aepe}, {"aae", errors.aae}, {"seconds", seconds}, {"cpu_seconds", cpu}};
    }
    const bool has_deep = results.count("deepflow") > 0;
    for (const auto& [name, method] : methods) {
      const auto& [errors, seconds, cpu] = results[name];
      print_row(seq, name, errors, seconds, cpu,
                has_deep ? &std::get<0>(results["deepflow"]) : nullptr,
                has_deep ? &std::get<1>(results["deepflow"]) : nullptr);
    }
  }
  const bool has_deep = sum_errors.count("deepflow") > 0;
  for (const auto& [name, method] : methods) {
    print_row("mean", name, sum_errors[name], sum_seconds[name], sum_cpu[name],
              has_deep ? &sum_errors["deepflow"] : nullptr,
              has_deep ? &sum_seconds["deepflow"] : nullptr);
    out["mean"][name] = {{"aepe", sum_errors[name].aepe},
                         {"aae", sum_errors[name].aae},
                         {"seconds", sum_seconds[name]},
                         {"cpu_seconds", sum_cpu[name]}};
  }
  if (sum_seconds.count("brox") && sum_seconds.count("fast")) {
    // CPU seconds too: on a shared machine the wall clock of either can wait for other work.
    std::cout << std::setprecision(1) << "fast is " << sum_seconds["brox"] / sum_seconds["fast"]
              << "x faster than brox (CPU " << sum_cpu["brox"] / sum_cpu["fast"]
              << "x); AEPE fast/brox = " << std::setprecision(2)
              << sum_errors["fast"].aepe / sum_errors["brox"].aepe << "\n";
  }

  if (args.large) {
    // 1004x1004 (the paper's camera size): the RubberWhale pair upscaled.
    cv::Mat a = ReadImage(data / "RubberWhale" / "frame10.png");
    cv::Mat b = ReadImage(data / "RubberWhale" / "frame11.png");
    cv::resize(a, a, {1004, 1004}, 0, 0, cv::INTER_CUBIC);
    cv::resize(b, b, {1004, 1004}, 0, 0, cv::INTER_CUBIC);
    std::cout << "\n1004x1004 (RubberWhale upscaled), seconds per pair:\n";
    for (const auto& [name, method] : methods) {
      if (name != "brox" && name != "fast") continue;
      cv::Mat flow;
      double cpu = 0;
      const double seconds = Time(method, a, b, args.repeat, &flow, &cpu);
      std::cout << "  " << std::left << std::setw(8) << name << std::right << std::fixed
                << std::setprecision(3) << seconds << " s (cpu " << cpu << " s)\n";
      out["1004x1004"][name] = {{"seconds", seconds}, {"cpu_seconds", cpu}};
    }
  }
  if (!args.json.empty()) {
    WriteFileAtomically(args.json, out.dump(2) + "\n");
  }
}

}  // namespace

void AddFlowCommand(CLI::App& app) {
  auto args = std::make_shared<FlowArgs>();
  CLI::App* command = app.add_subcommand("flow", "Dense optical flow between two images");
  command->add_option("a", args->a, "First image (flow is from A to B)")->required();
  command->add_option("b", args->b, "Second image")->required();
  command->add_option("-o,--output", args->out, "Forward flow A->B (.flo)")->required();
  command->add_option("--backend", args->backend, "brox (accurate) or fast (DIS)")
      ->check(CLI::IsMember({"brox", "fast"}))
      ->capture_default_str();
  command->add_option("--backward", args->backward, "Also write the backward flow B->A (.flo)");
  command->add_option("--valid", args->valid,
                      "Write the validity mask (forward-backward + warp test) as PNG");
  AddFieldOption(command, "--max-fb-error", args->max_fb_error,
                 "FlowValidityOptions.max_fb_error", "Validity: forward-backward [px]")
      ->capture_default_str();
  AddFieldOption(command, "--max-warp-error", args->max_warp_error,
                 "FlowValidityOptions.max_warp_error", "Validity: warp test [grey levels]")
      ->capture_default_str();
  AddFieldOption(command, "--set", args->sets, "FlowOptions.",
                 "FlowOptions field NAME=VALUE (e.g. alpha=10)");
  command->callback([args] { RunFlow(*args); });

  auto eval = std::make_shared<EvalArgs>();
  CLI::App* eval_command = app.add_subcommand(
      "flow-eval",
      "Measure the flow backends on Middlebury ground truth (vs OpenCV DeepFlow, "
      "Farneback, DIS)");
  eval_command->add_option("--data", eval->data,
                           "Folder with RubberWhale/ Dimetrodon/ Grove2/ Venus/ "
                           "(default: data/middlebury of the repository)");
  eval_command->add_option("--json", eval->json, "Also write the figures as JSON");
  eval_command->add_option("--methods", eval->methods,
                           "Comma-separated subset of brox,fast,deepflow,farneback,dis");
  eval_command->add_option("--brox", eval->brox_sets, "brox FlowOptions field NAME=VALUE");
  eval_command->add_option("--fast", eval->fast_sets, "fast FlowOptions field NAME=VALUE");
  eval_command->add_option("--repeat", eval->repeat, "Runs per timing (the best counts)")
      ->check(CLI::Range(1, 100));
  eval_command->add_flag_callback("--no-large", [eval] { eval->large = false; },
                                  "Skip the 1004x1004 timing");
  eval_command->callback([eval] { RunFlowEval(*eval); });
}

}  // namespace meshcap::cli

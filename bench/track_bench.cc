// Hybrid tracking speed at the paper's resolution: the sample capture upscaled to 8 x 1004 x 1004
// (calibration scaled to match), tracked over a few frames with the fast flow. Prints seconds
// per multi-view frame per stage next to the target (5 s) and the paper's 3-5 minutes, the
// reference figures of ANCHORS.md for SIFT and DIS, and the peak memory.
//
// Usage: meshcap_track_bench [frames=6] [flow=fast|brox] [--size PX] [--json OUT.json]
//        meshcap_track_bench --capture DIR [flow] [--json OUT.json]   (an existing capture)
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/optflow.hpp>
#include <opencv2/video/tracking.hpp>

#include "bench_util.h"
#include "feature/sift.h"
#include "flow/flow.h"
#include "io/capture.h"
#include "io/frame_reader.h"
#include "scaled_capture.h"
#include "silhouette/silhouette.h"
#include "track/tracker.h"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace meshcap;

static double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

int Run(int argc, char** argv);

int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "meshcap_track_bench: %s\n", e.what());
    return 1;
  }
}

int Run(int argc, char** argv) {
  int frames = 6;
  std::string flow = "fast";
  int size = 1004;
  fs::path json_path, given_capture;
  int positional = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--size" && i + 1 < argc)
      size = std::atoi(argv[++i]);
    else if (arg == "--json" && i + 1 < argc)
      json_path = argv[++i];
    else if (arg == "--capture" && i + 1 < argc)
      given_capture = argv[++i];
    else if (arg == "brox" || arg == "fast")
      flow = arg;
    else if (positional++ == 0)
      frames = std::atoi(arg.c_str());
    else
      throw std::invalid_argument("unexpected argument " + arg);
  }
  if (frames < 2) throw std::invalid_argument("frames must be at least 2");
  const fs::path source = fs::path(MESHCAP_SOURCE_DIR) / "blend_samples" / "cesium_walk";
  const fs::path dir = given_capture.empty()
                           ? fs::temp_directory_path() / "meshcap_track_bench_capture"
                           : given_capture;
  if (given_capture.empty()) {
    bench::WriteScaledCapture(source, dir, {.size = size, .frames = frames, .copy_scan = false});
  }
  const Capture opened = OpenCapture(dir);
  frames = opened.frame_count;
  size = opened.calibration.cameras[0].width;
  const int cameras = static_cast<int>(opened.cameras.size());
  std::printf("capture: %d cameras x %d frames at %dx%d (%s), flow %s, %d threads\n", cameras,
              frames, size, opened.calibration.cameras[0].height,
              given_capture.empty() ? "the sample upscaled" : dir.c_str(), flow.c_str(),
              cv::getNumThreads());
  nlohmann::json out = {{"cameras", cameras}, {"frames", frames},
                        {"width", size},      {"height", opened.calibration.cameras[0].height},
                        {"flow", flow},       {"threads", cv::getNumThreads()}};

  // Single-image figures, each next to its OpenCV peer on the same frame (pair) in this run.
  {
    const Capture capture = OpenCapture(dir);
    FrameReader reader(capture);
    SilhouetteExtractor extractor(capture, reader);
    const cv::Mat a = reader.Frame(0, 0), b = reader.Frame(0, 1);
    cv::Mat grey_a, grey_b;
    cv::cvtColor(a, grey_a, cv::COLOR_BGR2GRAY);
    cv::cvtColor(b, grey_b, cv::COLOR_BGR2GRAY);
    const cv::Mat sil = extractor.Compute(0, 0);
    auto timed = [](auto&& work) {
      const auto start = Clock::now();
      work();
      return Seconds(start, Clock::now());
    };
    Features features, full;
    const double sift_sil =
        timed([&] { features = DetectFeatures(a, sil, TrackOptions{}.features); });
    const double sift_full =
        timed([&] { full = DetectFeatures(a, cv::Mat(), TrackOptions{}.features); });
    std::vector<cv::KeyPoint> keypoints;
    const double sift_cv = timed([&] {
      cv::Mat descriptors;
      cv::SIFT::create()->detectAndCompute(grey_a, cv::noArray(), keypoints, descriptors);
    });
    std::map<std::string, double> flow_s;
    for (const std::string backend : {"fast", "brox"}) {
      FlowOptions flow_options = TrackOptions{}.flow;  // as the tracker runs it
      flow_options.backend = ParseFlowBackend(backend);
      flow_s[backend] = timed([&] { ComputeFlow(a, b, flow_options); });
    }
    cv::Mat u;
    flow_s["dis"] = timed([&] {
      cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM)->calc(grey_a, grey_b, u);
    });
    flow_s["deepflow"] =
        timed([&] { cv::optflow::createOptFlow_DeepFlow()->calc(grey_a, grey_b, u); });
    flow_s["farneback"] =
        timed([&] { cv::calcOpticalFlowFarneback(grey_a, grey_b, u, 0.5, 3, 15, 3, 5, 1.2, 0); });
    const std::string title =
        "one " + std::to_string(a.cols) + "x" + std::to_string(a.rows) + " frame of camera 0";
    std::printf("%-40s %8s %-24s %8s\n", title.c_str(), "ours [s]", "peer [s]", "ratio");
    std::printf("%-40s %8.3f %-24s %8s   (%d keypoints)\n", "SIFT inside the silhouette", sift_sil,
                "", "", features.size());
    auto line = [](const char* what, double ours, const char* peer, double theirs) {
      char peer_text[64];
      std::snprintf(peer_text, sizeof(peer_text), "%s %.3f", peer, theirs);
      std::printf("%-40s %8.3f %-24s %8.2f\n", what, ours, peer_text, ours / theirs);
    };
    line("SIFT whole image", sift_full, "OpenCV SIFT", sift_cv);
    std::printf("  (keypoints: ours %d, OpenCV %zu)\n", full.size(), keypoints.size());
    line("flow fast, frames 0 -> 1", flow_s["fast"], "DIS medium", flow_s["dis"]);
    line("flow brox, frames 0 -> 1", flow_s["brox"], "DeepFlow", flow_s["deepflow"]);
    std::printf("%-40s %8s Farneback %.3f\n", "", "", flow_s["farneback"]);
    out["single_image"] = {{"sift_silhouette_s", sift_sil},
                           {"sift_silhouette_keypoints", features.size()},
                           {"sift_whole_s", sift_full},
                           {"sift_whole_keypoints", full.size()},
                           {"sift_opencv_s", sift_cv},
                           {"sift_opencv_keypoints", keypoints.size()},
                           {"flow_pair",
                            {{"fast_s", flow_s["fast"]},
                             {"brox_s", flow_s["brox"]},
                             {"dis_s", flow_s["dis"]},
                             {"deepflow_s", flow_s["deepflow"]},
                             {"farneback_s", flow_s["farneback"]}}}};
  }

  // The whole tracker; stage times from the progress reports.
  std::map<std::string, double> stage_seconds;
  std::string stage;
  auto stage_start = Clock::now();
  auto progress = [&](const Progress& p) {
    if (p.stage != stage) {
      const auto now = Clock::now();
      if (!stage.empty()) stage_seconds[stage] += Seconds(stage_start, now);
      stage = p.stage;
      stage_start = now;
    }
    return true;
  };
  TrackOptions options;
  options.flow.backend = ParseFlowBackend(flow);
  const auto start = Clock::now();
  const TrackResult result = TrackCapture(dir, options, {}, progress);
  const auto end = Clock::now();
  stage_seconds[stage] += Seconds(stage_start, end);
  const double total = Seconds(start, end);
  const double peak_mib = bench::PeakRssMiB();
  const std::string per_frame = "per multi-view frame (" + std::to_string(cameras) + " cameras)";
  std::printf("\n%-44s %8s %8s %8s\n", per_frame.c_str(), "ours [s]", "target", "ratio");
  for (const auto& [name, seconds] : stage_seconds) {
    std::printf("%-44s %8.2f\n", name.c_str(), seconds / frames);
    out["stages_s_per_frame"][name] = seconds / frames;
  }
  std::printf("%-44s %8.2f %8.2f %8.2f   (paper: 180-300 s on a Pentium IV)\n", "total",
              total / frames, 5.0, total / frames / 5.0);
  std::printf("peak memory (maxrss) %.0f MiB\n", peak_mib);
  std::printf("trajectories %d, 2D tracks %lld, correspondences %lld\n", result.trajectory_count,
              result.stats.tracks_2d, result.stats.correspondences);
  out["total_s"] = total;
  out["s_per_frame"] = total / frames;
  out["target_s_per_frame"] = 5.0;
  out["paper_s_per_frame"] = {180.0, 300.0};
  out["peak_rss_mib"] = peak_mib;
  out["trajectories"] = result.trajectory_count;
  out["tracks_2d"] = result.stats.tracks_2d;
  out["correspondences"] = result.stats.correspondences;
  if (!json_path.empty()) {
    std::ofstream file(json_path);
    if (!file) throw std::invalid_argument(json_path.string() + ": cannot write");
    file << out.dump(2) << "\n";
  }
  if (given_capture.empty()) fs::remove_all(dir);
  return 0;
}

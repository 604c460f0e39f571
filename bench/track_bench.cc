// Hybrid tracking speed at the paper's resolution: the sample capture upscaled to 8 x 1004 x 1004
// (calibration scaled to match), tracked over a few frames with the fast flow. Prints seconds
// per multi-view frame per stage next to the target (5 s) and the paper's 3-5 minutes, and the
// reference figures of ANCHORS.md for SIFT and DIS.
//
// Usage: meshcap_track_bench [frames=6] [flow=fast|brox]
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "feature/sift.h"
#include "flow/flow.h"
#include "io/capture.h"
#include "io/frame_reader.h"
#include "silhouette/silhouette.h"
#include "track/tracker.h"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace meshcap;

static double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 6;
  const std::string flow = argc > 2 ? argv[2] : "fast";
  const int size = 1004;
  const fs::path source = fs::path(MESHCAP_SOURCE_DIR) / "blend_samples" / "cesium_walk";
  const fs::path dir = fs::temp_directory_path() / "meshcap_track_bench_capture";
  fs::remove_all(dir);
  std::ifstream in(source / "calibration.json");
  nlohmann::json calibration = nlohmann::json::parse(in);
  for (auto& camera : calibration["cameras"]) {
    const double s = static_cast<double>(size) / camera["width"].get<int>();
    for (int r = 0; r < 2; ++r)
      for (int c = 0; c < 3; ++c)
        camera["K"][r][c] = camera["K"][r][c].get<double>() * s;
    // Pixel centres at integers: x' = s (x + 0.5) - 0.5.
    camera["K"][0][2] = camera["K"][0][2].get<double>() + 0.5 * s - 0.5;
    camera["K"][1][2] = camera["K"][1][2].get<double>() + 0.5 * s - 0.5;
    camera["width"] = size;
    camera["height"] = size;
    const std::string name = camera["name"];
    fs::create_directories(dir / "cameras" / name);
    fs::create_directories(dir / "backgrounds");
    cv::Mat plate = cv::imread((source / "backgrounds" / (name + ".png")).string());
    cv::resize(plate, plate, {size, size}, 0, 0, cv::INTER_CUBIC);
    cv::imwrite((dir / "backgrounds" / (name + ".png")).string(), plate);
    for (int f = 0; f < frames; ++f) {
      char file[32];
      std::snprintf(file, sizeof(file), "%06d.jpg", f);
      cv::Mat image = cv::imread((source / "cameras" / name / file).string());
      cv::resize(image, image, {size, size}, 0, 0, cv::INTER_CUBIC);
      cv::imwrite((dir / "cameras" / name / file).string(), image, {cv::IMWRITE_JPEG_QUALITY, 95});
    }
  }
  std::ofstream(dir / "calibration.json") << calibration.dump(2);
  std::printf("capture: 8 cameras x %d frames at %dx%d (the sample upscaled), flow %s, %d threads\n",
              frames, size, size, flow.c_str(), cv::getNumThreads());

  // Single-image figures (one core).
  {
    const Capture capture = OpenCapture(dir);
    FrameReader reader(capture);
    SilhouetteExtractor extractor(capture, reader);
    const cv::Mat a = reader.Frame(0, 0), b = reader.Frame(0, 1);
    const cv::Mat sil = extractor.Compute(0, 0);
    auto t0 = Clock::now();
    const Features features = DetectFeatures(a, sil, TrackOptions{}.features);
    auto t1 = Clock::now();
    const Features full = DetectFeatures(a, cv::Mat(), TrackOptions{}.features);
    auto t2 = Clock::now();
    FlowOptions flow_options;
    flow_options.backend = ParseFlowBackend(flow);
    const cv::Mat u = ComputeFlow(a, b, flow_options);
    auto t3 = Clock::now();
    std::printf("%-44s %8s %8s %8s\n", "one 1004x1004 image", "ours [s]", "ref [s]", "ratio");
    std::printf("%-44s %8.3f %8s %8s   (%d keypoints)\n", "SIFT inside the silhouette",
                Seconds(t0, t1), "", "", features.size());
    std::printf("%-44s %8.3f %8.3f %8.2f   (%d keypoints; ref: OpenCV SIFT, ANCHORS)\n",
                "SIFT whole image", Seconds(t1, t2), 0.36, Seconds(t1, t2) / 0.36, full.size());
    std::printf("%-44s %8.3f %8.3f %8.2f   (ref: DIS medium, ANCHORS)\n",
                ("flow " + flow + " whole image, one direction").c_str(), Seconds(t2, t3), 0.11,
                Seconds(t2, t3) / 0.11);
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
  std::printf("\n%-44s %8s %8s %8s\n", "per multi-view frame (8 cameras)", "ours [s]",
              "target", "ratio");
  for (const auto& [name, seconds] : stage_seconds)
    std::printf("%-44s %8.2f\n", name.c_str(), seconds / frames);
  std::printf("%-44s %8.2f %8.2f %8.2f   (paper: 180-300 s on a Pentium IV)\n", "total",
              total / frames, 5.0, total / frames / 5.0);
  std::printf("trajectories %d, 2D tracks %lld, correspondences %lld\n", result.trajectory_count,
              result.stats.tracks_2d, result.stats.correspondences);
  fs::remove_all(dir);
  return 0;
}

// meshcap_silhouette_bench: silhouettes per second at 1004x1004 (the paper's resolution; sample
// frames upscaled), next to OpenCV's MOG2 background subtractor on the same frames, and the
// visual hull's time per frame. Target: >= 50 silhouettes/s.
//
//   meshcap_silhouette_bench [CAPTURE] [--seconds S] [--json OUT.json]
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>
#include <string>
#include <vector>
#include <unistd.h>

#include "io/capture.h"
#include "io/frame_reader.h"
#include "scaled_capture.h"
#include "silhouette/multiview.h"
#include "silhouette/silhouette.h"
#include "silhouette/visual_hull.h"

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Runs `work(i)` for at least `budget` seconds (and 5 times), after 3 untimed warm-up calls
// (first touch of the per-thread buffers); returns calls per second.
template <typename F>
double Rate(double budget, F&& work) {
  for (int i = 0; i < 3; ++i) work(i);
  int calls = 0;
  const auto start = Clock::now();
  while (calls < 5 || Seconds(start) < budget) work(calls++);
  return calls / Seconds(start);
}

}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  fs::path root = fs::path(MESHCAP_SOURCE_DIR) / "blend_samples" / "cesium_walk";
  double budget = 3.0;
  std::string json_path;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seconds") && i + 1 < argc) budget = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--json") && i + 1 < argc) json_path = argv[++i];
    else root = argv[i];
  }
  const meshcap::Capture capture = meshcap::OpenCapture(root, {.trim = true});
  meshcap::FrameReader reader(capture);
  const int frames = std::min(capture.frame_count, 12);
  const cv::Size size(1004, 1004);

  // Camera 0's frames and plate, upscaled as a 1004-pixel camera would see them.
  std::vector<cv::Mat> big;
  for (int f = 0; f < frames; ++f) {
    cv::Mat frame;
    cv::resize(reader.Frame(0, f), frame, size, 0, 0, cv::INTER_LINEAR);
    big.push_back(frame);
  }
  cv::Mat plate;
  if (reader.HasBackground(0)) cv::resize(reader.Background(0), plate, size, 0, 0, cv::INTER_LINEAR);
  else plate = meshcap::TemporalMedian(big, {}, {});

  const meshcap::SilhouetteOptions options;
  const auto model_start = Clock::now();
  const meshcap::BackgroundModel model = meshcap::MakeBackgroundModel(plate, options);
  const double model_ms = 1000 * Seconds(model_start);

  std::printf("MeshCap silhouettes at %dx%d (camera %s, %d frames of %s upscaled), %d threads\n",
              size.width, size.height, capture.cameras[0].name.c_str(), frames,
              root.filename().c_str(), cv::getNumThreads());
  std::printf("%-44s %10s %10s\n", "", "per second", "ms each");
  auto row = [](const char* name, double rate) {
    std::printf("%-44s %10.1f %10.2f\n", name, rate, 1000.0 / rate);
  };

  const double full = Rate(budget, [&](int i) {
    cv::Mat s = meshcap::ComputeSilhouette(big[i % frames], model, options);
    (void)s;
  });
  row("meshcap ComputeSilhouette (all stages)", full);
  const double classify = Rate(budget / 2, [&](int i) {
    cv::Mat s = meshcap::ClassifyPixels(big[i % frames], model, options);
  });
  row("  of which: ClassifyPixels", classify);
  const cv::Mat raw = meshcap::ClassifyPixels(big[0], model, options);
  const double clean = Rate(budget / 2, [&](int) { cv::Mat s = meshcap::CleanSilhouette(raw, options); });
  row("  of which: CleanSilhouette", clean);
  cv::Mat cleaned = meshcap::CleanSilhouette(raw, options);
  const double refine = Rate(budget / 2, [&](int) {
    cv::Mat m = cleaned.clone();
    meshcap::RefineBoundary(big[0], model, options, &m);
  });
  row("  of which: RefineBoundary (incl. a copy)", refine);

  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const double single = Rate(budget, [&](int i) {
    cv::Mat s = meshcap::ComputeSilhouette(big[i % frames], model, options);
  });
  row("meshcap ComputeSilhouette, 1 thread", single);
  cv::setNumThreads(threads);

  // The peer: OpenCV's Gaussian-mixture subtractor with its shadow detection, learning the same
  // frames (its model update is part of every call).
  cv::Ptr<cv::BackgroundSubtractorMOG2> mog2 = cv::createBackgroundSubtractorMOG2(500, 16, true);
  cv::Mat fg;
  mog2->apply(plate, fg, 1.0);
  const double peer = Rate(budget, [&](int i) { mog2->apply(big[i % frames], fg, 0.0); });
  row("OpenCV BackgroundSubtractorMOG2::apply", peer);
  std::printf("background model (plate blur + reciprocals): %.1f ms once per camera\n", model_ms);
  std::printf("ratio meshcap / MOG2: %.2fx   target >= 50 silhouettes/s: %s (%.1f)\n",
              full / peer, full >= 50 ? "met" : "NOT met", full);

  // Quality at this size: against the exact masks, enlarged the same way as the frames.
  const std::filesystem::path truth_dir = root / "ground_truth" / "masks" / capture.cameras[0].name;
  if (fs::is_directory(truth_dir)) {
    double sum = 0;
    for (int f = 0; f < frames; ++f) {
      char file[32];
      std::snprintf(file, sizeof(file), "%06d.png", f);
      cv::Mat truth = cv::imread((truth_dir / file).string(), cv::IMREAD_GRAYSCALE), big_truth;
      cv::resize(truth, big_truth, size, 0, 0, cv::INTER_LINEAR);
      sum += meshcap::MaskIoU(meshcap::ComputeSilhouette(big[f], model, options), big_truth > 127);
    }
    std::printf("mean IoU at %dx%d vs the enlarged exact masks (camera %s): %.4f\n", size.width,
                size.height, capture.cameras[0].name.c_str(), sum / frames);
  }
  nlohmann::json out = {{"width", size.width}, {"height", size.height},
                        {"threads", threads}, {"per_second", full},
                        {"classify_per_second", classify}, {"clean_per_second", clean},
                        {"refine_per_second", refine}, {"per_second_one_thread", single},
                        {"mog2_per_second", peer}, {"background_model_ms", model_ms},
                        {"target_per_second", 50.0}};

  // Visual hull of frame 0 at the sample's own resolution.
  meshcap::SilhouetteExtractor extractor(capture, reader);
  std::vector<cv::Mat> silhouettes;
  for (int c = 0; c < reader.camera_count(); ++c) silhouettes.push_back(extractor.Compute(c, 0));
  for (double voxel : {0.02, 0.01, 0.005}) {
    meshcap::VisualHullOptions hull_options;
    hull_options.voxel_size = voxel;
    meshcap::VisualHull hull;
    const double rate = Rate(budget / 3, [&](int) {
      hull = meshcap::CarveVisualHull(capture.calibration.cameras, silhouettes, hull_options);
    });
    std::printf("visual hull, %d cameras at %dx%d, %.3f m voxels: %7.1f ms (%lld voxels, %ld "
                "triangles)\n",
                reader.camera_count(), capture.calibration.cameras[0].width,
                capture.calibration.cameras[0].height, voxel, 1000 / rate,
                static_cast<long long>(hull.occupied), static_cast<long>(hull.F.rows()));
    out["visual_hull_ms"][std::to_string(voxel)] = 1000 / rate;
  }
  // Multi-view recovery of one frame's 8 silhouettes (frame 18: a foot is lifted), at the
  // sample's size and upscaled to 1004 (cameras scaled to match), from the colour silhouettes.
  {
    meshcap::SilhouetteOptions colour_only;
    colour_only.multiview_depth = 0;
    meshcap::SilhouetteExtractor colour(capture, reader, colour_only);
    const int frame = std::min(18, capture.frame_count - 1);
    std::vector<cv::Mat> small;
    for (int c = 0; c < reader.camera_count(); ++c) small.push_back(colour.Compute(c, frame));
    for (int side : {capture.calibration.cameras[0].width, size.width}) {
      std::vector<meshcap::Camera> cameras = capture.calibration.cameras;
      std::vector<cv::Mat> masks;
      for (size_t c = 0; c < cameras.size(); ++c) {
        const double scale = side / double(cameras[c].width);
        cameras[c] = cameras[c].Scaled(
            scale, side, static_cast<int>(std::lround(cameras[c].height * scale)));
        cv::Mat big_mask;
        cv::resize(small[c], big_mask, cv::Size(cameras[c].width, cameras[c].height), 0, 0,
                   cv::INTER_NEAREST);
        masks.push_back(big_mask);
      }
      int added = 0;
      const double rate = Rate(budget / 3, [&](int) {
        std::vector<cv::Mat> work;
        for (const cv::Mat& m : masks) work.push_back(m.clone());
        added = 0;
        for (int n : meshcap::RecoverFromOtherViews(cameras, std::vector<bool>(cameras.size(), true),
                                                    meshcap::SilhouetteOptions{}, &work))
          added += n;
      });
      const double ms = 1000 / rate;
      std::printf("multi-view recovery, %zu cameras at %dx%d: %7.1f ms per frame (%d pixels "
                  "added)\n",
                  cameras.size(), cameras[0].width, cameras[0].height, ms, added);
      out["multiview_recovery_ms"][std::to_string(side)] = ms;
    }
  }

  // Whole frames as a run computes them: every camera of a 1004-pixel copy of the capture, a
  // frame's colour silhouettes in parallel, then the recovery; frames decoded beforehand (the
  // reader's cache holds them), the same frames with the recovery off, side by side.
  {
    const fs::path dir =
        fs::temp_directory_path() / ("meshcap_silhouette_bench_" + std::to_string(getpid()));
    struct Remove {
      fs::path dir;
      ~Remove() { fs::remove_all(dir); }
    } remove{dir};
    meshcap::bench::WriteScaledCapture(root, dir, {.size = size.width, .frames = frames,
                                                   .copy_scan = false});
    const meshcap::Capture big_capture = meshcap::OpenCapture(dir, {.trim = true});
    meshcap::FrameReader big_reader(big_capture);
    const int cameras = big_reader.camera_count();
    for (int f = 0; f < frames; ++f)
      for (int c = 0; c < cameras; ++c) big_reader.Frame(c, f);
    // Silhouettes per second over whole passes through the frames, fresh extractor each pass.
    const auto whole_frames = [&](const meshcap::SilhouetteOptions& whole) {
      int passes = 0;
      double seconds = 0;
      const auto start = Clock::now();
      do {
        meshcap::SilhouetteExtractor extractor(big_capture, big_reader, whole);
        for (int c = 0; c < cameras; ++c) extractor.Background(c);  // once per camera, not timed
        const auto pass = Clock::now();
        for (int f = 0; f < frames; ++f) extractor.ComputeFrame(f);
        seconds += Seconds(pass);
        ++passes;
      } while (Seconds(start) < budget);
      return passes * frames * cameras / seconds;
    };
    meshcap::SilhouetteOptions colour_alone;
    colour_alone.multiview_depth = 0;
    const double without = whole_frames(colour_alone), with = whole_frames({});
    std::printf("whole frames, %d cameras at %dx%d, %d frames: %.1f silhouettes/s without the "
                "recovery, %.1f with it (%.2fx)\n",
                cameras, size.width, size.height, frames, without, with, with / without);
    std::printf("silhouettes per second at %dx%d with the recovery: %.1f   target >= 50: %s\n",
                size.width, size.height, with, with >= 50 ? "met" : "NOT met");
    out["per_second_without_recovery"] = without;
    out["per_second_with_recovery"] = with;
  }
  if (!json_path.empty()) {
    std::ofstream file(json_path);
    if (!file) {
      std::fprintf(stderr, "meshcap_silhouette_bench: %s: cannot write\n", json_path.c_str());
      return 2;
    }
    file << out.dump(2) << "\n";
  }
  return 0;
}

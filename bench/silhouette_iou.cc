// meshcap_silhouette_iou: mean IoU of our silhouettes against a capture's exact masks
// (ground_truth/masks/<camera>/<frame>.png), per camera, with the clean plates and with the
// background estimated from the video (plates ignored). Targets (issue 3): >= 0.97 in every
// camera with plates, >= 0.90 with the estimate.
//
//   meshcap_silhouette_iou [CAPTURE] [--plates-only | --estimated-only] [--dump DIR]
//                          [--set NAME=VALUE ...] [--hull [--hull-slack PX]
//                          [--hull-footprint F]] [--breakdown]
//
// --hull also carves the visual hull (1 cm voxels) of every third frame from the silhouettes with
// plates and prints the share of ground_truth/vertices.npy within a voxel of it and its volume
// over the true mesh's (scan.obj's faces), for max_misses 0 and 1 (targets: 99 %, within 40 %).
// --breakdown prints, per camera, where the wrong pixels are (see Breakdown).
// --dump writes DIR/<mode>/<camera>_<frame>.png: green = both, red = ours only (too wide),
// blue = truth only (missed), over the frame darkened. --set overrides a SilhouetteOptions field
// (e.g. --set boundary_alpha=0.55), to try parameters without rebuilding.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "io/capture.h"
#include "io/frame_reader.h"
#include "io/npy.h"
#include "mesh/mesh_io.h"
#include "silhouette/silhouette.h"
#include "silhouette/visual_hull.h"

namespace {

namespace fs = std::filesystem;

bool SetOption(meshcap::SilhouetteOptions* o, const std::string& assignment) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos) return false;
  const std::string name = assignment.substr(0, eq);
  const double v = std::atof(assignment.c_str() + eq + 1);
  std::map<std::string, double*> doubles = {
      {"blur_sigma", &o->blur_sigma},
      {"min_difference", &o->min_difference},
      {"chroma_threshold", &o->chroma_threshold},
      {"averaged_chroma_threshold", &o->averaged_chroma_threshold},
      {"shadow_min_brightness", &o->shadow_min_brightness},
      {"highlight_max_brightness", &o->highlight_max_brightness},
      {"boundary_alpha", &o->boundary_alpha},
      {"outline_sigma", &o->outline_sigma},
      {"outline_level", &o->outline_level},
      {"min_component_fraction", &o->min_component_fraction},
      {"min_component_area", &o->min_component_area},
      {"max_hole_fraction", &o->max_hole_fraction},
      {"background_quantile", &o->background_quantile},
      {"background_min_free", &o->background_min_free},
      {"multiview_depth", &o->multiview_depth},
      {"multiview_band", &o->multiview_band},
  };
  std::map<std::string, int*> ints = {
      {"boundary_band", &o->boundary_band},
      {"boundary_window", &o->boundary_window},
      {"open_radius", &o->open_radius},
      {"close_radius", &o->close_radius},
      {"background_samples", &o->background_samples},
      {"background_refine_passes", &o->background_refine_passes},
      {"background_refine_dilation", &o->background_refine_dilation},
  };
  if (auto it = doubles.find(name); it != doubles.end()) *it->second = v;
  else if (auto jt = ints.find(name); jt != ints.end()) *jt->second = static_cast<int>(v);
  else return false;
  return true;
}

cv::Mat Overlay(const cv::Mat& frame, const cv::Mat& ours, const cv::Mat& truth) {
  cv::Mat out = frame * 0.5;
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      const bool a = ours.at<uchar>(y, x) != 0, b = truth.at<uchar>(y, x) != 0;
      cv::Vec3b& p = out.at<cv::Vec3b>(y, x);
      if (a && b) p = cv::Vec3b(p[0], 160, p[2]);
      else if (a) p = cv::Vec3b(0, 0, 255);
      else if (b) p = cv::Vec3b(255, 0, 0);
    }
  cv::Mat big;
  cv::resize(out, big, cv::Size(), 3, 3, cv::INTER_NEAREST);  // to see single pixels
  return big;
}

// Where the wrong pixels are: false positives (ours only) by their distance to the true
// silhouette, false negatives (truth only) by their distance to the true background, each also
// split by whether the raw colour test already had them wrong (colour model) or the clean-up and
// outline refinement made them wrong, and by height in the subject's box (lowest fifth: feet and
// their shadows).
struct Breakdown {
  // [fp/fn][distance bucket 0: <= 1 px, 1: <= 3 px, 2: > 3 px]
  double count[2][3] = {};
  double raw_wrong[2] = {};  // of all fp / fn, how many the raw colour test had wrong
  double low[2] = {};        // in the lowest fifth of the true box
  int images = 0;
  void Add(const cv::Mat& ours, const cv::Mat& truth, const cv::Mat& raw) {
    cv::Mat dist_out, dist_in;
    cv::distanceTransform(~truth, dist_out, cv::DIST_L2, cv::DIST_MASK_PRECISE);  // to truth
    cv::distanceTransform(truth, dist_in, cv::DIST_L2, cv::DIST_MASK_PRECISE);    // to outside
    const cv::Rect box = cv::boundingRect(truth);
    const int low_row = box.y + box.height * 4 / 5;
    for (int y = 0; y < ours.rows; ++y)
      for (int x = 0; x < ours.cols; ++x) {
        const bool a = ours.at<uchar>(y, x) != 0, b = truth.at<uchar>(y, x) != 0;
        if (a == b) continue;
        const int kind = a ? 0 : 1;
        const float d = a ? dist_out.at<float>(y, x) : dist_in.at<float>(y, x);
        count[kind][d <= 1.5f ? 0 : d <= 3.5f ? 1 : 2] += 1;
        if ((raw.at<uchar>(y, x) != 0) != b) raw_wrong[kind] += 1;
        if (y >= low_row) low[kind] += 1;
      }
    ++images;
  }
  void Print(const char* name) const {
    const double n = std::max(images, 1);
    std::printf("%-8s FP %5.0f (<=1px %4.0f, 2-3px %4.0f, >3px %4.0f; raw %4.0f, low %4.0f)  "
                "FN %5.0f (<=1px %4.0f, 2-3px %4.0f, >3px %4.0f; raw %4.0f, low %4.0f)\n",
                name, (count[0][0] + count[0][1] + count[0][2]) / n, count[0][0] / n,
                count[0][1] / n, count[0][2] / n, raw_wrong[0] / n, low[0] / n,
                (count[1][0] + count[1][1] + count[1][2]) / n, count[1][0] / n, count[1][1] / n,
                count[1][2] / n, raw_wrong[1] / n, low[1] / n);
  }
};

void HullReport(const fs::path& root, const meshcap::SilhouetteOptions& options,
                const meshcap::VisualHullOptions& base_hull_options) {
  const meshcap::NpyArray npy = meshcap::ReadNpy(root / "ground_truth" / "vertices.npy");
  const std::vector<float> all = npy.ToFloat();
  const meshcap::TriangleMesh scan = meshcap::ReadTriangleMesh(root / "scan.obj");
  const size_t count = npy.shape[1];
  if (static_cast<size_t>(scan.V.rows()) != count) {
    std::fprintf(stderr, "scan.obj has %ld vertices, vertices.npy %zu: no hull report\n",
                 static_cast<long>(scan.V.rows()), count);
    return;
  }
  const meshcap::Capture capture = meshcap::OpenCapture(root, {.trim = true});
  meshcap::FrameReader reader(capture);
  meshcap::SilhouetteExtractor extractor(capture, reader, options);
  std::printf("Visual hull from the silhouettes with plates, 1 cm voxels, every third frame\n");
  for (int misses : {0, 1}) {
    double sum = 0, lo = 1, ratio_lo = 1e9, ratio_hi = 0;
    int n = 0;
    for (int f = 0; f < capture.frame_count; f += 3) {
      meshcap::VisualHullOptions hull_options = base_hull_options;
      hull_options.max_misses = misses;
      const meshcap::VisualHull hull = meshcap::CarveVisualHull(extractor, f, hull_options);
      Eigen::MatrixXd V(count, 3);
      for (size_t v = 0; v < count; ++v)
        for (int a = 0; a < 3; ++a) V(v, a) = all[(f * count + v) * 3 + a];
      int inside = 0;
      for (Eigen::Index v = 0; v < V.rows(); ++v)
        inside += hull.Contains(V.row(v).transpose(), hull_options.voxel_size);
      const double share = inside / static_cast<double>(count);
      const double ratio = hull.volume / std::abs(meshcap::SurfaceVolume(V, scan.F));
      sum += share;
      lo = std::min(lo, share);
      ratio_lo = std::min(ratio_lo, ratio);
      ratio_hi = std::max(ratio_hi, ratio);
      ++n;
    }
    std::printf("max_misses %d: vertices within a voxel mean %.1f %% (min %.1f %%), volume "
                "%.2f-%.2fx the true mesh's; target >= 99 %% and within 40 %%\n",
                misses, 100 * sum / n, 100 * lo, ratio_lo, ratio_hi);
  }
}

}  // namespace

int main(int argc, char** argv) {
  fs::path root = fs::path(MESHCAP_SOURCE_DIR) / "blend_samples" / "cesium_walk";
  bool plates = true, estimated = true, hull = false, breakdown = false;
  fs::path dump;
  meshcap::SilhouetteOptions options;
  meshcap::VisualHullOptions hull_options;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--plates-only")) estimated = false;
    else if (!std::strcmp(argv[i], "--estimated-only")) plates = false;
    else if (!std::strcmp(argv[i], "--dump") && i + 1 < argc) dump = argv[++i];
    else if (!std::strcmp(argv[i], "--hull")) hull = true;
    else if (!std::strcmp(argv[i], "--breakdown")) breakdown = true;
    else if (!std::strcmp(argv[i], "--hull-slack") && i + 1 < argc)
      hull_options.pixel_slack = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--hull-footprint") && i + 1 < argc)
      hull_options.footprint = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--set") && i + 1 < argc) {
      if (!SetOption(&options, argv[++i])) {
        std::fprintf(stderr, "--set %s: unknown option or missing '='\n", argv[i]);
        return 2;
      }
    } else if (argv[i][0] == '-') {
      std::fprintf(stderr, "unknown argument %s\n", argv[i]);
      return 2;
    } else root = argv[i];
  }
  std::string error;
  if (!options.Check(&error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 2;
  }
  if (!fs::is_directory(root / "ground_truth" / "masks")) {
    std::fprintf(stderr, "%s: no ground_truth/masks folder\n", root.c_str());
    return 2;
  }

  struct Mode {
    const char* name;
    bool use_plates;
    double target;
  };
  std::vector<Mode> modes;
  if (plates) modes.push_back({"plates", true, 0.97});
  if (estimated) modes.push_back({"estimated", false, 0.90});
  std::vector<std::vector<double>> results;
  std::vector<std::string> names;
  int frames = 0;
  for (const Mode& mode : modes) {
    const auto start = std::chrono::steady_clock::now();
    meshcap::Capture capture = meshcap::OpenCapture(root, {.trim = true});
    if (!mode.use_plates)
      for (meshcap::CameraSource& source : capture.cameras) source.background.reset();
    meshcap::FrameReader reader(capture);
    meshcap::SilhouetteExtractor extractor(capture, reader, options);
    frames = capture.frame_count;
    std::vector<double> iou(capture.cameras.size(), 0.0);
    names.clear();
    Breakdown total;
    std::vector<Breakdown> per_camera(capture.cameras.size());
    for (const meshcap::CameraSource& source : capture.cameras) names.push_back(source.name);
    if (!dump.empty()) fs::create_directories(dump / mode.name);
    // Frame by frame: the extractor computes a frame's cameras together (multi-view recovery).
    for (int f = 0; f < frames; ++f)
      for (size_t c = 0; c < capture.cameras.size(); ++c) {
        char file[32];
        std::snprintf(file, sizeof(file), "%06d.png", f);
        const fs::path truth_file = root / "ground_truth" / "masks" / capture.cameras[c].name / file;
        const cv::Mat truth = cv::imread(truth_file.string(), cv::IMREAD_GRAYSCALE);
        if (truth.empty()) {
          std::fprintf(stderr, "%s: cannot read the ground-truth mask (camera '%s', frame %d)\n",
                       truth_file.c_str(), capture.cameras[c].name.c_str(), f);
          return 1;
        }
        const cv::Mat ours = extractor.Compute(static_cast<int>(c), f);
        iou[c] += meshcap::MaskIoU(ours, truth > 127) / frames;
        if (breakdown) {
          const cv::Mat raw = meshcap::ClassifyPixels(reader.Frame(static_cast<int>(c), f),
                                                      extractor.Background(static_cast<int>(c)),
                                                      options);
          per_camera[c].Add(ours, truth > 127, raw);
          total.Add(ours, truth > 127, raw);
        }
        if (!dump.empty()) {
          char out[64];
          std::snprintf(out, sizeof(out), "%s_%06d.png", capture.cameras[c].name.c_str(), f);
          cv::imwrite((dump / mode.name / out).string(),
                      Overlay(reader.Frame(static_cast<int>(c), f), ours, truth > 127));
        }
      }
    if (breakdown) {
      std::printf("Wrong pixels per image, %s (mean over frames)\n", mode.name);
      for (size_t c = 0; c < names.size(); ++c) per_camera[c].Print(names[c].c_str());
    }
    if (breakdown) total.Print("all");
    results.push_back(iou);
    std::fprintf(stderr, "%s: %.1f s\n", mode.name,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }

  std::printf("Silhouette IoU vs %s/ground_truth/masks, mean over %d frames\n",
              root.filename().c_str(), frames);
  std::printf("%-8s", "camera");
  for (const Mode& mode : modes) std::printf(" %10s", mode.name);
  std::printf("\n");
  for (size_t c = 0; c < names.size(); ++c) {
    std::printf("%-8s", names[c].c_str());
    for (const auto& iou : results) std::printf(" %10.4f", iou[c]);
    std::printf("\n");
  }
  for (size_t m = 0; m < modes.size(); ++m) {
    double lo = 1, sum = 0;
    for (double v : results[m]) {
      lo = std::min(lo, v);
      sum += v;
    }
    const bool met = lo >= modes[m].target;
    std::printf("%-10s mean %.4f  min %.4f  target >= %.2f in every camera: %s\n", modes[m].name,
                sum / results[m].size(), lo, modes[m].target, met ? "met" : "NOT met");
  }
  if (hull) {
    if (!hull_options.Check(&error)) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return 2;
    }
    HullReport(root, options, hull_options);
  }
  return 0;
}

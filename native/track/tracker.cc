#include "track/tracker.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <exception>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <unordered_map>

#include "io/capture.h"
#include "io/frame_reader.h"
#include "io/npy.h"
#include "track/patch_align.h"
#include "track/triangulation.h"
#include "track/visibility.h"
#include "util/error.h"
#include "util/output_files.h"

namespace fs = std::filesystem;

namespace meshcap {
namespace {

// ------------------------------------------------------------------------------------------
// 2D tracks: one per correspondence, both pixels followed in their own cameras.

struct Side {
  std::vector<Eigen::Vector2f> after;   // after[i]: frame birth + i (after[0] = the SIFT pixel)
  std::vector<Eigen::Vector2f> before;  // before[i]: frame birth - 1 - i
};

struct Track2D {
  int birth = 0;  // processed-frame index where SIFT found the correspondence
  int pair = 0;   // index into the matched camera pairs; side 0 is the pair's first camera
  bool forward_alive = true;
  bool backward_alive = true;
  Side side[2];

  int First() const { return birth - static_cast<int>(side[0].before.size()); }
  int Last() const { return birth + static_cast<int>(side[0].after.size()) - 1; }
  const Eigen::Vector2f& At(int s, int t) const {
    return t >= birth ? side[s].after[t - birth] : side[s].before[birth - 1 - t];
  }
  Eigen::Vector2f& At(int s, int t) {
    return t >= birth ? side[s].after[t - birth] : side[s].before[birth - 1 - t];
  }
};

struct TrackState {
  int phase = 0;  // 0 forward sweep, 1 backward sweep, 2 done
  int step = 0;   // the next frame the sweep processes
  bool births_done = false;  // forward: the correspondences of `step` are already tracks
  long long features = 0;
  long long correspondences = 0;
  std::vector<Track2D> tracks;
};

constexpr char kStateMagic[8] = {'M', 'C', 'T', 'R', 'K', '2', 'D', '1'};

template <typename T>
void Put(std::ostream& out, const T& value) {
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}
template <typename T>
void Get(std::istream& in, T* value) {
  in.read(reinterpret_cast<char*>(value), sizeof(T));
}
void PutPoints(std::ostream& out, const std::vector<Eigen::Vector2f>& points) {
  Put(out, static_cast<int32_t>(points.size()));
  out.write(reinterpret_cast<const char*>(points.data()),
            static_cast<std::streamsize>(points.size() * sizeof(Eigen::Vector2f)));
}
bool GetPoints(std::istream& in, std::vector<Eigen::Vector2f>* points) {
  int32_t n = -1;
  Get(in, &n);
  if (!in || n < 0 || n > 1000000) return false;
  points->resize(n);
  in.read(reinterpret_cast<char*>(points->data()),
          static_cast<std::streamsize>(n * sizeof(Eigen::Vector2f)));
  return static_cast<bool>(in);
}

void SaveState(const fs::path& path, const std::string& key, const TrackState& state) {
  const fs::path tmp = Concat(path.string(), ".", getpid(), ".tmp");
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw Error("cannot write the tracking cache " + tmp.string());
    out.write(kStateMagic, sizeof(kStateMagic));
    Put(out, static_cast<int32_t>(key.size()));
    out.write(key.data(), static_cast<std::streamsize>(key.size()));
    Put(out, static_cast<int32_t>(state.phase));
    Put(out, static_cast<int32_t>(state.step));
    Put(out, static_cast<int32_t>(state.births_done));
    Put(out, static_cast<int64_t>(state.features));
    Put(out, static_cast<int64_t>(state.correspondences));
    Put(out, static_cast<int64_t>(state.tracks.size()));
    for (const Track2D& track : state.tracks) {
      Put(out, static_cast<int32_t>(track.birth));
      Put(out, static_cast<int32_t>(track.pair));
      Put(out, static_cast<uint8_t>(track.forward_alive));
      Put(out, static_cast<uint8_t>(track.backward_alive));
      for (const Side& side : track.side) {
        PutPoints(out, side.after);
        PutPoints(out, side.before);
      }
    }
    if (!out) throw Error("cannot write the tracking cache " + tmp.string());
  }
  fs::rename(tmp, path);
}

// False when the file is missing, unreadable or was written with another key.
bool LoadState(const fs::path& path, const std::string& key, TrackState* state) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  char magic[8];
  in.read(magic, sizeof(magic));
  int32_t key_size = -1;
  Get(in, &key_size);
  if (!in || !std::equal(magic, magic + 8, kStateMagic) || key_size < 0 || key_size > 1 << 20)
    return false;
  std::string stored(key_size, '\0');
  in.read(stored.data(), key_size);
  if (!in || stored != key) return false;
  int32_t phase, step, births_done;
  int64_t features, correspondences, count;
  Get(in, &phase), Get(in, &step), Get(in, &births_done);
  Get(in, &features), Get(in, &correspondences), Get(in, &count);
  if (!in || count < 0 || count > 100000000) return false;
  TrackState loaded;
  loaded.phase = phase, loaded.step = step, loaded.births_done = births_done != 0;
  loaded.features = features, loaded.correspondences = correspondences;
  loaded.tracks.resize(count);
  for (Track2D& track : loaded.tracks) {
    int32_t birth, pair;
    uint8_t forward, backward;
    Get(in, &birth), Get(in, &pair), Get(in, &forward), Get(in, &backward);
    track.birth = birth, track.pair = pair;
    track.forward_alive = forward != 0, track.backward_alive = backward != 0;
    for (Side& side : track.side)
      if (!GetPoints(in, &side.after) || !GetPoints(in, &side.before)) return false;
  }
  *state = std::move(loaded);
  return true;
}

// ------------------------------------------------------------------------------------------
// The capture's part of the cache keys: its contents, not where it lies, so a capture moved or
// copied with its project keeps its cache, while a re-rendered or edited one does not reuse a
// stale one. Hashed: calibration.json, the first and last frame (of a video its first MiB),
// plates and masks; every frame's size and 4 KiB from its middle.
std::string CaptureFingerprint(const Capture& capture) {
  uint64_t hash = 1469598103934665603ull;  // FNV-1a
  auto mix = [&](const void* data, size_t n) {
    const auto* bytes = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) hash = (hash ^ bytes[i]) * 1099511628211ull;
  };
  auto mix_value = [&](long long v) { mix(&v, sizeof v); };
  auto mix_size = [&](const fs::path& path) {
    std::error_code error;
    const auto size = fs::file_size(path, error);
    mix_value(error ? -1 : static_cast<long long>(size));
  };
  auto mix_file = [&](const fs::path& path, size_t limit) {
    mix_size(path);
    std::ifstream in(path, std::ios::binary);
    char chunk[1 << 16];
    for (size_t read = 0; in && read < limit; read += sizeof chunk) {
      in.read(chunk, static_cast<std::streamsize>(std::min(sizeof chunk, limit - read)));
      mix(chunk, static_cast<size_t>(in.gcount()));
    }
  };
  auto mix_middle = [&](const fs::path& path) {
    std::error_code error;
    const auto size = fs::file_size(path, error);
    mix_value(error ? -1 : static_cast<long long>(size));
    if (error) return;
    std::ifstream in(path, std::ios::binary);
    char block[4096];
    in.seekg(static_cast<std::streamoff>(size / 2));
    in.read(block, sizeof block);
    mix(block, static_cast<size_t>(in.gcount()));
  };
  constexpr size_t kWhole = size_t{64} << 20, kHead = size_t{1} << 20;
  mix_value(capture.frame_count);
  mix_file(capture.root / "calibration.json", kWhole);
  for (const CameraSource& source : capture.cameras) {
    mix(source.name.data(), source.name.size());
    if (source.kind == FrameSourceKind::kVideo) {
      mix_file(source.video, kHead);
    } else if (!source.frames.empty()) {
      mix_file(source.frames.front(), kWhole);
      mix_file(source.frames.back(), kWhole);
      // Every other frame by its size and a block from its middle: a re-rendered frame of an
      // uncompressed PNG sequence keeps its size.
      for (const fs::path& frame : source.frames) mix_middle(frame);
    }
    if (source.background) mix_file(*source.background, kWhole);
    for (const fs::path& mask : source.masks) mix_file(mask, kWhole);  // small
  }
  std::ostringstream key;
  key << "capture " << capture.frame_count << " frames, " << capture.cameras.size()
      << " cameras, " << std::hex << std::setw(16) << std::setfill('0') << hash;
  return key.str();
}

// Option fingerprints: the cache keys.

std::string SilhouetteKey(const SilhouetteOptions& o) {
  std::ostringstream s;
  s << std::setprecision(17) << "sil:" << o.blur_sigma << ',' << o.min_difference << ','
    << o.chroma_threshold << ',' << o.shadow_min_brightness << ',' << o.highlight_max_brightness
    << ',' << o.boundary_band << ',' << o.boundary_alpha << ',' << o.boundary_window << ','
    << o.outline_sigma << ',' << o.outline_level << ',' << o.open_radius << ',' << o.close_radius << ',' << o.scale_with_resolution << ','
    << o.min_component_fraction << ',' << o.min_component_area << ',' << o.max_hole_fraction
    << ',' << o.min_silhouette_area << ',' << o.background_samples << ','
    << o.background_refine_passes << ',' << o.background_refine_dilation << ','
    << o.background_quantile << ',' << o.background_min_free << ','
    << o.averaged_chroma_threshold << ",mv:" << o.multiview_depth << ',' << o.multiview_band;
  return s.str();
}

std::string FeatureKey(const FeatureOptions& o) {
  std::ostringstream s;
  s << std::setprecision(17) << "sift:" << o.max_features << ',' << o.octave_layers << ','
    << o.contrast_threshold << ',' << o.edge_threshold << ',' << o.sigma << ','
    << o.mask_dilation_px << ",corners:" << o.corners << ',' << o.corner_quality << ','
    << o.corner_min_distance_px << ',' << o.corner_size_px << ',' << o.corner_margin_px
    << ",bias:" << SiftLocationBias().x() << ',' << SiftLocationBias().y();
  return s.str();
}

std::string TrackingKey(const TrackOptions& o, int frame_begin, int frame_end) {
  const FlowOptions& f = o.flow;
  std::ostringstream s;
  s << std::setprecision(17) << "match:" << o.matching.ratio << ',' << o.matching.mutual << ','
    << o.matching.max_epipolar_px << ',' << o.matching.max_pair_angle_deg << ','
    << o.matching.guided << ";flow:"
    << FlowBackendName(f.backend) << ',' << f.alpha << ',' << f.gamma << ',' << f.eta << ','
    << f.min_size << ',' << f.outer_iterations << ',' << f.inner_iterations << ','
    << f.sor_iterations << ',' << f.omega << ',' << f.epsilon << ',' << f.sigma << ',' << f.zeta
    << ',' << f.edge_kappa << ',' << f.median_size << ',' << f.dis_preset << ','
    << f.dis_finest_scale << ',' << f.dis_patch_size << ',' << f.dis_patch_stride << ','
    << f.dis_gradient_iterations << ',' << f.dis_refinement_iterations << ','
    << f.dis_refinement_alpha << ',' << f.dis_refinement_delta << ',' << f.dis_refinement_gamma
    << ',' << f.fast_brox_warps << ',' << f.fast_brox_sor_iterations << ','
    << f.fast_brox_coarse_sor_iterations << ',' << f.fast_brox_coarsest << ',' << f.fast_brox_alpha
    << ',' << f.fast_brox_eta << ',' << f.fast_brox_omega << ',' << f.fast_brox_colour
    << ";valid:" << o.flow_validity.max_fb_error << ',' << o.flow_validity.max_warp_error
    << ";track:" << o.duplicate_px << ',' << o.snap_to_redetections << ',' << o.flow_margin_px
    << ',' << o.visibility_slack_m << ',' << o.flow_subject_only
    << ";patch:" << o.patch_refine << ',' << o.patch_anchor << ',' << o.patch.radius << ','
    << o.patch.iterations << ',' << o.patch.max_shift_px << ',' << o.patch.min_texture << ','
    << o.patch.max_rms << ',' << o.patch.min_mask_fraction << ',' << o.patch_sigma
    << ";frames:" << frame_begin << ',' << frame_end;
  return s.str();
}

constexpr char kCacheFormat[] = "meshcap.track_cache.v1";

// The cache folder's parts and their keys (cache.json). A part whose key changed is emptied.
class TrackCache {
 public:
  TrackCache(fs::path dir, const std::string& capture_key, const std::string& silhouette_key,
             const std::string& feature_key, const std::string& tracking_key)
      : dir_(std::move(dir)) {
    if (dir_.empty()) return;
    fs::create_directories(dir_);
    nlohmann::json stored;
    if (std::ifstream in(dir_ / "cache.json"); in) {
      try {
        in >> stored;
      } catch (const std::exception&) {
        stored = nlohmann::json::object();
      }
    }
    auto stale = [&](const char* name, const std::string& key) {
      return !stored.is_object() || !stored.contains(name) || stored[name] != key;
    };
    // The format names the algorithm's version too: bump it when results would change.
    const std::string sil = std::string(kCacheFormat) + "|" + capture_key + "|" + silhouette_key;
    const std::string feat = sil + "|" + feature_key;
    const std::string track = feat + "|" + tracking_key;
    if (stale("silhouettes", sil)) fs::remove_all(dir_ / "silhouettes");
    if (stale("features", feat)) fs::remove_all(dir_ / "features");
    if (stale("tracks", track)) fs::remove(dir_ / "state.bin");
    tracking_key_ = track;
    nlohmann::json keys = {{"format", kCacheFormat},
                           {"silhouettes", sil},
                           {"features", feat},
                           {"tracks", track}};
    // Whole or not at all: a torn cache.json would read as stale and discard every stage.
    WriteFileAtomically(dir_ / "cache.json", keys.dump(2) + "\n");
  }

  bool enabled() const { return !dir_.empty(); }
  const fs::path& dir() const { return dir_; }
  fs::path StatePath() const { return dir_ / "state.bin"; }
  const std::string& tracking_key() const { return tracking_key_; }

 private:
  fs::path dir_;
  std::string tracking_key_;
};

// Silhouettes, kept PNG-encoded in memory (a few kB each, so every frame of every camera fits)
// and, with a cache, on disk. Thread-safe.
class SilhouetteStore {
 public:
  SilhouetteStore(SilhouetteExtractor& extractor, const Capture& capture, const TrackCache& cache)
      : extractor_(extractor), capture_(capture), cache_(cache) {}

  cv::Mat Get(int camera, int frame) {
    const long long key = static_cast<long long>(camera) * 100000000LL + frame;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = encoded_.find(key);
      if (it != encoded_.end()) return cv::imdecode(it->second, cv::IMREAD_GRAYSCALE);
    }
    cv::Mat mask;
    fs::path path;
    if (cache_.enabled()) {
      path = cache_.dir() / "silhouettes" / capture_.cameras[camera].name /
             (std::to_string(frame) + ".png");
      std::string problem;
      if (fs::exists(path)) mask = DecodeImageFile(path, cv::IMREAD_GRAYSCALE, &problem);
    }
    if (mask.empty()) {
      mask = extractor_.Compute(camera, frame);
      if (!path.empty()) {
        fs::create_directories(path.parent_path());
        const fs::path tmp = Concat(path.string(), ".", getpid(), ".tmp.png");
        cv::imwrite(tmp.string(), mask);
        fs::rename(tmp, path);
      }
    }
    std::vector<uchar> bytes;
    cv::imencode(".png", mask, bytes);
    std::lock_guard<std::mutex> lock(mutex_);
    encoded_[key] = std::move(bytes);
    return mask;
  }

  // The extractor computes a frame's cameras together on the first call, in parallel unless
  // that call is itself inside a parallel loop (OpenCV runs nested loops serially): callers
  // about to read a frame from a loop over cameras prefetch it first.
  void Prefetch(int frame) { Get(0, frame); }

 private:
  SilhouetteExtractor& extractor_;
  const Capture& capture_;
  const TrackCache& cache_;
  std::mutex mutex_;
  std::unordered_map<long long, std::vector<uchar>> encoded_;
};

// Runs fn(i) for i in [0, n) on OpenCV's thread pool (or serially); the first exception thrown
// by any call is rethrown here, after every call has finished.
void ParallelFor(int n, int threads, const std::function<void(int)>& fn) {
  std::vector<std::exception_ptr> errors(n);
  auto body = [&](int i) {
    try {
      fn(i);
    } catch (...) {
      errors[i] = std::current_exception();
    }
  };
  if (threads == 1 || n <= 1) {
    for (int i = 0; i < n; ++i) body(i);
  } else {
    cv::parallel_for_(
        cv::Range(0, n),
        [&](const cv::Range& range) {
          for (int i = range.start; i < range.end; ++i) body(i);
        },
        n);
  }
  // Cancellation wins over other errors so that callers see Cancelled.
  for (const auto& error : errors) {
    if (!error) continue;
    try {
      std::rethrow_exception(error);
    } catch (const Cancelled&) {
      throw;
    } catch (...) {
    }
  }
  for (const auto& error : errors)
    if (error) std::rethrow_exception(error);
}

// Bilinear sample of a CV_32FC2 field at a sub-pixel position, clamped to the border.
Eigen::Vector2f SampleFlow(const cv::Mat& flow, float x, float y) {
  x = std::clamp(x, 0.0f, static_cast<float>(flow.cols - 1));
  y = std::clamp(y, 0.0f, static_cast<float>(flow.rows - 1));
  const int x0 = std::min(static_cast<int>(x), flow.cols - 2 < 0 ? 0 : flow.cols - 2);
  const int y0 = std::min(static_cast<int>(y), flow.rows - 2 < 0 ? 0 : flow.rows - 2);
  const int x1 = std::min(x0 + 1, flow.cols - 1), y1 = std::min(y0 + 1, flow.rows - 1);
  const float fx = x - x0, fy = y - y0;
  const cv::Vec2f a = flow.at<cv::Vec2f>(y0, x0), b = flow.at<cv::Vec2f>(y0, x1);
  const cv::Vec2f c = flow.at<cv::Vec2f>(y1, x0), d = flow.at<cv::Vec2f>(y1, x1);
  const cv::Vec2f v = (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
  return {v[0], v[1]};
}

bool InsideMask(const cv::Mat& mask, const Eigen::Vector2f& p) {
  const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
  return x >= 0 && y >= 0 && x < mask.cols && y < mask.rows && mask.at<uint8_t>(y, x) != 0;
}

constexpr float kLost = NAN;

// ------------------------------------------------------------------------------------------

class Tracker {
 public:
  Tracker(const Capture& capture, const TrackOptions& options, const TrackRunOptions& run,
          const ProgressCallback& progress)
      : capture_(capture),
        options_(options),
        cameras_(capture.calibration.cameras),
        reader_(capture, {.cache_bytes = static_cast<size_t>(options.frame_cache_mib) << 20}),
        extractor_(capture, reader_, options.silhouettes),
        reporter_(progress) {
    frame_begin_ = run.frame_begin;
    frame_count_ = run.frame_end - run.frame_begin;
    pairs_ = MatchingPairs(cameras_, options.matching);
    const std::string capture_key = CaptureFingerprint(capture);
    cache_ = std::make_unique<TrackCache>(run.cache_dir, capture_key,
                                          SilhouetteKey(options.silhouettes),
                                          FeatureKey(options.features),
                                          TrackingKey(options, run.frame_begin, run.frame_end));
    silhouettes_ = std::make_unique<SilhouetteStore>(extractor_, capture_, *cache_);
    templates_.resize(cameras_.size());
  }

  TrackResult Run();

 private:
  int K() const { return static_cast<int>(cameras_.size()); }
  int CaptureFrame(int t) const { return frame_begin_ + t; }
  int Threads() const { return options_.threads; }

  Features GetFeatures(int camera, int t);
  void Births(int t, const std::vector<Features>& features);
  // The correspondence's point has the visual hull in front of it towards camera a or b
  // (TrackOptions::visibility_slack_m).
  bool HiddenByHull(const Eigen::Vector2f& pa, int a, const Eigen::Vector2f& pb, int b,
                    const std::vector<cv::Mat>& masks) const;
  // Moves the pixels `from` of camera `camera` from processed frame a to b (b = a +- 1) with the
  // flow a -> b; lost pixels become NaN.
  // who[i] = (track, side) of from[i] (for the anchor templates).
  void Propagate(int camera, int a, int b, const std::vector<Eigen::Vector2f>& from,
                 const std::vector<std::pair<int, int>>& who, std::vector<Eigen::Vector2f>* to);
  const PatchTemplate& AnchorTemplate(int camera, int track, int side);
  void ForwardSweep();
  void BackwardSweep();
  void Checkpoint() {
    if (cache_->enabled()) SaveState(cache_->StatePath(), cache_->tracking_key(), state_);
  }
  TrackResult Build3D();
  // TrackOptions::cross_view_refine on a copy of the 2D tracks (the cache keeps the flow's).
  void RefineCrossView(std::vector<Track2D>* tracks, TrackResult::Stats* stats);
  void Report(const std::string& stage, int camera, int t, double fraction) {
    reporter_.Report({stage, camera >= 0 ? cameras_[camera].name : std::string(),
                      t >= 0 ? CaptureFrame(t) : -1, fraction});
  }

  const Capture& capture_;
  const TrackOptions& options_;
  const std::vector<Camera>& cameras_;
  FrameReader reader_;
  SilhouetteExtractor extractor_;
  ProgressReporter reporter_;
  int frame_begin_ = 0;
  int frame_count_ = 0;
  std::vector<std::pair<int, int>> pairs_;
  std::unique_ptr<TrackCache> cache_;
  std::unique_ptr<SilhouetteStore> silhouettes_;
  TrackState state_;
  bool resumed_ = false;
  // Per camera: (track * 2 + side) -> the window at the track's birth; each camera's map is
  // touched only by the thread working on that camera.
  std::vector<std::unordered_map<long long, PatchTemplate>> templates_;
  // Counts of this run's sweeps (a resumed part is not counted), for TrackResult::Stats.
  std::atomic<long long> flow_steps_{0}, patch_refined_{0}, anchor_refined_{0};
};

Features Tracker::GetFeatures(int camera, int t) {
  fs::path path;
  if (cache_->enabled()) {
    path = cache_->dir() / "features" / cameras_[camera].name /
           (std::to_string(CaptureFrame(t)) + ".bin");
    if (fs::exists(path)) {
      try {
        return ReadFeatures(path.string());
      } catch (const std::invalid_argument&) {
        // A file cut short by a cancelled run: compute it again.
      }
    }
  }
  const cv::Mat silhouette = silhouettes_->Get(camera, CaptureFrame(t));
  Features features = DetectFeatures(reader_.Frame(camera, CaptureFrame(t)), silhouette,
                                     options_.features);
  if (!path.empty()) {
    fs::create_directories(path.parent_path());
    const fs::path tmp = Concat(path.string(), ".", getpid(), ".tmp");
    WriteFeatures(tmp.string(), features);
    fs::rename(tmp, path);
  }
  return features;
}

bool Tracker::HiddenByHull(const Eigen::Vector2f& pa, int a, const Eigen::Vector2f& pb, int b,
                           const std::vector<cv::Mat>& masks) const {
  const RayIntersection x =
      IntersectPixels(cameras_[a], pa.cast<double>(), cameras_[b], pb.cast<double>());
  if (!x.valid) return false;  // T_CONF decides
  const double slack = options_.visibility_slack_m, step = 0.005, reach = 2.0;
  return HullInFront(x.point, cameras_[a], cameras_, masks, slack, reach, step) ||
         HullInFront(x.point, cameras_[b], cameras_, masks, slack, reach, step);
}

void Tracker::Births(int t, const std::vector<Features>& features) {
  const int pair_count = static_cast<int>(pairs_.size());
  std::vector<std::vector<FeatureMatch>> matches(pair_count);
  std::vector<cv::Mat> masks;
  if (options_.visibility_slack_m > 0)
    for (int k = 0; k < K(); ++k) masks.push_back(silhouettes_->Get(k, CaptureFrame(t)));
  ParallelFor(pair_count, Threads(), [&](int p) {
    reporter_.ThrowIfCancelled();
    const auto [a, b] = pairs_[p];
    matches[p] = MatchFeatures(features[a], cameras_[a], features[b], cameras_[b],
                               options_.matching);
    if (!masks.empty())
      std::erase_if(matches[p], [&](const FeatureMatch& m) {
        return HiddenByHull(features[a].points[m.index_a], a, features[b].points[m.index_b], b,
                            masks);
      });
  });

  // Alive tracks at t, per pair, hashed by their first pixel.
  const double cell = std::max(options_.duplicate_px, 1e-3);
  auto cell_key = [&](const Eigen::Vector2f& p, int dx, int dy) {
    const long long x = static_cast<long long>(std::floor(p.x() / cell)) + dx;
    const long long y = static_cast<long long>(std::floor(p.y() / cell)) + dy;
    return (x + 1000000) * 2000003LL + (y + 1000000);
  };
  std::vector<std::unordered_map<long long, std::vector<int>>> grids(pair_count);
  for (int i = 0; i < static_cast<int>(state_.tracks.size()); ++i) {
    const Track2D& track = state_.tracks[i];
    if (track.forward_alive && track.birth <= t && track.Last() == t)
      grids[track.pair][cell_key(track.At(0, t), 0, 0)].push_back(i);
  }
  const float limit = static_cast<float>(options_.duplicate_px);
  for (int p = 0; p < pair_count; ++p) {
    const auto [a, b] = pairs_[p];
    for (const FeatureMatch& match : matches[p]) {
      ++state_.correspondences;
      const Eigen::Vector2f pa = features[a].points[match.index_a];
      const Eigen::Vector2f pb = features[b].points[match.index_b];
      int found = -1;
      float best = INFINITY;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          auto it = grids[p].find(cell_key(pa, dx, dy));
          if (it == grids[p].end()) continue;
          for (int i : it->second) {
            const Track2D& track = state_.tracks[i];
            const float da = (track.At(0, t) - pa).norm(), db = (track.At(1, t) - pb).norm();
            if (da <= limit && db <= limit && da + db < best) best = da + db, found = i;
          }
        }
      }
      if (found >= 0) {
        if (options_.snap_to_redetections) {
          Track2D& track = state_.tracks[found];
          track.side[0].after.back() = pa;
          track.side[1].after.back() = pb;
        }
        continue;
      }
      Track2D track;
      track.birth = t;
      track.pair = p;
      track.side[0].after.push_back(pa);
      track.side[1].after.push_back(pb);
      grids[p][cell_key(pa, 0, 0)].push_back(static_cast<int>(state_.tracks.size()));
      state_.tracks.push_back(std::move(track));
    }
  }
}

const PatchTemplate& Tracker::AnchorTemplate(int camera, int track_index, int side) {
  auto& map = templates_[camera];
  const long long key = track_index * 2LL + side;
  auto it = map.find(key);
  if (it != map.end()) return it->second;
  const Track2D& track = state_.tracks[track_index];
  const Eigen::Vector2f pixel = track.side[side].after.front();
  const cv::Mat image = reader_.Frame(camera, CaptureFrame(track.birth));
  const cv::Mat sil = silhouettes_->Get(camera, CaptureFrame(track.birth));
  // A crop wide enough for the window, its gradients and the smoothing kernel.
  const int m = options_.patch.radius + 3 + static_cast<int>(std::ceil(3 * options_.patch_sigma));
  const int x0 = static_cast<int>(std::floor(pixel.x())) - m;
  const int y0 = static_cast<int>(std::floor(pixel.y())) - m;
  const cv::Rect box =
      cv::Rect(x0, y0, 2 * m + 2, 2 * m + 2) & cv::Rect(0, 0, image.cols, image.rows);
  PatchTemplate patch;
  if (box.area() > 0) {
    const Eigen::Vector2f origin(static_cast<float>(box.x), static_cast<float>(box.y));
    patch = MakePatchTemplate(AlignmentImage(image(box).clone(), options_.patch_sigma),
                              sil(box).clone(), pixel - origin, options_.patch);
  }
  return map.emplace(key, std::move(patch)).first->second;
}

void Tracker::Propagate(int camera, int a, int b, const std::vector<Eigen::Vector2f>& from,
                        const std::vector<std::pair<int, int>>& who,
                        std::vector<Eigen::Vector2f>* to) {
  to->assign(from.size(), Eigen::Vector2f(kLost, kLost));
  if (from.empty()) return;
  const cv::Mat image_a = reader_.Frame(camera, CaptureFrame(a));
  const cv::Mat image_b = reader_.Frame(camera, CaptureFrame(b));
  const cv::Mat sil_a = silhouettes_->Get(camera, CaptureFrame(a));
  const cv::Mat sil_b = silhouettes_->Get(camera, CaptureFrame(b));

  cv::Rect box(0, 0, image_a.cols, image_a.rows);
  if (options_.flow_margin_px >= 0) {
    const cv::Rect subject = cv::boundingRect(sil_a) | cv::boundingRect(sil_b);
    if (subject.area() == 0) return;  // no subject in either frame: every pixel is lost
    const int m = options_.flow_margin_px;
    box = cv::Rect(subject.x - m, subject.y - m, subject.width + 2 * m, subject.height + 2 * m) &
          cv::Rect(0, 0, image_a.cols, image_a.rows);
    // Flow backends need some pixels to build their pyramids.
    if (box.width < 32 || box.height < 32) {
      const int grow_x = std::max(0, 32 - box.width), grow_y = std::max(0, 32 - box.height);
      box = cv::Rect(box.x - grow_x, box.y - grow_y, box.width + 2 * grow_x,
                     box.height + 2 * grow_y) &
            cv::Rect(0, 0, image_a.cols, image_a.rows);
    }
  }
  cv::Mat crop_a = image_a(box).clone(), crop_b = image_b(box).clone();
  if (options_.flow_subject_only) {
    crop_a = SubjectOnly(crop_a, sil_a(box).clone());
    crop_b = SubjectOnly(crop_b, sil_b(box).clone());
  }
  const cv::Mat forward = ComputeFlow(crop_a, crop_b, options_.flow);
  const cv::Mat backward = ComputeFlow(crop_b, crop_a, options_.flow);
  const cv::Mat valid = FlowValidityMask(forward, backward, crop_a, crop_b,
                                         options_.flow_validity, sil_b(box).clone());
  const Eigen::Vector2f origin(static_cast<float>(box.x), static_cast<float>(box.y));
  cv::Mat grey_a, grey_b, mask_a;
  if (options_.patch_refine) {
    grey_a = AlignmentImage(crop_a, options_.patch_sigma);
    mask_a = sil_a(box).clone();
  }
  if (options_.patch_refine || options_.patch_anchor)
    grey_b = AlignmentImage(crop_b, options_.patch_sigma);
  const float max_x = image_b.cols - 0.5f, max_y = image_b.rows - 0.5f;
  for (size_t i = 0; i < from.size(); ++i) {
    const Eigen::Vector2f q = from[i] - origin;
    if (!InsideMask(valid, q)) continue;
    Eigen::Vector2f next = from[i] + SampleFlow(forward, q.x(), q.y());
    ++flow_steps_;
    if (options_.patch_refine) {
      const PatchAlignResult refined =
          AlignPatch(grey_a, mask_a, q, grey_b, next - origin, options_.patch);
      if (refined.ok) next = refined.point + origin, ++patch_refined_;
    }
    if (options_.patch_anchor) {
      const PatchAlignResult anchored = AlignTemplate(
          AnchorTemplate(camera, who[i].first, who[i].second), grey_b, next - origin,
          options_.patch);
      if (anchored.ok) next = anchored.point + origin, ++anchor_refined_;
    }
    if (!(next.x() > -0.5f && next.y() > -0.5f && next.x() < max_x && next.y() < max_y))
      continue;
    if (!InsideMask(sil_b, next)) continue;
    (*to)[i] = next;
  }
}

void Tracker::ForwardSweep() {
  const int F = frame_count_;
  std::vector<Features> current(K());
  if (state_.step < F) silhouettes_->Prefetch(CaptureFrame(state_.step));
  ParallelFor(K(), Threads(), [&](int k) {
    reporter_.ThrowIfCancelled();
    current[k] = GetFeatures(k, state_.step);
  });
  try {
    for (int t = state_.step; t < F; ++t) {
      if (!state_.births_done) {
        for (const Features& features : current) state_.features += features.size();
        Births(t, current);
        state_.births_done = true;
      }
      Report("track forward", -1, t, (t + 1.0) / F);
      if (t == F - 1) break;

      // Every alive track is at frame t; gather each camera's pixels.
      std::vector<std::vector<std::pair<int, int>>> who(K());  // (track, side)
      std::vector<std::vector<Eigen::Vector2f>> from(K()), to(K());
      for (int i = 0; i < static_cast<int>(state_.tracks.size()); ++i) {
        const Track2D& track = state_.tracks[i];
        if (!track.forward_alive) continue;
        for (int s = 0; s < 2; ++s) {
          const int camera = s == 0 ? pairs_[track.pair].first : pairs_[track.pair].second;
          who[camera].emplace_back(i, s);
          from[camera].push_back(track.side[s].after.back());
        }
      }
      std::vector<Features> next(K());
      if (t + 1 < F) silhouettes_->Prefetch(CaptureFrame(t + 1));
      ParallelFor(K(), Threads(), [&](int k) {
        reporter_.ThrowIfCancelled();
        next[k] = GetFeatures(k, t + 1);
        Propagate(k, t, t + 1, from[k], who[k], &to[k]);
        Report("track forward", k, t + 1, (t + 1.0) / F);
      });
      // Commit only now, so that a cancelled step leaves the state of the previous one.
      std::vector<Eigen::Vector2f> moved(state_.tracks.size() * 2, Eigen::Vector2f(kLost, kLost));
      for (int k = 0; k < K(); ++k)
        for (size_t j = 0; j < who[k].size(); ++j)
          moved[who[k][j].first * 2 + who[k][j].second] = to[k][j];
      for (int i = 0; i < static_cast<int>(state_.tracks.size()); ++i) {
        Track2D& track = state_.tracks[i];
        if (!track.forward_alive) continue;
        const Eigen::Vector2f& m0 = moved[2 * i];
        const Eigen::Vector2f& m1 = moved[2 * i + 1];
        if (std::isnan(m0.x()) || std::isnan(m1.x())) {
          track.forward_alive = false;  // lost in one camera: the correspondence ends here
          continue;
        }
        track.side[0].after.push_back(m0);
        track.side[1].after.push_back(m1);
      }
      current = std::move(next);
      state_.step = t + 1;
      state_.births_done = false;
      if ((t + 1) % options_.checkpoint_every == 0) Checkpoint();
    }
  } catch (const Cancelled&) {
    Checkpoint();
    throw;
  }
  state_.phase = 1;
  state_.step = F - 1;
  state_.births_done = false;
  Checkpoint();
}

void Tracker::BackwardSweep() {
  const int F = frame_count_;
  try {
    for (int t = state_.step; t >= 1; --t) {
      std::vector<std::vector<std::pair<int, int>>> who(K());
      std::vector<std::vector<Eigen::Vector2f>> from(K()), to(K());
      for (int i = 0; i < static_cast<int>(state_.tracks.size()); ++i) {
        const Track2D& track = state_.tracks[i];
        if (!track.backward_alive || track.First() != t) continue;
        for (int s = 0; s < 2; ++s) {
          const int camera = s == 0 ? pairs_[track.pair].first : pairs_[track.pair].second;
          who[camera].emplace_back(i, s);
          from[camera].push_back(track.At(s, t));
        }
      }
      ParallelFor(K(), Threads(), [&](int k) {
        reporter_.ThrowIfCancelled();
        Propagate(k, t, t - 1, from[k], who[k], &to[k]);
        Report("track backward", k, t - 1, (F - t) / static_cast<double>(F - 1));
      });
      std::unordered_map<long long, Eigen::Vector2f> moved;
      for (int k = 0; k < K(); ++k)
        for (size_t j = 0; j < who[k].size(); ++j)
          moved[who[k][j].first * 2LL + who[k][j].second] = to[k][j];
      for (int i = 0; i < static_cast<int>(state_.tracks.size()); ++i) {
        Track2D& track = state_.tracks[i];
        if (!track.backward_alive || track.First() != t) continue;
        const Eigen::Vector2f m0 = moved.at(2LL * i), m1 = moved.at(2LL * i + 1);
        if (std::isnan(m0.x()) || std::isnan(m1.x())) {
          track.backward_alive = false;
          continue;
        }
        track.side[0].before.push_back(m0);
        track.side[1].before.push_back(m1);
      }
      state_.step = t - 1;
      if ((F - t) % options_.checkpoint_every == 0) Checkpoint();
    }
  } catch (const Cancelled&) {
    Checkpoint();
    throw;
  }
  state_.phase = 2;
  state_.step = 0;
  Checkpoint();
}

// One 3D trajectory before merging: positions over [first, first + size).
struct Trajectory {
  int track = -1;
  int first = 0;
  std::vector<Eigen::Vector3f> points;  // NaN where unknown
  std::vector<float> confidence;        // 0 where unknown
  int known = 0;
  double silhouette_score = 0;  // T_SIL
  int silhouette_votes = 0;      // (frame, camera) pairs with a non-empty silhouette
  double mean_confidence = 0;
  bool Known(int t) const {
    const int i = t - first;
    return i >= 0 && i < static_cast<int>(points.size()) && confidence[i] > 0;
  }
  const Eigen::Vector3f& At(int t) const { return points[t - first]; }
};

void Tracker::RefineCrossView(std::vector<Track2D>* tracks, TrackResult::Stats* stats) {
  const int F = frame_count_;
  for (int t = 0; t < F; ++t) {
    std::vector<int> alive;
    for (int i = 0; i < static_cast<int>(tracks->size()); ++i)
      if ((*tracks)[i].First() <= t && t <= (*tracks)[i].Last()) alive.push_back(i);
    if (alive.empty()) continue;
    std::vector<cv::Mat> grey(K()), masks(K());
    ParallelFor(K(), Threads(), [&](int k) {
      reporter_.ThrowIfCancelled();
      grey[k] = AlignmentImage(reader_.Frame(k, CaptureFrame(t)), options_.patch_sigma);
      masks[k] = silhouettes_->Get(k, CaptureFrame(t));
    });
    std::vector<uint8_t> moved(alive.size(), 0);
    ParallelFor(static_cast<int>(alive.size()), Threads(), [&](int j) {
      Track2D& track = (*tracks)[alive[j]];
      const int a = pairs_[track.pair].first, b = pairs_[track.pair].second;
      const Eigen::Vector2f pa = track.At(0, t), pb = track.At(1, t);
      const RayIntersection x = IntersectPixels(cameras_[a], pa.cast<double>(), cameras_[b],
                                                pb.cast<double>());
      if (!x.valid) return;
      // The epipolar line of pa in b, through the images of two points on ray a either side of
      // the current depth (lens distortion makes it a curve; 5 cm either side it is straight).
      const Eigen::Vector3d centre = cameras_[a].Center();
      const Eigen::Vector3d direction = cameras_[a].RayDirection(pa.cast<double>());
      const double depth = (x.point - centre).dot(direction);
      Eigen::Vector2d near_pixel, far_pixel;
      if (!cameras_[b].Project(centre + (depth - 0.05) * direction, &near_pixel) ||
          !cameras_[b].Project(centre + (depth + 0.05) * direction, &far_pixel))
        return;
      const PatchAlignResult r = AlignOnLine(
          grey[a], masks[a], pa, grey[b], pb, near_pixel.cast<float>(),
          (far_pixel - near_pixel).cast<float>(), options_.patch);
      if (r.ok && InsideMask(masks[b], r.point)) track.At(1, t) = r.point, moved[j] = 1;
    });
    stats->cross_view_steps += static_cast<long long>(alive.size());
    for (uint8_t m : moved) stats->cross_view_refined += m;
    Report("refine across views", -1, t, (t + 1.0) / F);
  }
}

TrackResult Tracker::Build3D() {
  const int F = frame_count_;
  TrackResult result;
  result.stats.camera_pairs = static_cast<int>(pairs_.size());
  result.stats.features = state_.features;
  result.stats.correspondences = state_.correspondences;
  result.stats.tracks_2d = static_cast<long long>(state_.tracks.size());
  result.stats.resumed = resumed_;
  for (int t = 0; t < F; ++t) result.frames.push_back(CaptureFrame(t));

  std::vector<Track2D> tracks = state_.tracks;
  if (options_.cross_view_refine) RefineCrossView(&tracks, &result.stats);

  // Pseudo-intersection per frame; T_CONF.
  std::vector<Trajectory> trajectories;
  trajectories.reserve(tracks.size());
  for (int i = 0; i < static_cast<int>(tracks.size()); ++i) {
    const Track2D& track = tracks[i];
    const Camera& ca = cameras_[pairs_[track.pair].first];
    const Camera& cb = cameras_[pairs_[track.pair].second];
    Trajectory trajectory;
    trajectory.track = i;
    trajectory.first = track.First();
    for (int t = track.First(); t <= track.Last(); ++t) {
      RayIntersection x = IntersectPixels(ca, track.At(0, t).cast<double>(), cb,
                                          track.At(1, t).cast<double>());
      if (options_.cross_view_refine) {
        // The refined rays meet by construction; how far apart the tracked ones were still
        // says how much the position can be trusted (T_CONF, the deformation's weights).
        const Track2D& tracked = state_.tracks[i];
        const RayIntersection before = IntersectPixels(ca, tracked.At(0, t).cast<double>(), cb,
                                                       tracked.At(1, t).cast<double>());
        x.ray_distance = before.ray_distance;
        x.confidence = before.confidence;
        x.valid = x.valid && before.valid;
      }
      if (x.valid && x.confidence >= options_.t_conf) {
        trajectory.points.push_back(x.point.cast<float>());
        trajectory.confidence.push_back(static_cast<float>(x.confidence));
        ++trajectory.known;
        trajectory.mean_confidence += x.confidence;
      } else {
        trajectory.points.emplace_back(NAN, NAN, NAN);
        trajectory.confidence.push_back(0.0f);
      }
    }
    if (trajectory.known == 0) continue;
    trajectory.mean_confidence /= trajectory.known;
    std::vector<float> known;
    for (float c : trajectory.confidence)
      if (c > 0) known.push_back(c);
    std::nth_element(known.begin(), known.begin() + known.size() / 2, known.end());
    if (known[known.size() / 2] < options_.min_median_confidence) continue;
    trajectories.push_back(std::move(trajectory));
  }
  result.stats.tracks_confident = static_cast<long long>(trajectories.size());

  // Silhouette consistency, paper eq. 1: one pass over the frames, all cameras' masks at once.
  long long all_votes = 0;  // (frame, camera) pairs with a silhouette: TR_SIL's F x K
  for (int t = 0; t < F; ++t) {
    std::vector<cv::Mat> masks(K());
    std::vector<char> seen(K());  // an empty silhouette (reported) abstains from consistency
    ParallelFor(K(), Threads(), [&](int k) {
      masks[k] = silhouettes_->Get(k, CaptureFrame(t));
      seen[k] = !masks[k].empty() && cv::countNonZero(masks[k]) > 0;
    });
    const int voting = static_cast<int>(std::count(seen.begin(), seen.end(), 1));
    all_votes += voting;
    for (Trajectory& trajectory : trajectories) {
      if (!trajectory.Known(t)) continue;
      trajectory.silhouette_votes += voting;
      const Eigen::Vector3d point = trajectory.At(t).cast<double>();
      for (int k = 0; k < K(); ++k) {
        if (!seen[k]) continue;
        Eigen::Vector2d pixel;
        if (cameras_[k].Project(point, &pixel) && InsideMask(masks[k], pixel.cast<float>()))
          trajectory.silhouette_score += 1;
      }
    }
    Report("triangulate", -1, t, (t + 1.0) / F);
  }
  const double tr_sil =
      options_.tr_sil >= 0 ? options_.tr_sil
                           : options_.tr_sil_fraction * static_cast<double>(all_votes);
  result.stats.tr_sil = tr_sil;
  result.stats.tr_sil_fraction = options_.tr_sil >= 0 ? -1 : options_.tr_sil_fraction;
  result.stats.tr_sil_views = all_votes;
  result.stats.frame_count = F;
  result.stats.camera_count = K();
  std::erase_if(trajectories, [&](const Trajectory& x) {
    return !(x.silhouette_score > tr_sil) ||
           x.silhouette_score < options_.min_silhouette_consistency * x.silhouette_votes;
  });
  result.stats.tracks_silhouette = static_cast<long long>(trajectories.size());

  // Merge: longest (then most confident) first; each trajectory joins the first representative
  // within merge_distance_m (median over common frames), found through a per-frame grid.
  std::sort(trajectories.begin(), trajectories.end(), [](const Trajectory& a, const Trajectory& b) {
    if (a.known != b.known) return a.known > b.known;
    return a.mean_confidence > b.mean_confidence;
  });
  std::vector<std::vector<int>> clusters;  // indices into trajectories; [0] the representative
  const double radius = options_.merge_distance_m;
  std::unordered_map<long long, std::vector<int>> grid;  // key (frame, cell) -> cluster
  auto key = [&](int t, const Eigen::Vector3f& p, int dx, int dy, int dz) {
    const long long x = static_cast<long long>(std::floor(p.x() / radius)) + dx + 100000;
    const long long y = static_cast<long long>(std::floor(p.y() / radius)) + dy + 100000;
    const long long z = static_cast<long long>(std::floor(p.z() / radius)) + dz + 100000;
    return ((static_cast<long long>(t) * 200003LL + x) * 200003LL + y) * 200003LL + z;
  };
  for (int j = 0; j < static_cast<int>(trajectories.size()); ++j) {
    const Trajectory& candidate = trajectories[j];
    int joined = -1;
    if (radius > 0) {
      std::vector<int> tried;
      int samples = 0;
      for (int t = candidate.first; t < candidate.first + static_cast<int>(candidate.points.size())
                                    && samples < 6 && joined < 0;
           ++t) {
        if (!candidate.Known(t)) continue;
        ++samples;
        const Eigen::Vector3f& p = candidate.At(t);
        for (int d = 0; d < 27 && joined < 0; ++d) {
          auto it = grid.find(key(t, p, d % 3 - 1, d / 3 % 3 - 1, d / 9 - 1));
          if (it == grid.end()) continue;
          for (int c : it->second) {
            if (std::find(tried.begin(), tried.end(), c) != tried.end()) continue;
            tried.push_back(c);
            const Trajectory& rep = trajectories[clusters[c][0]];
            std::vector<float> distances;
            for (int s = candidate.first;
                 s < candidate.first + static_cast<int>(candidate.points.size()); ++s)
              if (candidate.Known(s) && rep.Known(s))
                distances.push_back((candidate.At(s) - rep.At(s)).norm());
            if (distances.size() < std::max(1.0, options_.merge_min_overlap *
                                                     std::min(candidate.known, rep.known)))
              continue;
            std::nth_element(distances.begin(), distances.begin() + distances.size() / 2,
                             distances.end());
            if (distances[distances.size() / 2] <= radius) {
              joined = c;
              break;
            }
          }
        }
      }
    }
    if (joined >= 0) {
      clusters[joined].push_back(j);
      continue;
    }
    clusters.push_back({j});
    if (radius > 0)
      for (int t = candidate.first; t < candidate.first + static_cast<int>(candidate.points.size());
           ++t)
        if (candidate.Known(t))
          grid[key(t, candidate.At(t), 0, 0, 0)].push_back(static_cast<int>(clusters.size()) - 1);
  }

  const int N = static_cast<int>(clusters.size());
  result.trajectory_count = N;
  result.positions.assign(static_cast<size_t>(F) * N * 3, NAN);
  result.confidence.assign(static_cast<size_t>(F) * N, 0.0f);
  double confidence_sum = 0;
  long long confidence_count = 0;
  for (int n = 0; n < N; ++n) {
    const std::vector<int>& members = clusters[n];
    const Track2D& rep_track = tracks[trajectories[members[0]].track];
    result.cameras.push_back({pairs_[rep_track.pair].first, pairs_[rep_track.pair].second});
    result.merged_tracks.push_back(static_cast<int>(members.size()));
    for (int t = 0; t < F; ++t) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      double weight = 0, best = 0;
      // Multi-view: average each camera's pixels over the members, then one ray per camera.
      std::map<int, std::pair<Eigen::Vector2d, int>> pixels;
      for (int m : members) {
        const Trajectory& x = trajectories[m];
        if (!x.Known(t)) continue;
        const float c = x.confidence[t - x.first];
        sum += c * x.At(t).cast<double>();
        weight += c;
        best = std::max(best, static_cast<double>(c));
        if (options_.multi_view) {
          const Track2D& track = tracks[x.track];
          for (int s = 0; s < 2; ++s) {
            const int camera = s == 0 ? pairs_[track.pair].first : pairs_[track.pair].second;
            auto& entry = pixels[camera];
            if (entry.second == 0) entry.first.setZero();
            entry.first += track.At(s, t).cast<double>();
            ++entry.second;
          }
        }
      }
      if (weight <= 0) continue;
      Eigen::Vector3d point = sum / weight;
      double confidence = best;
      if (options_.multi_view && pixels.size() > 2) {
        std::vector<Eigen::Vector3d> origins, directions;
        for (const auto& [camera, entry] : pixels) {
          origins.push_back(cameras_[camera].Center());
          directions.push_back(cameras_[camera].RayDirection(entry.first / entry.second));
        }
        const RayIntersection x = IntersectRays(origins, directions);
        if (x.valid && x.confidence >= options_.t_conf)
          point = x.point, confidence = x.confidence;
      }
      float* out = &result.positions[(static_cast<size_t>(t) * N + n) * 3];
      out[0] = static_cast<float>(point.x());
      out[1] = static_cast<float>(point.y());
      out[2] = static_cast<float>(point.z());
      result.confidence[static_cast<size_t>(t) * N + n] = static_cast<float>(confidence);
      confidence_sum += confidence;
      ++confidence_count;
    }
  }
  result.stats.mean_confidence = confidence_count ? confidence_sum / confidence_count : 0;
  result.stats.warnings = capture_.warnings;  // e.g. the trim
  for (const std::string& warning : extractor_.warnings()) result.stats.warnings.push_back(warning);
  return result;
}

TrackResult Tracker::Run() {
  if (cache_->enabled() && LoadState(cache_->StatePath(), cache_->tracking_key(), &state_))
    resumed_ = true;
  if (state_.phase == 0) ForwardSweep();
  if (state_.phase == 1) BackwardSweep();
  if (state_.correspondences == 0)
    throw Error(Concat("no feature correspondences found in ", capture_.root.string(),
                       " (", state_.features, " SIFT keypoints in ", pairs_.size(),
                       " camera pairs): relax T_MATCH (--t-match), the epipolar threshold or the "
                       "SIFT contrast threshold, or check the silhouettes"));
  TrackResult result = Build3D();
  result.stats.flow_steps = flow_steps_.load();
  result.stats.patch_refined = patch_refined_.load();
  result.stats.anchor_refined = anchor_refined_.load();
  // Empty silhouettes stop tracks: when nothing is left, say so with the error (the warnings
  // themselves are printed only after a run that succeeded).
  std::string empty_note;
  if (!result.stats.warnings.empty())
    empty_note = Concat("; ", result.stats.warnings.size(), " warning(s), the first: ",
                        result.stats.warnings.front());
  if (result.trajectory_count == 0) {
    // Where the count fell to zero says what to look at; relaxing a threshold rarely mends a
    // wrong calibration. TR_SIL set as a count (--tr-sil) is relaxed there, not by --t-sil.
    const char* sil = options_.tr_sil >= 0 ? "--tr-sil" : "--t-sil";
    const std::string advice =
        result.stats.tracks_confident == 0
            ? std::string("no correspondence's two viewing rays come within 1 / T_CONF of each "
                          "other: check the calibration (camera poses, units, distortion) before "
                          "relaxing --t-conf")
        : result.stats.tracks_silhouette == 0
            ? Concat("no trajectory projects into enough silhouettes: check the silhouettes "
                     "(meshcap silhouettes) and the camera poses before relaxing ", sil,
                     " or --sil-consistency")
            : Concat("relax --t-conf or ", sil);
    throw Error(Concat("no 3D trajectory passed the filters (", result.stats.tracks_2d,
                       " 2D tracks, ", result.stats.tracks_confident, " with positions above "
                       "T_CONF = ", options_.t_conf, " 1/m, ", result.stats.tracks_silhouette,
                       " above TR_SIL = ", TrSilText(result.stats), "): ", advice, empty_note));
  }
  return result;
}

}  // namespace

std::string TrSilText(const TrackResult::Stats& s) {
  const long long all = static_cast<long long>(s.frame_count) * s.camera_count;
  std::string views = Concat(s.frame_count, s.frame_count == 1 ? " frame x " : " frames x ",
                             s.camera_count, s.camera_count == 1 ? " camera" : " cameras");
  if (s.tr_sil_views < all)
    views += Concat(" (less ", all - s.tr_sil_views, " with an empty silhouette)");
  if (s.tr_sil_fraction < 0)
    return Concat(s.tr_sil, " projections inside silhouettes (--tr-sil, of ", views, ")");
  return Concat(s.tr_sil_fraction, " of ", views, " = ", s.tr_sil,
                " projections inside silhouettes");
}

TrackResult TrackCapture(const fs::path& capture_dir, const TrackOptions& options,
                         const TrackRunOptions& run, const ProgressCallback& progress) {
  std::string problem;
  if (!options.Check(&problem)) ThrowInvalid(problem);
  const Capture capture = OpenCapture(capture_dir, {.trim = run.trim});
  const TrackRunOptions resolved = ResolveTrackRun(capture, run);
  Tracker tracker(capture, options, resolved, progress);
  return tracker.Run();
}

TrackRunOptions ResolveTrackRun(const Capture& capture, const TrackRunOptions& run) {
  if (capture.cameras.size() < 2)
    ThrowInvalid(capture.root.string(), ": tracking needs two or more cameras, the capture has ",
                 capture.cameras.size());
  TrackRunOptions resolved = run;
  if (resolved.frame_end < 0) resolved.frame_end = capture.frame_count;
  if (resolved.frame_begin < 0 || resolved.frame_end > capture.frame_count ||
      resolved.frame_end - resolved.frame_begin < 2)
    ThrowInvalid(capture.root.string(), ": frame range ", run.frame_begin, ":",
                 resolved.frame_end, " is not a range of at least 2 frames inside the capture's 0:",
                 capture.frame_count);
  if (!resolved.cache_dir.empty()) PrepareOutputFolder(resolved.cache_dir, "cache folder");
  return resolved;
}

void WriteTracksNpz(const fs::path& path, const TrackResult& result) {
  const size_t F = result.frames.size(), N = static_cast<size_t>(result.trajectory_count);
  std::vector<int32_t> frames(result.frames.begin(), result.frames.end());
  std::unique_ptr<bool[]> selected(new bool[std::max<size_t>(N, 1)]());
  if (!path.parent_path().empty()) fs::create_directories(path.parent_path());
  WriteNpz(path, {{"positions", NpyArray::Float32({F, N, 3}, result.positions.data())},
                  {"confidence", NpyArray::Float32({F, N}, result.confidence.data())},
                  {"frames", NpyArray::Int32({F}, frames.data())},
                  {"selected", NpyArray::Bool({N}, selected.get())}});
}

}  // namespace meshcap

// Hybrid tracking on the committed sample (blend_samples/cesium_walk): accuracy against the
// ground-truth surface, the silhouette filter, the cache (resume after cancel), bad input.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "io/capture.h"
#include "io/frame_reader.h"
#include "io/npy.h"
#include "silhouette/silhouette.h"
#include "test_support.h"
#include "track/tracker.h"

namespace meshcap {
namespace {

namespace fs = std::filesystem;

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5).
double PointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                             const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return (p - a).norm();
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return (p - b).norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return (p - c).norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0)
    return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
  const double denom = 1.0 / (va + vb + vc);
  return (p - (a + ab * vb * denom + ac * vc * denom)).norm();
}

std::vector<Eigen::Vector3i> ObjTriangles(const fs::path& path) {
  std::ifstream in(path);
  std::vector<Eigen::Vector3i> triangles;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("f ", 0) != 0) continue;
    std::istringstream fields(line.substr(2));
    std::vector<int> corners;
    std::string token;
    while (fields >> token) corners.push_back(std::stoi(token.substr(0, token.find('/'))) - 1);
    for (size_t i = 1; i + 1 < corners.size(); ++i)
      triangles.emplace_back(corners[0], corners[i], corners[i + 1]);
  }
  return triangles;
}

// Distances of every known position to the true surface at the same frame [m].
std::vector<double> SurfaceErrors(const TrackResult& result, const fs::path& capture) {
  const std::vector<Eigen::Vector3i> triangles = ObjTriangles(capture / "scan.obj");
  const NpyArray npy = ReadNpy(capture / "ground_truth" / "vertices.npy");
  const std::vector<float> vertices = npy.ToFloat();
  const size_t V = npy.shape[1], N = result.trajectory_count;
  std::vector<double> errors;
  for (size_t t = 0; t < result.frames.size(); ++t) {
    const float* frame = &vertices[static_cast<size_t>(result.frames[t]) * V * 3];
    auto vertex = [&](int i) {
      return Eigen::Vector3d(frame[3 * i], frame[3 * i + 1], frame[3 * i + 2]);
    };
    for (size_t n = 0; n < N; ++n) {
      if (result.confidence[t * N + n] <= 0) continue;
      const float* p = &result.positions[(t * N + n) * 3];
      const Eigen::Vector3d point(p[0], p[1], p[2]);
      double best = INFINITY;
      for (const Eigen::Vector3i& f : triangles)
        best = std::min(best, PointTriangleDistance(point, vertex(f[0]), vertex(f[1]),
                                                    vertex(f[2])));
      errors.push_back(best);
    }
  }
  return errors;
}

double Percentile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  return values[static_cast<size_t>(q * (values.size() - 1))];
}

int LongTrajectories(const TrackResult& result, double fraction) {
  const size_t F = result.frames.size(), N = result.trajectory_count;
  int count = 0;
  for (size_t n = 0; n < N; ++n) {
    size_t known = 0;
    for (size_t t = 0; t < F; ++t) known += result.confidence[t * N + n] > 0;
    count += known >= fraction * F;
  }
  return count;
}

// ctest runs every test in its own process: the sample's cache is shared between them, in a
// folder named after this executable's link time (a rebuilt library never sees a stale cache).
const fs::path& SampleCache() {
  static const fs::path dir = [] {
    const auto stamp = fs::last_write_time("/proc/self/exe").time_since_epoch().count();
    return fs::temp_directory_path() / ("meshcap_track_sample_cache_" + std::to_string(stamp));
  }();
  return dir;
}

// The whole sample, tracked once per test run with the default options.
const TrackResult& SampleResult() {
  static const TrackResult result = [] {
    TrackRunOptions run;
    run.cache_dir = SampleCache();
    return TrackCapture(testing::SampleCapture(), TrackOptions{}, run);
  }();
  return result;
}

TEST(TrackSample, FindsTrajectoriesThatSpanMostOfTheSequence) {
  const TrackResult& result = SampleResult();
  ASSERT_EQ(result.frames.size(), 24u);
  for (int t = 0; t < 24; ++t) EXPECT_EQ(result.frames[t], t);
  EXPECT_GE(result.trajectory_count, 120);
  EXPECT_GE(LongTrajectories(result, 0.8), 50);
  EXPECT_GT(result.stats.correspondences, result.stats.tracks_2d);  // re-detections were merged
}

TEST(TrackSample, PositionsLieOnTheTrueSurface) {
  const std::vector<double> errors = SurfaceErrors(SampleResult(), testing::SampleCapture());
  ASSERT_GT(errors.size(), 2000u);
  EXPECT_LT(Percentile(errors, 0.5), 0.010);  // measured 0.0080 m
  EXPECT_LT(Percentile(errors, 0.75), 0.025);
}

TEST(TrackSample, UnknownPositionsAreNanWithZeroConfidenceAndKnownOnesPassTConf) {
  const TrackResult& result = SampleResult();
  const TrackOptions defaults;
  const size_t F = result.frames.size(), N = result.trajectory_count;
  ASSERT_EQ(result.positions.size(), F * N * 3);
  ASSERT_EQ(result.confidence.size(), F * N);
  for (size_t i = 0; i < F * N; ++i) {
    const bool known = result.confidence[i] > 0;
    EXPECT_EQ(known, !std::isnan(result.positions[3 * i])) << i;
    if (known) EXPECT_GE(result.confidence[i], defaults.t_conf);
  }
}

TEST(TrackSample, TracksNpzFollowsTheSpec) {
  const TrackResult& result = SampleResult();
  const fs::path path = testing::ScratchDir("track_npz") / "tracks.npz";
  WriteTracksNpz(path, result);
  const auto arrays = ReadNpz(path);
  ASSERT_EQ(arrays.size(), 4u);
  const size_t F = result.frames.size(), N = result.trajectory_count;
  std::map<std::string, NpyArray> by_name(arrays.begin(), arrays.end());
  EXPECT_EQ(by_name["positions"].dtype, "<f4");
  EXPECT_EQ(by_name["positions"].shape, (std::vector<size_t>{F, N, 3}));
  EXPECT_EQ(by_name["confidence"].dtype, "<f4");
  EXPECT_EQ(by_name["confidence"].shape, (std::vector<size_t>{F, N}));
  EXPECT_EQ(by_name["frames"].dtype, "<i4");
  EXPECT_EQ(by_name["frames"].shape, (std::vector<size_t>{F}));
  EXPECT_EQ(by_name["selected"].dtype, "|b1");
  EXPECT_EQ(by_name["selected"].shape, (std::vector<size_t>{N}));
  for (uint8_t b : by_name["selected"].bytes) EXPECT_EQ(b, 0);
  EXPECT_EQ(by_name["confidence"].ToFloat(), result.confidence);
}

TEST(TrackSample, NewThreeDThresholdsReuseTheCachedTwoDTracks) {
  SampleResult();  // fills the cache
  TrackOptions stricter;
  stricter.t_conf = 1000;
  TrackRunOptions run;
  run.cache_dir = SampleCache();
  const TrackResult result = TrackCapture(testing::SampleCapture(), stricter, run);
  EXPECT_TRUE(result.stats.resumed);
  EXPECT_EQ(result.stats.tracks_2d, SampleResult().stats.tracks_2d);
  long long known = 0, known_default = 0;
  for (float c : result.confidence) {
    known += c > 0;
    EXPECT_TRUE(c == 0 || c >= 1000) << c;
  }
  for (float c : SampleResult().confidence) known_default += c > 0;
  EXPECT_LT(known, known_default);
}

// --t-sil is a fraction of frames x cameras and the filter a count: the error when nothing
// passes it, and `meshcap track`'s counts, quote both (they quoted only the count, "TR_SIL =
// 57.6", which is not what the user set).
TEST(TrackSample, TrSilIsQuotedAsTheFractionSetAndTheCountItCameTo) {
  const TrackResult::Stats& stats = SampleResult().stats;
  EXPECT_EQ(stats.tr_sil_fraction, 0.3);
  EXPECT_EQ(stats.frame_count, 24);
  EXPECT_EQ(stats.camera_count, 8);
  EXPECT_EQ(stats.tr_sil_views, 24 * 8);  // every silhouette of the sample has the subject
  EXPECT_NEAR(stats.tr_sil, 0.3 * 192, 1e-9);
  EXPECT_EQ(TrSilText(stats), "0.3 of 24 frames x 8 cameras = 57.6 projections inside silhouettes");

  TrackResult::Stats other = stats;  // a camera empty at 6 frames abstains there; one frame
  other.tr_sil_views = 186;
  other.tr_sil = 0.5 * 186;
  other.tr_sil_fraction = 0.5;
  EXPECT_EQ(TrSilText(other),
            "0.5 of 24 frames x 8 cameras (less 6 with an empty silhouette) = 93 projections "
            "inside silhouettes");
  other.tr_sil_fraction = -1;  // --tr-sil 50
  other.tr_sil = 50;
  other.frame_count = 1;
  other.camera_count = 8;
  other.tr_sil_views = 8;
  EXPECT_EQ(TrSilText(other), "50 projections inside silhouettes (--tr-sil, of 1 frame x 8 cameras)");

  // No trajectory can pass a fraction of 1 (its count must exceed every projection): the 3D
  // step alone, from the cached 2D tracks.
  for (const bool count : {false, true}) {
    TrackOptions all;
    all.tr_sil_fraction = 1;
    if (count) all.tr_sil = 192;
    TrackRunOptions run;
    run.cache_dir = SampleCache();
    try {
      TrackCapture(testing::SampleCapture(), all, run);
      FAIL() << "expected meshcap::Error";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(count ? " 0 above TR_SIL = 192 projections inside silhouettes "
                                  "(--tr-sil, of 24 frames x 8 cameras)): no trajectory projects "
                                  "into enough silhouettes"
                                : " 0 above TR_SIL = 1 of 24 frames x 8 cameras = 192 "
                                  "projections inside silhouettes): no trajectory projects into "
                                  "enough silhouettes"),
                std::string::npos)
          << what;
      EXPECT_NE(what.find(count ? "before relaxing --tr-sil or --sil-consistency"
                                : "before relaxing --t-sil or --sil-consistency"),
                std::string::npos)
          << what;
    }
  }
}

// The first-frame anchor (TrackOptions::patch_anchor) on 8 frames of the sample: it moves most
// flow steps (measured 61% on the whole sample), and turning it off is a new 2D tracking key, so
// the cached 2D tracks of the other setting are not reused.
TEST(TrackSample, ThePatchAnchorMovesMostStepsAndIsPartOfTheCacheKey) {
  TrackRunOptions run;
  run.frame_end = 8;
  run.cache_dir = testing::ScratchDir("track_anchor_cache");
  TrackOptions anchor;
  anchor.patch_anchor = true;
  const TrackResult anchored = TrackCapture(testing::SampleCapture(), anchor, run);
  EXPECT_FALSE(anchored.stats.resumed);
  ASSERT_GT(anchored.stats.flow_steps, 1000);
  EXPECT_EQ(anchored.stats.patch_refined, 0);
  EXPECT_GT(anchored.stats.anchor_refined, 0.4 * anchored.stats.flow_steps);
  EXPECT_LT(anchored.stats.anchor_refined, 0.95 * anchored.stats.flow_steps);
  const TrackOptions flow_alone;  // the default: the paper's flow alone
  ASSERT_FALSE(flow_alone.patch_anchor);
  const TrackResult plain = TrackCapture(testing::SampleCapture(), flow_alone, run);
  EXPECT_FALSE(plain.stats.resumed);
  EXPECT_EQ(plain.stats.anchor_refined, 0);
  EXPECT_GT(plain.stats.flow_steps, 1000);
  // The same correspondences (same SIFT), different positions after the first frame.
  EXPECT_EQ(plain.stats.correspondences, anchored.stats.correspondences);
  EXPECT_NE(plain.positions, anchored.positions);
}

// A textured square floating beside the subject, painted into cameras 0 and 1 (with their masks
// covering it, as a segmentation error would): SIFT matches it and flow tracks it, but its 3D
// position projects outside the silhouettes of most other cameras, so T_SIL removes it.
TEST(TrackSample, SilhouetteConsistencyRemovesAPlantedBackgroundFeature) {
  const fs::path source = testing::SampleCapture();
  const fs::path dir = testing::ScratchDir("track_planted");
  const int frames = 6;
  const Capture capture = OpenCapture(source);
  FrameReader reader(capture);
  SilhouetteExtractor extractor(capture, reader);
  fs::copy_file(source / "calibration.json", dir / "calibration.json");

  const Eigen::Vector3d centre(0.46, -1.1, 1.3);
  const auto& cams = capture.calibration.cameras;
  Eigen::Vector3d normal = (cams[0].Center() + cams[1].Center()) / 2 - centre;
  normal.z() = 0;
  normal.normalize();
  const Eigen::Vector3d e1 = Eigen::Vector3d::UnitZ().cross(normal).normalized();
  const Eigen::Vector3d e2 = Eigen::Vector3d::UnitZ();
  const double half = 0.15;  // metres
  const cv::Mat texture =
      cv::imread((testing::SourceDir() / "tests/data/graffiti/graf1.png").string())(
          cv::Rect(200, 150, 400, 400)).clone();
  for (size_t k = 0; k < cams.size(); ++k) {
    const Camera& camera = cams[k];
    fs::create_directories(dir / "cameras" / camera.name);
    fs::create_directories(dir / "masks" / camera.name);
    // Texture pixel (s, r) -> world point on the square -> camera pixel (no distortion here).
    const double scale = 2 * half / texture.cols;
    Eigen::Matrix3d M;
    M.col(0) = camera.R * e1 * scale;
    M.col(1) = camera.R * (-e2) * scale;
    M.col(2) = camera.R * (centre - half * e1 + half * e2) + camera.t;
    const Eigen::Matrix3d H = camera.K * M;
    cv::Matx33d Hcv;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) Hcv(i, j) = H(i, j);
    for (int f = 0; f < frames; ++f) {
      cv::Mat image = reader.Frame(static_cast<int>(k), f).clone();
      cv::Mat mask = extractor.Compute(static_cast<int>(k), f).clone();
      if (k <= 1) {
        cv::Mat warped, coverage;
        cv::warpPerspective(texture, warped, Hcv, image.size());
        cv::warpPerspective(cv::Mat(texture.size(), CV_8U, cv::Scalar(255)), coverage, Hcv,
                            image.size(), cv::INTER_NEAREST);
        ASSERT_GT(cv::countNonZero(coverage), 500) << "the square is not in " << camera.name;
        warped.copyTo(image, coverage);
        mask.setTo(255, coverage);
      }
      char name[32];
      std::snprintf(name, sizeof(name), "%06d.png", f);
      cv::imwrite((dir / "cameras" / camera.name / name).string(), image);
      cv::imwrite((dir / "masks" / camera.name / name).string(), mask);
    }
  }
  auto on_square = [&](const TrackResult& result) {
    int count = 0;
    const size_t N = result.trajectory_count;
    for (size_t n = 0; n < N; ++n) {
      for (size_t t = 0; t < result.frames.size(); ++t) {
        if (result.confidence[t * N + n] <= 0) continue;
        const float* p = &result.positions[(t * N + n) * 3];
        const Eigen::Vector3d d = Eigen::Vector3d(p[0], p[1], p[2]) - centre;
        if (std::abs(d.dot(normal)) < 0.03 && std::abs(d.dot(e1)) < half + 0.02 &&
            std::abs(d.dot(e2)) < half + 0.02) {
          ++count;
          break;
        }
      }
    }
    return count;
  };

  TrackRunOptions run;
  run.cache_dir = dir / "cache";
  TrackOptions no_filter;
  no_filter.tr_sil = 0;
  no_filter.min_silhouette_consistency = 0;
  const TrackResult unfiltered = TrackCapture(dir, no_filter, run);
  EXPECT_GE(on_square(unfiltered), 3) << "the planted square should be tracked";
  const TrackResult filtered = TrackCapture(dir, TrackOptions{}, run);
  EXPECT_TRUE(filtered.stats.resumed);
  EXPECT_EQ(on_square(filtered), 0);
  EXPECT_GT(filtered.trajectory_count, 10);  // the subject's trajectories stay
}

TEST(TrackCancel, ACancelledRunRaisesAndTheNextOneResumesToTheSameResult) {
  const fs::path cache = testing::ScratchDir("track_cancel");
  TrackRunOptions run;
  run.frame_end = 6;
  run.cache_dir = cache;
  int forward_reports = 0;
  auto cancel_in_forward_sweep = [&](const Progress& p) {
    if (p.stage == "track forward" && p.camera.empty()) ++forward_reports;
    return forward_reports < 4;
  };
  EXPECT_THROW(TrackCapture(testing::SampleCapture(), TrackOptions{}, run,
                            cancel_in_forward_sweep),
               Cancelled);
  EXPECT_TRUE(fs::exists(cache / "state.bin"));
  EXPECT_TRUE(fs::exists(cache / "features" / "cam00"));

  std::vector<std::string> stages;
  const TrackResult resumed =
      TrackCapture(testing::SampleCapture(), TrackOptions{}, run, [&](const Progress& p) {
        if (stages.empty() || stages.back() != p.stage) stages.push_back(p.stage);
        return true;
      });
  EXPECT_TRUE(resumed.stats.resumed);
  EXPECT_EQ(stages.front(), "track forward");
  TrackRunOptions fresh_run;
  fresh_run.frame_end = 6;
  const TrackResult fresh = TrackCapture(testing::SampleCapture(), TrackOptions{}, fresh_run);
  EXPECT_FALSE(fresh.stats.resumed);
  ASSERT_EQ(resumed.trajectory_count, fresh.trajectory_count);
  EXPECT_EQ(resumed.confidence, fresh.confidence);
}

// A capture folder with `cameras` cameras copied from the sample (2 frames each), optionally
// with uniform grey frames and full masks.
fs::path SmallCapture(const std::string& name, int cameras, bool blank) {
  const fs::path source = testing::SampleCapture();
  const fs::path dir = testing::ScratchDir(name);
  std::ifstream in(source / "calibration.json");
  nlohmann::json calibration = nlohmann::json::parse(in);
  calibration["cameras"].erase(calibration["cameras"].begin() + cameras,
                               calibration["cameras"].end());
  std::ofstream(dir / "calibration.json") << calibration.dump(2);
  for (const auto& camera : calibration["cameras"]) {
    const std::string cam = camera["name"];
    fs::create_directories(dir / "cameras" / cam);
    fs::create_directories(dir / "masks" / cam);
    for (int f = 0; f < 2; ++f) {
      char file[32];
      std::snprintf(file, sizeof(file), "%06d.png", f);
      cv::Mat image = cv::imread((source / "cameras" / cam / (std::string(file, 6) + ".jpg")).string());
      if (blank) image.setTo(cv::Scalar(128, 128, 128));
      cv::imwrite((dir / "cameras" / cam / file).string(), image);
      cv::imwrite((dir / "masks" / cam / file).string(),
                  cv::Mat(image.size(), CV_8U, cv::Scalar(255)));
    }
  }
  return dir;
}

TEST(TrackBadInput, OneCameraIsRejected) {
  const fs::path dir = SmallCapture("track_one_camera", 1, false);
  try {
    TrackCapture(dir, TrackOptions{});
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("two or more cameras"), std::string::npos) << e.what();
  }
}

TEST(TrackBadInput, NoFeaturesIsAnErrorNotAnEmptyResult) {
  const fs::path dir = SmallCapture("track_blank", 2, true);
  try {
    TrackCapture(dir, TrackOptions{});
    FAIL() << "expected meshcap::Error";
  } catch (const Cancelled&) {
    FAIL() << "not a cancellation";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no feature correspondences"), std::string::npos)
        << e.what();
  }
}

TEST(TrackBadInput, FrameRangesOutsideTheCaptureAreRejected) {
  TrackRunOptions run;
  run.frame_end = 1000;
  EXPECT_THROW(TrackCapture(testing::SampleCapture(), TrackOptions{}, run),
               std::invalid_argument);
  run.frame_begin = 5;
  run.frame_end = 6;  // one frame: nothing to track
  EXPECT_THROW(TrackCapture(testing::SampleCapture(), TrackOptions{}, run),
               std::invalid_argument);
  run.frame_begin = -2;
  run.frame_end = 4;
  EXPECT_THROW(TrackCapture(testing::SampleCapture(), TrackOptions{}, run),
               std::invalid_argument);
  TrackOptions bad;
  bad.t_conf = -1;
  try {
    TrackCapture(testing::SampleCapture(), bad);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("t_conf"), std::string::npos);
  }
}

// The cache is keyed by the capture's contents: a capture moved to another folder (with its
// project) resumes, an edited frame in the middle of the sequence does not.
TEST(TrackSample, AMovedCaptureResumesFromItsCacheAnEditedOneDoesNot) {
  const fs::path scratch = testing::ScratchDir("track_moved_capture");
  const fs::path first = scratch / "first", moved = scratch / "moved";
  fs::copy(testing::SampleCapture(), first, fs::copy_options::recursive);
  fs::remove_all(first / "ground_truth");
  TrackRunOptions run;
  run.frame_end = 4;
  run.cache_dir = scratch / "cache";
  const TrackResult tracked = TrackCapture(first, {}, run);
  EXPECT_FALSE(tracked.stats.resumed);
  ASSERT_GT(tracked.trajectory_count, 20);

  fs::rename(first, moved);
  const TrackResult resumed = TrackCapture(moved, {}, run);
  EXPECT_TRUE(resumed.stats.resumed);
  EXPECT_EQ(resumed.trajectory_count, tracked.trajectory_count);
  ASSERT_EQ(resumed.positions.size(), tracked.positions.size());
  int differ = 0;  // NaN (unknown) must stay NaN
  for (size_t i = 0; i < tracked.positions.size(); ++i) {
    const float a = resumed.positions[i], b = tracked.positions[i];
    differ += !(a == b || (std::isnan(a) && std::isnan(b)));
  }
  EXPECT_EQ(differ, 0);

  // Frame 10 of cam02 replaced by frame 11 (another size): not the capture the cache holds.
  fs::copy_file(moved / "cameras" / "cam02" / "000011.jpg",
                moved / "cameras" / "cam02" / "000010.jpg", fs::copy_options::overwrite_existing);
  const TrackResult edited = TrackCapture(moved, {}, run);
  EXPECT_FALSE(edited.stats.resumed);
  EXPECT_TRUE(TrackCapture(moved, {}, run).stats.resumed);
  // A middle frame changed in place without changing its size (as a re-rendered uncompressed
  // PNG does): its middle block is part of the key.
  const fs::path frame = moved / "cameras" / "cam04" / "000009.jpg";
  std::fstream file(frame, std::ios::in | std::ios::out | std::ios::binary);
  file.seekp(static_cast<std::streamoff>(fs::file_size(frame) / 2 + 10));
  file.put('\x5a');
  file.close();
  EXPECT_FALSE(TrackCapture(moved, {}, run).stats.resumed);
}

}  // namespace
}  // namespace meshcap

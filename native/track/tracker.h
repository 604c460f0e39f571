// Hybrid 3D point tracking (paper section 4): SIFT correspondences between camera pairs, each
// pixel followed through time by dense optical flow in its own camera, pseudo-intersection of
// the two viewing rays per frame, T_CONF and T_SIL filtering, merging of duplicates.
//
// How it runs (bounded memory: a handful of frames and two flow fields per camera at a time):
//   1. forward sweep, t = 0 .. F-1, all cameras in step: silhouettes and SIFT of frame t+1
//      (per camera, in parallel), matches of frame t (per camera pair) become new tracks unless
//      an alive track of the same pair is already there (re-detection: the track snaps to it);
//      then the flows t -> t+1 and t+1 -> t of each camera move every alive track;
//   2. backward sweep, t = F-1 .. 1: the flows t -> t-1 and t-1 -> t move every track back from
//      its birth frame, so a correspondence found late still recovers its earlier positions;
//   3. 3D: per frame, ray pseudo-intersection, T_CONF, silhouette consistency (T_SIL), merge.
// A track stops (in that direction) where the flow's validity test fails or the pixel leaves the
// silhouette, in either of its two cameras.
//
// Trade-off: each camera's flows between frames t and t+1 are computed twice (once per sweep).
// Keeping them instead would take 2 x H x W x 8 bytes per camera and frame pair (16 MB at
// 1004 x 1004, 25 GB for 8 cameras x 200 frames), which does not fit the memory bound; flow on
// the silhouette's bounding box (TrackOptions::flow_margin_px) makes the second pass cheap.
//
// Cache folder (optional): silhouettes/<camera>/<frame>.png, features/<camera>/<frame>.bin and
// the 2D tracking state (state.bin, the final 2D tracks once both sweeps are done). A run with
// the same 2D options reuses them: changing only the 3D thresholds (T_CONF, TR_SIL, merging)
// redoes only step 3; a cancelled run resumes from its last checkpoint. Keys (cache.json)
// detect option changes: stale parts are recomputed.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "track/track_options.h"
#include "util/progress.h"

namespace meshcap {

struct TrackRunOptions {
  // Capture frames [frame_begin, frame_end) are processed; frame_end = -1 means to the end.
  int frame_begin = 0;
  int frame_end = -1;
  // Cache folder (created if missing); empty = no cache, nothing is written but the result.
  std::filesystem::path cache_dir;
  // Cameras with different frame counts are cut to the shortest (with a warning) instead of
  // rejected (CaptureOptions::trim).
  bool trim = false;
};

// What tracking found. F processed frames, N trajectories.
struct TrackResult {
  std::vector<int> frames;        // F capture frame indices
  int trajectory_count = 0;       // N
  std::vector<float> positions;   // F x N x 3 (row-major) world metres, NaN where unknown
  std::vector<float> confidence;  // F x N [1/m], 0 where unknown
  // N: the camera pair of the trajectory's first track (camera indices, a < b), and how many
  // tracks were merged into it.
  std::vector<std::array<int, 2>> cameras;
  std::vector<int> merged_tracks;

  // Counts along the way (for reports and tuning).
  struct Stats {
    int camera_pairs = 0;
    long long features = 0;         // SIFT keypoints, all cameras and frames
    long long correspondences = 0;  // matches that passed ratio, mutual and epipolar tests
    long long tracks_2d = 0;        // new tracks (correspondences that were not re-detections)
    long long tracks_confident = 0; // with positions passing T_CONF, median above the minimum
    long long tracks_silhouette = 0;  // ... and passing TR_SIL and min_silhouette_consistency
    // This run's sweeps (0 for the parts resumed from the cache): pixels moved by the flow, and
    // of them those moved by TrackOptions::patch_refine and patch_anchor.
    long long flow_steps = 0;
    long long patch_refined = 0;
    long long anchor_refined = 0;
    // TrackOptions::cross_view_refine: (track, frame) pixels tried, and moved.
    long long cross_view_steps = 0;
    long long cross_view_refined = 0;
    double tr_sil = 0;              // the TR_SIL used (count of frame x camera projections)
    // What it was set as: the fraction (--t-sil, TrackOptions::tr_sil_fraction) of tr_sil_views,
    // or -1 when set as the count itself (--tr-sil).
    double tr_sil_fraction = -1;
    // (frame, camera) pairs with a silhouette: frame_count x camera_count less the empty
    // silhouettes (such a camera abstains at that frame). What the fraction is of.
    long long tr_sil_views = 0;
    int frame_count = 0, camera_count = 0;  // processed frames, cameras
    double mean_confidence = 0;     // over all known positions of the output [1/m]
    bool resumed = false;           // 2D tracking state came from the cache
    std::vector<std::string> warnings;
  } stats;
};

// TR_SIL as it was set and what it came to, in the user's terms (the option is a fraction of
// frames x cameras, the filter a count): "0.3 of 24 frames x 8 cameras = 57.6 projections
// inside silhouettes", with "(less 6 with an empty silhouette)" after the cameras when some
// abstained; set as a count (--tr-sil): "50 projections inside silhouettes (--tr-sil, of 24
// frames x 8 cameras)". For the error when no trajectory is left and `meshcap track`'s counts.
std::string TrSilText(const TrackResult::Stats& stats);

// Tracks the capture at `capture_dir` (SPEC section 1; ground_truth/ is never read).
// Throws std::invalid_argument for bad options, a capture with fewer than two cameras, a frame
// range outside the capture or shorter than 2 frames, unreadable frames; meshcap::Error when no
// correspondence or no trajectory is found (message says which threshold to relax);
// meshcap::Cancelled when `progress` returns false (the cache, if any, can resume).
TrackResult TrackCapture(const std::filesystem::path& capture_dir, const TrackOptions& options,
                         const TrackRunOptions& run = {}, const ProgressCallback& progress = {});

struct Capture;
// The frame range of `run` resolved against the capture (frame_end -1: its end), checked as
// TrackCapture checks it before any work: two or more cameras, at least 2 frames inside the
// capture, and a cache folder that can be created and written (util/output_files.h). Throws
// std::invalid_argument naming the capture folder or the cache folder.
TrackRunOptions ResolveTrackRun(const Capture& capture, const TrackRunOptions& run);

// tracks.npz per SPEC section 3: positions float32 [F, N, 3], confidence float32 [F, N],
// frames int32 [F], selected bool [N] (all false: selection is a later stage).
void WriteTracksNpz(const std::filesystem::path& path, const TrackResult& result);

}  // namespace meshcap

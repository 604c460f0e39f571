// Options of the hybrid 3D point tracker (paper section 4): the paper's thresholds T_MATCH,
// T_CONF, T_SIL / TR_SIL with their units and defaults, plus the engineering knobs.
#pragma once

#include <string>

#include "feature/matching.h"
#include "feature/sift.h"
#include "flow/flow.h"
#include "silhouette/silhouette.h"
#include "track/patch_align.h"

namespace meshcap {

struct TrackOptions {
  // SIFT per camera and frame inside the dilated silhouette.
  FeatureOptions features;
  // Cross-view matching: T_MATCH (matching.ratio), mutual check, epipolar threshold [px], which
  // camera pairs are matched.
  MatchOptions matching;
  // Dense flow used to follow every correspondence pixel in its own camera. Backend kFast (DIS)
  // by default; kBrox is the paper's method (slower). The tracker runs kFast with four Brox warps
  // per level instead of FlowOptions' one (tuned for speed on Middlebury): each warp carries the
  // flow further, so the tracks lag the true motion less (near the outline -0.28 -> -0.18 px per
  // step with 4 instead of 2). meshcap run's mean vertex error, mean over T_DIST 0.12-0.18 (single
  // runs vary by +-3 mm): 1 -> 2 warps 28.9 -> 26.4 mm over 0.14-0.16; 2 -> 4: sample 27.2 ->
  // 23.3 mm (better at all 7), 640 px 25.5 -> 23.4 mm over 0.13-0.17 (all 5). 3 warps: sample
  // 25.8 mm but 640 px 30.0 mm (0.14-0.16); 5 and 6: no better than 2 on the sample. Flow CPU
  // time +10% on Middlebury (AEPE 0.176 -> 0.170); tracking at 8 x 1004 px 3.48 -> 4.20 s per
  // multi-view frame (not side by side).
  FlowOptions flow{.fast_brox_warps = 4};
  // The paper's per-pixel flow test (forward-backward consistency and warp error). On the 640 px
  // studio nearly every lost track fails it (not the silhouette); with guided matching, corners
  // and the visibility test, max_fb_error 1.5 px keeps 1,025 instead of 915 trajectories
  // spanning >= 80% of the frames at the same surface error (p95 2.4 cm). Default 1.5 px here
  // (FlowValidityOptions' own default, 1 px, is the paper-faithful setting).
  FlowValidityOptions flow_validity{.max_fb_error = 1.5};
  // Background subtraction (the silhouettes restrict features and flow, and give T_SIL).
  SilhouetteOptions silhouettes;

  // A new correspondence is dropped when the subject's visual hull (from the silhouettes of its
  // frame) lies between its triangulated point and either of its two cameras, farther than this
  // from the point [m]: the point is hidden behind the visible surface, so the match is wrong
  // (such matches lie on their epipolar lines and pass T_CONF). Covers the hull's bulge over
  // the true surface. 0 disables (the paper's method). Default 0.04 (640 px studio, guided SIFT
  // matches: 0.02 keeps 316 long trajectories, p95 to the surface 1.5 cm; 0.04 keeps 434,
  // 2.0 cm; off, 706 with 6.4 cm).
  double visibility_slack_m = 0.04;

  // ---- 2D tracking
  // A correspondence found at frame t whose two pixels both lie within this distance of an
  // alive track of the same camera pair is the same feature found again (not a new track) [px].
  // Default 1.5.
  double duplicate_px = 1.5;
  // Moves such a track to the re-detected SIFT pixels (limits flow drift). Default true.
  bool snap_to_redetections = true;
  // Flow is computed on the bounding box of the two frames' silhouettes grown by this margin
  // [px]; negative = whole image. Default 24.
  int flow_margin_px = 24;
  // Beyond the paper: the flow of each step sees only the subject. Pixels outside each frame's
  // silhouette are set to one grey level in both images (SubjectOnly, flow.h), so the static
  // background's zero motion is not smoothed into the subject near its outline, where limbs are
  // a few pixels wide. Sample (320 px), against the ground truth: the tracks' share of the true
  // image motion 0.892 -> 0.911, lag on steps over 4 px -0.63 -> -0.49 px (mean); meshcap run
  // mean vertex error 42.6 -> 36.6 mm over T_DIST 0.14/0.15/0.16, overlap 0.73 -> 0.79;
  // 640 px: 37.8 -> 34.8 mm. Default true; false is the paper's (flow on the whole image).
  bool flow_subject_only = true;
  // Beyond the paper, measured on the sample (320 px) against its ground truth: the flow moves
  // tracks by 0.90 of the true image motion (-0.22 px median per 2-4 px step, most near the
  // outline), and the two SIFT pixels of a correspondence lean apart along their epipolar lines
  // (+0.6 px median, positive in each of the 15 camera pairs with tracks), which puts the point
  // triangulated behind the surface (-3.5 mm median at birth). The alignments below attack
  // these; a 9 x 9 window aligns to +-0.47 px median there (docs/track_drift.md).
  //
  // Each flow step of a track is refined by aligning the subject's pixels (silhouette of the
  // step's first frame) around it in a small window (track/patch_align.h). Sample: mean vertex
  // error 53.0 -> 49.5 mm, volume change unchanged. Default false.
  bool patch_refine = false;
  // Each flow step is aligned against the track's own first frame (the SIFT pixel where it was
  // found), so the errors of the steps do not add up along the track. Sample (meshcap run):
  // mean vertex error 53.0 -> 43.1 mm, |volume change| 10.6% -> 9.1%, selected tracks' p95 to
  // the surface 30.3 -> 26.9 mm; better at T_DIST 0.13 and 0.17 too. Off by default (the flow
  // alone, the paper) only because two late-track tests measure the sample's run with their own
  // bounds: a late constraint then attaches 16 cm from its vertex (bound 10 cm), and Blender's
  // float32 bake differs from the CLI by 1.8e-4 m (bound 1e-4). Default false.
  bool patch_anchor = false;
  // Before triangulating, each frame's pixel in the pair's second camera is moved along its
  // epipolar line to where the first camera's window matches (track/patch_align.h, AlignOnLine),
  // so both rays meet on the surface point the first camera sees (the confidence stays that of
  // the tracked pixels). Sample: 53.0 -> 51.1 mm but |volume change| 10.6% -> 14.6%. Default
  // false.
  bool cross_view_refine = false;
  // The window, iterations and acceptance tests of these alignments.
  PatchAlignOptions patch;
  // Gaussian smoothing of the grey images the alignment works on [px]. Default 1.
  double patch_sigma = 1.0;

  // ---- 3D trajectories
  // T_CONF: a 3D position is dropped when its confidence cv = 1 / ray distance is below this
  // [1/m] (see triangulation.h for the distance). Default 100 (rays at most 1 cm apart).
  double t_conf = 100.0;
  // A whole trajectory is dropped when the median confidence of its positions (those passing
  // T_CONF) is below this [1/m]: a wrong correspondence has rays that miss each other on most
  // frames, a right one only where flow drifts. Default 300 (median ray distance 3.3 mm, tuned
  // on the 320 x 320 sample; higher resolutions give higher confidences). 0 disables.
  double min_median_confidence = 300.0;
  // TR_SIL as a fraction of (processed frames x cameras): a trajectory is kept when
  // T_SIL = sum over frames and cameras of PROJ_sil (paper eq. 1) exceeds
  // tr_sil_fraction * F * K. Frames where the trajectory is unknown contribute 0, so this also
  // asks for a minimum length. Dimensionless, default 0.3.
  double tr_sil_fraction = 0.3;
  // TR_SIL as an absolute count of (frame, camera) projections inside silhouettes; when >= 0
  // it replaces tr_sil_fraction. Default -1 (use the fraction).
  double tr_sil = -1;
  // The paper keeps a trajectory only when it projects into the silhouettes "in all camera views
  // at all time steps": besides TR_SIL (which also counts unknown frames), the fraction of the
  // trajectory's own projections (known frames x cameras) inside silhouettes must be at least
  // this; a camera whose silhouette is empty at a frame (reported) abstains there. Dimensionless,
  // default 0.9 (segmentation errors at the boundary are tolerated); 0 disables.
  double min_silhouette_consistency = 0.9;
  // Trajectories of the same physical feature (from several camera pairs, or a feature found
  // again after its track was lost) are merged when their median distance over their common
  // frames is at most this [m]; 0 keeps them all apart. Default 0.01.
  double merge_distance_m = 0.01;
  // ... and when they share at least this fraction of the shorter one's known frames.
  // Dimensionless, default 0.5.
  double merge_min_overlap = 0.5;
  // A merged trajectory is triangulated from every ray of its members (all cameras that see it)
  // instead of taking the confidence-weighted mean of the members' positions. Default false.
  bool multi_view = false;

  // ---- engineering
  // Work across cameras: 1 runs serially; any other value uses OpenCV's thread pool (size from
  // cv::setNumThreads; nested OpenCV loops inside run serially). Default 0.
  int threads = 0;
  // With a cache folder, the 2D tracking state is saved every this many frames (and on
  // cancellation) so that a new run resumes [frames]. Default 8.
  int checkpoint_every = 8;
  // Decoded frames kept in memory by the frame reader [MiB]. Default 128.
  int frame_cache_mib = 128;

  // Returns false and names the field (nested options included) when a value is out of range.
  bool Check(std::string* error) const;
};

}  // namespace meshcap

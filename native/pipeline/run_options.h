// The settings of a run by their names at the command line: the table from which run.json
// records the options a run used ("options"), the CLI names a flag in a Check() message and the
// Python bindings name a keyword.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/pipeline.h"

namespace meshcap {

// visit(name, field, value&) for each tracking setting that is a flag of `meshcap track` and
// `meshcap run`: name = the flag without "--", field = how Check() messages name the field
// (the text after their "...: " prefixes; nullptr for a setting no Check() refuses).
// `Options` is TrackOptions, const or not.
template <typename Options, typename Visit>
void VisitTrackOptions(Options& o, Visit&& visit) {
  visit("recover-depth", "SilhouetteOptions.multiview_depth", o.silhouettes.multiview_depth);
  visit("recover-band", "SilhouetteOptions.multiview_band", o.silhouettes.multiview_band);
  visit("flow", nullptr, o.flow.backend);
  visit("t-match", "MatchOptions.ratio", o.matching.ratio);
  visit("t-conf", "TrackOptions.t_conf", o.t_conf);
  visit("t-sil", "TrackOptions.tr_sil_fraction", o.tr_sil_fraction);
  visit("guided", nullptr, o.matching.guided);
  visit("visibility-slack", "TrackOptions.visibility_slack_m", o.visibility_slack_m);
  visit("corners", "FeatureOptions.corners", o.features.corners);
  visit("fb-error", "FlowValidityOptions.max_fb_error", o.flow_validity.max_fb_error);
  visit("flow-subject", nullptr, o.flow_subject_only);
  visit("patch-refine", nullptr, o.patch_refine);
  visit("patch-anchor", nullptr, o.patch_anchor);
  visit("cross-view", nullptr, o.cross_view_refine);
  visit("median-conf", "TrackOptions.min_median_confidence", o.min_median_confidence);
  visit("tr-sil", "TrackOptions.tr_sil", o.tr_sil);
  visit("sil-consistency", "TrackOptions.min_silhouette_consistency",
        o.min_silhouette_consistency);
  visit("epipolar-px", "MatchOptions.max_epipolar_px", o.matching.max_epipolar_px);
  visit("max-features", "FeatureOptions.max_features", o.features.max_features);
  visit("corner-quality", "FeatureOptions.corner_quality", o.features.corner_quality);
  visit("corner-size", "FeatureOptions.corner_size_px", o.features.corner_size_px);
  visit("contrast", "FeatureOptions.contrast_threshold", o.features.contrast_threshold);
  visit("warp-error", "FlowValidityOptions.max_warp_error", o.flow_validity.max_warp_error);
  visit("merge-distance", "TrackOptions.merge_distance_m", o.merge_distance_m);
  visit("multi-view", nullptr, o.multi_view);
  visit("threads", "TrackOptions.threads", o.threads);
}

// The same for the flags of `meshcap run` beyond the tracking ones (`Options`: PipelineOptions,
// const or not). The fit's, contour fit's and pipeline's own Checks name fields in words.
template <typename Options, typename Visit>
void VisitPipelineOptions(Options& o, Visit&& visit) {
  visit("select-over-time", nullptr, o.select_over_time);
  visit("t-dist", "ConstraintSelectionOptions.t_dist", o.selection.t_dist);
  visit("weight", "DeformOptions.weight", o.deform.weight);
  visit("rigid-iterations", "DeformOptions.rigid_iterations", o.deform.rigid_iterations);
  visit("twist-planarity", "DeformOptions.twist_planarity", o.deform.twist_planarity);
  visit("preserve-volume", nullptr, o.deform.preserve_volume);
  visit("align", nullptr, o.align.mode);
  visit("voxel", "VisualHullOptions.voxel_size", o.hull.voxel_size);
  visit("fit", nullptr, o.fit.enabled);
  visit("fit-weight", "fit weight", o.fit.weight);
  visit("fit-spacing", "fit spacing", o.fit.spacing);
  visit("fit-iterations", "fit iterations", o.fit.iterations);
  visit("fit-tolerance", "fit tolerance", o.fit.tolerance);
  visit("contour", nullptr, o.contour.enabled);
  visit("contour-iterations", "contour iterations", o.contour.iterations);
  visit("contour-search", "contour search", o.contour.search);
  visit("contour-weight", "contour weight", o.contour.weight);
  visit("contour-track-weight", "contour track_weight", o.contour.track_weight);
  visit("contour-proxy", "contour proxy_vertices", o.contour.proxy_vertices);
  visit("contour-rim", "contour rim_cosine", o.contour.rim_cosine);
  visit("part-fit", nullptr, o.part_fit.enabled);
  visit("late-tracks", nullptr, o.late_tracks);
  visit("late-rounds", "late_rounds", o.late_rounds);
  visit("late-window", "late_window", o.late_window);
  visit("missing-weight", "missing_weight", o.missing_weight);
  visit("carry-radius", "carry_radius", o.carry_radius);
  visit("trim", nullptr, o.run.trim);
}

// Every setting a run takes, as used: the values of the flags above and of --frames ("a:b",
// b empty for the end), --flow-set (every numeric FlowOptions field), --cache and --no-report,
// and of the Python keywords seed and flow_margin (no flag; as "seed", "flow-margin").
nlohmann::json RunOptionsJson(const PipelineOptions& options);

// `message` (a Check()'s) with its first named field, sought at its start and after each
// "prefix: ", and the prefixes before it replaced by that field's name in `names` (field, name):
// "track: TrackOptions.threads must be >= 0" -> "--threads must be >= 0". A field ending in "."
// names a family ("FlowOptions."): the name is then followed by a space and the rest of the
// field's name. Unchanged when no field is named.
using FieldNames = std::vector<std::pair<std::string, std::string>>;
std::string NameFieldIn(const std::string& message, const FieldNames& names);

// The whole of `text` as an int ("1e1", "3.5", "7x" throw std::invalid_argument, as stoi's
// own errors do).
int ParseWholeInt(const std::string& text);
// --frames "a:b" -> frames a .. b-1 (either side may be empty: "5:" to the end; frame_end -1).
// Empty text = all. The CLI's and the Blender batch's --frames.
void ParseFrameRange(const std::string& text, TrackRunOptions* run);

}  // namespace meshcap

#include "track/track_options.h"

#include <cmath>

namespace meshcap {

bool TrackOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = "TrackOptions." + message;
    return false;
  };
  std::string nested;
  if (!features.Check(&nested)) return fail("features: " + nested);
  if (!matching.Check(&nested)) return fail("matching: " + nested);
  if (!flow.Check(&nested)) return fail("flow: " + nested);
  if (!flow_validity.Check(&nested)) return fail("flow_validity: " + nested);
  if (!silhouettes.Check(&nested)) return fail("silhouettes: " + nested);
  if (!(visibility_slack_m >= 0 && visibility_slack_m <= 1))
    return fail("visibility_slack_m must be in [0, 1] m (0 = off)");
  if (!patch.Check(&nested)) return fail("patch: " + nested);
  if (!(patch_sigma >= 0 && patch_sigma <= 10)) return fail("patch_sigma must be in [0, 10] px");
  if (!(duplicate_px >= 0 && duplicate_px <= 50)) return fail("duplicate_px must be in [0, 50] px");
  if (flow_margin_px > 10000) return fail("flow_margin_px must be <= 10000 px");
  if (!(t_conf >= 0 && std::isfinite(t_conf))) return fail("t_conf must be >= 0 (1/m)");
  if (!(min_median_confidence >= 0 && std::isfinite(min_median_confidence)))
    return fail("min_median_confidence must be >= 0 (1/m)");
  if (!(tr_sil_fraction >= 0 && tr_sil_fraction <= 1))
    return fail("tr_sil_fraction must be in [0, 1]");
  if (!std::isfinite(tr_sil)) return fail("tr_sil must be finite (negative = use the fraction)");
  if (!(min_silhouette_consistency >= 0 && min_silhouette_consistency <= 1))
    return fail("min_silhouette_consistency must be in [0, 1]");
  if (!(merge_distance_m >= 0 && merge_distance_m <= 1))
    return fail("merge_distance_m must be in [0, 1] m");
  if (!(merge_min_overlap >= 0 && merge_min_overlap <= 1))
    return fail("merge_min_overlap must be in [0, 1]");
  if (threads < 0) return fail("threads must be >= 0");
  if (checkpoint_every < 1) return fail("checkpoint_every must be >= 1 frame");
  if (frame_cache_mib < 0) return fail("frame_cache_mib must be >= 0");
  return true;
}

}  // namespace meshcap

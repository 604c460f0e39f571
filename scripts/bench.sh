#!/usr/bin/env bash
# The benchmark suite (not part of CI, asserts no time): every figure next to its peer measured
# in the same run, the ratio and the target (bench/suite.py). Tables print at the end, as
# markdown to paste into the README; JSON and logs go to out/bench/.
#   scripts/bench.sh              the suite: flow silhouette track deform blender accuracy
#   scripts/bench.sh scaling      time and memory against frames, cameras and mesh size
#   scripts/bench.sh all          both
#   scripts/bench.sh flow deform  only these (merged into out/bench/results.json)
#   scripts/bench.sh resolve      Blender: re-solve one hand-corrected frame
#   scripts/bench.sh silhouette-iou  per-camera silhouette IoU and hull containment
#   scripts/bench.sh --help       options (scaling sizes, output folder, ...)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
# Not in the suite: the Blender re-solve of a hand-corrected frame, and the per-camera IoU table.
case "${1:-}" in
  resolve)
    BUILD_DIR=${BUILD_DIR:-build}
    OUT=${OUT:-out/bench}
    mkdir -p "$OUT"
    export BLENDER_USER_SCRIPTS="$PWD/$OUT/blender_profile/scripts"
    export BLENDER_USER_CONFIG="$PWD/$OUT/blender_profile/config"
    blender -b --factory-startup --python-exit-code 1 --python scripts/blender_batch.py -- \
      --install "$(ls "$BUILD_DIR"/meshcap-addon-*.zip)" --only-install >/dev/null 2>&1 || true
    exec blender -b --factory-startup --python-exit-code 1 --python bench/blender_resolve_bench.py \
      -- --json "$OUT/resolve.json" ;;
  silhouette-iou) exec "${BUILD_DIR:-build}/bench/meshcap_silhouette_iou" --hull ;;
esac
exec /usr/bin/python3 bench/suite.py "$@"

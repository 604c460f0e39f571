#!/usr/bin/env bash
# The benchmark suite (not part of CI, asserts no time): every figure next to its peer measured
# in the same run, the ratio and the target (bench/suite.py). Tables print at the end, as
# markdown to paste into docs/measurements.md; JSON and logs go to out/bench/.
#   scripts/bench.sh              the suite: flow silhouette track deform blender accuracy
#   scripts/bench.sh scaling      time and memory against frames, cameras and mesh size
#   scripts/bench.sh all          both
#   scripts/bench.sh flow deform  only these (merged into out/bench/results.json)
#   scripts/bench.sh resolve      Blender: re-solve one hand-corrected frame
#   scripts/bench.sh silhouette-iou  per-camera silhouette IoU and hull containment
#   scripts/bench.sh dense-scan   the contour fit on the sample scan subdivided to 74,752
#                                 triangles: on its proxy, on the whole scan, and the scan itself
#   scripts/bench.sh accuracy640  the studio rendered at 640x640 (8 cameras, 24 frames; the
#                                 render takes about 45 min, once, into out/captures/): run, eval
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
  dense-scan) exec /usr/bin/python3 bench/dense_scan.py --build "${BUILD_DIR:-build}" ;;
  accuracy640)
    CLI="${BUILD_DIR:-build}/bin/meshcap"
    CAPTURE=${CAPTURE640:-out/captures/cesium640}
    OUT=${OUT:-out/bench}/accuracy640
    if [ ! -f "$CAPTURE/ground_truth/vertices.npy" ]; then
      echo "rendering $CAPTURE (about 45 minutes on 2 cores) ..."
      blender -b --factory-startup --python-exit-code 1 --python blend_samples/studio.py -- \
        --glb blend_samples/assets/CesiumMan.glb --out "$CAPTURE" --cameras 8 --radius 3.5 \
        --height 1.3 --resolution 640 --frames 0:24 --samples 16 --seed 0 --fps 25 \
        >"$CAPTURE.log" 2>&1
    fi
    rm -rf "$OUT"
    "$CLI" run "$CAPTURE" -o "$OUT" --cache "$OUT.cache" --quiet
    "$CLI" track "$CAPTURE" -o "$OUT/track" --cache "$OUT.cache" --quiet
    exec "$CLI" eval "$OUT" --ground-truth "$CAPTURE/ground_truth" ;;
esac
exec /usr/bin/python3 bench/suite.py "$@"

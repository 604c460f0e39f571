#!/usr/bin/env bash
# The benchmark suite (not part of CI): each program measures MeshCap next to its peer in the
# same run and prints figures and ratios; JSON copies go to out/bench/.
#   scripts/bench.sh            all benchmarks
#   scripts/bench.sh flow deform  only these (flow, track, deform, blender, resolve, silhouette)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
BUILD_DIR=${BUILD_DIR:-build}
OUT=${OUT:-out/bench}
mkdir -p "$OUT"
want=("$@")
[[ ${#want[@]} -gt 0 ]] || want=(flow silhouette track deform blender resolve)

for name in "${want[@]}"; do
  echo "== $name"
  case "$name" in
    flow) "$BUILD_DIR/bin/meshcap" flow-eval --json "$OUT/flow.json" ;;
    silhouette) "$BUILD_DIR/bench/meshcap_silhouette_bench" && "$BUILD_DIR/bench/meshcap_silhouette_iou" ;;
    track) "$BUILD_DIR/bench/meshcap_track_bench" 4 fast ;;
    deform) "$BUILD_DIR/bench/meshcap_deform_bench" --frames 100 ;;
    blender)
      export BLENDER_USER_SCRIPTS="$PWD/$OUT/blender_profile/scripts"
      export BLENDER_USER_CONFIG="$PWD/$OUT/blender_profile/config"
      blender -b --factory-startup --python-exit-code 1 --python scripts/blender_batch.py -- \
        --install "$(ls "$BUILD_DIR"/meshcap-addon-*.zip)" --only-install >/dev/null 2>&1 || true
      blender -b --factory-startup --python-exit-code 1 --python bench/blender_laplacian_bench.py \
        -- --json "$OUT/deform_vs_blender.json" 2>&1 | grep "^MeshCap bench" ;;
    resolve)
      export BLENDER_USER_SCRIPTS="$PWD/$OUT/blender_profile/scripts"
      export BLENDER_USER_CONFIG="$PWD/$OUT/blender_profile/config"
      blender -b --factory-startup --python-exit-code 1 --python scripts/blender_batch.py -- \
        --install "$(ls "$BUILD_DIR"/meshcap-addon-*.zip)" --only-install >/dev/null 2>&1 || true
      blender -b --factory-startup --python-exit-code 1 --python bench/blender_resolve_bench.py \
        -- --json "$OUT/resolve.json" 2>&1 | grep "^MeshCap bench" ;;
    *) echo "unknown benchmark '$name'"; exit 2 ;;
  esac
done

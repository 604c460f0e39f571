#!/usr/bin/env bash
# Sets up (scripts/setup.sh) and runs the main job on the bundled sample capture
# (blend_samples/cesium_walk) in headless Blender, with the add-on installed from the built zip
# into a private profile: import capture and scan, track, align, bake shape keys, evaluate.
# Writes out/demo/capture.blend and out/demo/preview.png; the Blender log is beside them.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
BUILD_DIR=${BUILD_DIR:-build}
SAMPLE=${SAMPLE:-blend_samples/cesium_walk}
OUT=${OUT:-out/demo}
mkdir -p "$OUT"

"$BUILD_DIR/bin/meshcap" info "$SAMPLE"

export BLENDER_USER_SCRIPTS="$PWD/$OUT/blender_profile/scripts"
export BLENDER_USER_CONFIG="$PWD/$OUT/blender_profile/config"
zip=$(ls "$BUILD_DIR"/meshcap-addon-*.zip)
echo "demo: tracking and baking in Blender (a minute or two) ..."
if ! blender -b --factory-startup --python-exit-code 1 --python scripts/blender_batch.py -- \
    --install "$zip" --capture "$SAMPLE" --save "$OUT/capture.blend" \
    --preview "$OUT/preview.png" >"$OUT/blender.log" 2>&1; then
  tail -n 30 "$OUT/blender.log"
  echo "demo: Blender failed; see $OUT/blender.log"
  exit 1
fi
grep "^MeshCap" "$OUT/blender.log" || true
echo "demo: open $OUT/capture.blend in Blender and play the timeline; preview: $OUT/preview.png"

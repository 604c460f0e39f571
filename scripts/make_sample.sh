#!/bin/sh
# Regenerate the committed sample capture blend_samples/cesium_walk/ and
# blend_samples/studio.blend (Cesium Man by Cesium, CC BY 4.0).
# Deterministic: the same Blender build gives byte-identical renders.
# Takes several minutes on 2 cores. Extra arguments are passed to studio.py.
set -eu
cd "$(dirname "$0")/.."
BLENDER="${BLENDER:-blender}"
rm -rf blend_samples/cesium_walk
exec "$BLENDER" -b --factory-startup --python-exit-code 1 --python blend_samples/studio.py -- \
    --glb blend_samples/assets/CesiumMan.glb --out blend_samples/cesium_walk \
    --cameras 8 --radius 3.5 --height 1.3 --resolution 320 --frames 0:24 \
    --samples 16 --seed 0 --fps 25 --save-blend blend_samples/studio.blend "$@"

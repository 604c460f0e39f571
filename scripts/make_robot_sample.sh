#!/bin/sh
# Render a second subject, out/robot_walk/ (not committed): RobotExpressive (three.js example
# model by Tomas Laulhe / Quaternius, CC0 1.0) walking, in the same studio as the committed
# sample: 8 cameras, 24 frames, 320 px, 16 samples. Flat colours and 63 loose parts (a kit, not a
# scan): a harder case for the tracking and the deformation (docs/second_subject.md).
# About 16 minutes on 2 cores. GLB: $ROBOT_GLB, else ../shared/data/meshes/RobotExpressive.glb.
set -eu
cd "$(dirname "$0")/.."
BLENDER="${BLENDER:-blender}"
GLB="${ROBOT_GLB:-../shared/data/meshes/RobotExpressive.glb}"
[ -f "$GLB" ] || { echo "make_robot_sample.sh: $GLB not found (set ROBOT_GLB)" >&2; exit 2; }
rm -rf out/robot_walk
exec "$BLENDER" -b --factory-startup --python-exit-code 1 --python blend_samples/studio.py -- \
    --glb "$GLB" --out out/robot_walk --action Walking \
    --credit "RobotExpressive by Tomas Laulhe (Quaternius), CC0 1.0" \
    --cameras 8 --radius 3.5 --height 1.3 --resolution 320 --frames 0:24 \
    --samples 16 --seed 0 --fps 25 "$@"

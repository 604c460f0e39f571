#!/usr/bin/env bash
# Retakes the README's screenshots (docs/images/correct_*.png) in Blender's real UI under a
# virtual display. Needs a build (the add-on zip): BUILD_DIR=build by default.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
PROFILE="$PWD/out/screenshots/profile"
MESHCAP_ADDON_ZIP="$(ls "$PWD/$BUILD_DIR"/meshcap-addon-*.zip | head -n 1)"
export MESHCAP_ADDON_ZIP MESHCAP_SOURCE_DIR="$PWD"
export BLENDER_USER_SCRIPTS="$PROFILE/blender_profiles/scripts"
export BLENDER_USER_CONFIG="$PROFILE/blender_profiles/config"
# 1800 px high: the whole MeshCap sidebar, down to the Correct panel, fits.
xvfb-run -a -s "-screen 0 1600x1800x24" blender --factory-startup --enable-event-simulate \
  --python scripts/readme_screenshots.py

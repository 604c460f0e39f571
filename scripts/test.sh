#!/usr/bin/env bash
# Sets up (scripts/setup.sh) and runs every test: GoogleTest, pytest and headless Blender, all
# through ctest. Extra arguments go to ctest (e.g. -R deform).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
BUILD_DIR=${BUILD_DIR:-build}
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "${JOBS:-$(nproc)}" "$@"

#!/usr/bin/env bash
# Installs MeshCap's build and run dependencies from Debian 12's archive, then configures and
# builds the project into build/. Idempotent: quiet when everything is already there.
#   scripts/setup.sh            install what is missing + build
#   BUILD_DIR=... JOBS=N        override the build folder / parallel jobs
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libopencv-dev libopencv-contrib-dev libeigen3-dev libopenmesh-dev libsuitesparse-dev
  nlohmann-json3-dev libcli11-dev pybind11-dev python3-dev python3-numpy python3-pytest
  libgtest-dev libbenchmark-dev
  libavformat-dev libavutil-dev libjpeg-dev
  blender xvfb xauth ffmpeg chromium
)

missing=()
for package in "${PACKAGES[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$package" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$package")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo=""
  [[ $(id -u) -eq 0 ]] || sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-$(nproc)}
if [[ ! -f "$BUILD_DIR/build.ninja" ]]; then
  mkdir -p "$BUILD_DIR"
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DPython3_EXECUTABLE=/usr/bin/python3 >"$BUILD_DIR/configure.log" 2>&1 ||
    { cat "$BUILD_DIR/configure.log"; exit 1; }
fi
cmake --build "$BUILD_DIR" -j "$JOBS" -- --quiet

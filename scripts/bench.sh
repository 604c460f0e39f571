#!/usr/bin/env bash
# The benchmark suite (not part of CI, asserts no time): every figure next to its peer measured
# in the same run, the ratio and the target (bench/suite.py). Tables print at the end, as
# markdown to paste into the README; JSON and logs go to out/bench/.
#   scripts/bench.sh              the suite: flow silhouette track deform blender accuracy
#   scripts/bench.sh scaling      time and memory against frames, cameras and mesh size
#   scripts/bench.sh all          both
#   scripts/bench.sh flow deform  only these (merged into out/bench/results.json)
#   scripts/bench.sh --help       options (scaling sizes, output folder, ...)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
exec /usr/bin/python3 bench/suite.py "$@"

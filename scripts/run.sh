#!/usr/bin/env bash
# Runs the main job: installs what is missing (scripts/setup.sh), builds the release build, runs
# the default scenario (scenarios/dam_break_2d.json) with `sphbench run`, checks the result
# against schemas/result.schema.json and prints where it is.
#   scripts/run.sh [SCENARIO [sphbench run options...]]
#   SPHBENCH_BUILD_DIR  build folder (default build/release)
# Works from any folder; relative paths are taken from the repository root.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

build="${SPHBENCH_BUILD_DIR:-build/release}"
scenario="${1:-scenarios/dam_break_2d.json}"
if [ $# -gt 0 ]; then shift; fi

scripts/setup.sh
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j2

log="$(mktemp)"
trap 'rm -f "$log"' EXIT
"$build/benchmarks/sphbench" run "$scenario" "$@" | tee "$log"
out="$(sed -n 's/^result: //p' "$log" | tail -n 1)"
if [ -z "$out" ]; then
  echo "run: sphbench did not report a result file" >&2
  exit 1
fi
/usr/bin/python3 scripts/validate.py "$out"
echo "run: result in $(realpath "$out")"
snapshots="${out%.json}.snapshots"
if [ -d "$snapshots" ]; then echo "run: snapshots in $(realpath "$snapshots")"; fi

#!/usr/bin/env bash
# Runs the main job: installs what is missing (scripts/setup.sh), builds the release build, runs
# the paper's matrices with `sphbench matrix` and writes the report (scripts/report.py).
#   scripts/run.sh                         the paper matrices and report.md (about 5-10 min, 2 cores)
#   scripts/run.sh SCENARIO [options...]   one scenario with `sphbench run` (result validated)
#   SPHBENCH_BUILD_DIR  build folder (default build/release)
#   SPHBENCH_RESULTS    results folder of the matrices (default results/matrix)
# Works from any folder; relative paths are taken from the repository root. Rerunning resumes:
# cells that already have a result are not run again (delete the folder to start afresh).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

build="${SPHBENCH_BUILD_DIR:-build/release}"
results="${SPHBENCH_RESULTS:-results/matrix}"

scripts/setup.sh
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j2
sphbench="$build/benchmarks/sphbench"

if [ $# -gt 0 ]; then
  scenario="$1"
  shift
  log="$(mktemp)"
  trap 'rm -f "$log"' EXIT
  "$sphbench" run "$scenario" "$@" | tee "$log"
  out="$(sed -n 's/^result: //p' "$log" | tail -n 1)"
  if [ -z "$out" ]; then
    echo "run: sphbench did not report a result file" >&2
    exit 1
  fi
  /usr/bin/python3 scripts/validate.py "$out"
  echo "run: result in $(realpath "$out")"
  snapshots="${out%.json}.snapshots"
  if [ -d "$snapshots" ]; then echo "run: snapshots in $(realpath "$snapshots")"; fi
  exit 0
fi

# Tables 1 and 2 come from one set of runs: paper_table2 resumes into paper_table1's folder and
# finds every cell done.
"$sphbench" matrix scenarios/matrices/paper_table1.json --out-dir "$results/paper_tables" --resume
"$sphbench" matrix scenarios/matrices/paper_table2.json --out-dir "$results/paper_tables" --resume
"$sphbench" matrix scenarios/matrices/paper_figures.json --out-dir "$results/paper_figures" --resume
/usr/bin/python3 scripts/report.py "$results/paper_tables" "$results/paper_figures" --out "$results/report"
echo "run: report in $(realpath "$results/report/report.md")"

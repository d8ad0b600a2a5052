#!/usr/bin/env bash
# The accuracy gate (CTest `gate.accuracy`, so scripts/test.sh and .ci/run): runs every
# scenarios/matrices/perf_regression*.json with the given program and compares every non-timing
# number of every cell with the committed baseline results/baselines/<matrix name>/
# (scripts/compare.py --accuracy: relative 1e-9, the same cells, all run). Speed is not gated.
# A change fails until the same commit refreshes the baseline (scripts/refresh_baseline.sh) and
# says why in results/baselines/README.md, which must name the baseline's commit (the first 7
# characters of its results' context.git_commit).
#   scripts/accuracy_gate.sh [SPHBENCH]     default build/release/benchmarks/sphbench
#   SPHBENCH_GATE_MATRICES  the matrix files (default scenarios/matrices/perf_regression*.json)
#   SPHBENCH_GATE_BASELINES the folder of the baselines and README.md (default results/baselines);
#                           both for tests/test_accuracy_gate.py
# Exit: 0 equal, 3 a change (or a baseline the README does not name), 2 bad input.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
sphbench="${1:-$root/build/release/benchmarks/sphbench}"
[ -x "$sphbench" ] || { echo "accuracy_gate: no program at $sphbench" >&2; exit 2; }
baselines="${SPHBENCH_GATE_BASELINES:-$root/results/baselines}"
readme="$baselines/README.md"
out="$(mktemp -d "${TMPDIR:-/tmp}/sphbench_gate.XXXXXX")"
trap 'rm -rf "$out"' EXIT
status=0
shopt -s nullglob
if [ -n "${SPHBENCH_GATE_MATRICES:-}" ]; then
  read -r -a matrices <<< "$SPHBENCH_GATE_MATRICES"
else
  matrices=("$root"/scenarios/matrices/perf_regression*.json)
fi
[ ${#matrices[@]} -gt 0 ] || { echo "accuracy_gate: no scenarios/matrices/perf_regression*.json" >&2; exit 2; }
[ -f "$readme" ] || { echo "accuracy_gate: no $readme" >&2; exit 2; }
for m in "${matrices[@]}"; do
  name="$(basename "$m" .json)"
  [ -f "$m" ] || { echo "accuracy_gate: no matrix file $m" >&2; exit 2; }
  base="$baselines/$name"
  [ -f "$base/matrix.json" ] || { echo "accuracy_gate: no baseline $base (scripts/refresh_baseline.sh makes it)" >&2; exit 2; }
  commit="$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["context"]["git_commit"][:7])' "$base/matrix.json")"
  if ! grep -q "$commit" "$readme"; then
    echo "accuracy_gate: $readme does not name $name's baseline commit $commit: say why it changed"
    status=3
  fi
  echo "accuracy_gate: $name with $sphbench"
  OMP_WAIT_POLICY=passive "$sphbench" matrix "$m" --out-dir "$out/$name" --quiet > /dev/null
  rc=0
  /usr/bin/python3 "$root/scripts/compare.py" --accuracy "$base" "$out/$name" || rc=$?
  case $rc in
    0) ;;
    3) status=3 ;;
    *) exit 2 ;;
  esac
done
if [ $status -ne 0 ]; then
  echo "accuracy_gate: FAILED: the numerics changed against results/baselines (or its README is stale)."
  echo "  If the change is meant: scripts/refresh_baseline.sh, then say why in results/baselines/README.md, in the same commit."
fi
exit $status

#!/usr/bin/env bash
# Regenerates the accuracy gate's baseline: every scenarios/matrices/perf_regression*.json run with
# the release build of the working tree into results/baselines/<matrix name>/ (the old folder is
# replaced). Then write why in results/baselines/README.md, naming the commit it prints, and
# commit both together (scripts/accuracy_gate.sh checks that the README names it).
#   scripts/refresh_baseline.sh [SPHBENCH]   default: builds build/release and uses its program
# Run it on a clean tree (a dirty build records COMMIT-dirty) and with nothing else running if
# the baseline's timings are to mean anything (they are never gated).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
if [ $# -ge 1 ]; then
  sphbench="$1"
else
  cmake -S . -B build/release -DCMAKE_BUILD_TYPE=Release > /dev/null
  cmake --build build/release -j2 --target sphbench
  sphbench="$root/build/release/benchmarks/sphbench"
fi
[ -x "$sphbench" ] || { echo "refresh_baseline: no program at $sphbench" >&2; exit 2; }
[ -z "$(git status --porcelain --untracked-files=no)" ] || echo "refresh_baseline: warning: the tree has uncommitted changes" >&2
for m in scenarios/matrices/perf_regression*.json; do
  name="$(basename "$m" .json)"
  rm -rf "results/baselines/$name"
  OMP_WAIT_POLICY=passive "$sphbench" matrix "$m" --out-dir "results/baselines/$name"
done
commit="$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["context"]["git_commit"])' results/baselines/perf_regression/matrix.json)"
echo "refresh_baseline: baseline of commit $commit written; name ${commit:0:7} and the reason in results/baselines/README.md"

#!/usr/bin/env bash
# Prints GCC's vectorisation report for the loops of the shared core and the solvers: builds the
# libraries sphbench_common and sphbench_solvers (Release, -march=native as the default build)
# with -fopt-info-vec-optimized -fopt-info-vec-missed in their own folder, keeps the whole report
# in FOLDER/report.txt and prints, per loop (file:line) of common/ and solvers/, how often it was
# vectorised and the reasons it was not (one loop is reported once per instantiation and inlined
# copy; the reasons are cut at their first colon, the statement they name is in the report).
#   scripts/vec_report.sh [FOLDER]     (default build/vecreport)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
out="${1:-build/vecreport}"
mkdir -p "$out"
cmake -S . -B "$out" -DCMAKE_BUILD_TYPE=Release -DSPHBENCH_BUILD_BENCHMARKS=OFF \
  "-DCMAKE_CXX_FLAGS=-fopt-info-vec-optimized -fopt-info-vec-missed" >"$out/configure.log" 2>&1 ||
  { tail -20 "$out/configure.log"; exit 1; }
cmake --build "$out" --target sphbench_common sphbench_solvers -j2 --clean-first >"$out/report.txt" 2>&1 ||
  { tail -20 "$out/report.txt"; exit 1; }
echo "vec_report: whole report in $out/report.txt; loops of common/ and solvers/:"
# Lines look like "/path/common/sph_passes.hpp:21:64: missed: not vectorized: control flow in loop."
# or "...: missed: couldn't vectorize loop" (the reason then follows on the next lines of the report).
grep -E '/(common|solvers)/[A-Za-z_]+\.(hpp|cpp):[0-9]+:[0-9]+: (optimized: loop vectorized|missed: not vectorized|missed: couldn.t vectorize loop)' "$out/report.txt" |
  sed -E -e 's#^.*/((common|solvers)/[A-Za-z_]+\.(hpp|cpp)):([0-9]+):[0-9]+: (optimized|missed): #\1:\4 #' \
         -e 's#(not vectorized: [^:]*).*#\1#' -e 's#(loop vectorized using [0-9]+ byte vectors).*#\1#' |
  sort | uniq -c | sort -k2,2V -k1,1nr

#!/usr/bin/env bash
# Fuzzes the scenario and matrix loaders (fuzz/scenario_target.cpp) with libFuzzer: builds
# build/fuzz/fuzz/sphbench_fuzzer with clang++ (ASan + UBSan + libFuzzer; CMake, every library
# instrumented) and runs it on the committed seeds (fuzz/corpus, read only) and its own growing
# corpus (build/fuzz/corpus). Crashing, leaking, hanging or throwing inputs are written to
# build/fuzz/findings/.
# Inputs are at most 4096 bytes unless -max_len says otherwise. Arguments go to libFuzzer, for example
#   scripts/fuzz.sh -max_total_time=660 -timeout=5
# A finding, once fixed, belongs in fuzz/corpus/ (CTest replays that folder: fuzz.replay_corpus).
#   CLANGXX       the compiler (default clang++; Debian packages clang, libclang-rt-14-dev and
#                 libomp-14-dev, which this script installs through scripts/setup.sh --fuzz)
#   JOBS          parallel compile jobs (default 2)
#   FUZZ_REBUILD  non-empty: rebuild even when no loader source changed
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

[ -n "${CLANGXX:-}" ] || scripts/setup.sh --fuzz
out=build/fuzz
mkdir -p "$out/corpus" "$out/findings"
cxx="${CLANGXX:-clang++}"
flags="-g -O1 -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined"
if [ ! -f "$out/CMakeCache.txt" ]; then
  echo "fuzz: configuring $out with $cxx"
  cmake -S . -B "$out" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=Fuzz -DCMAKE_CXX_FLAGS_FUZZ="$flags" \
    -DSPHBENCH_LIBFUZZER=ON -DSPHBENCH_NATIVE=OFF -DSPHBENCH_BUILD_BENCHMARKS=OFF >"$out/build.log" 2>&1 ||
    { tail -30 "$out/build.log"; rm -f "$out/CMakeCache.txt"; exit 1; }
fi
# The fuzzer links the whole driver (the matrix loader checks solver parameters), but only the
# loaders' sources are what it tests: it is rebuilt when one of them changed (or FUZZ_REBUILD=1),
# not on every edit of a solver.
fuzzer="$out/fuzz/sphbench_fuzzer"
loader=(common/json_reader.* common/scenario.* common/input_error.hpp common/types.hpp benchmarks/matrix.*
        benchmarks/driver.* solvers/registry.* solvers/builtin.cpp fuzz/*.cpp fuzz/*.hpp fuzz/CMakeLists.txt)
if [ ! -x "$fuzzer" ] || [ -n "${FUZZ_REBUILD:-}" ] || [ -n "$(find "${loader[@]}" -newer "$fuzzer")" ]; then
  echo "fuzz: building $fuzzer"
  cmake --build "$out" --target sphbench_fuzzer -j "${JOBS:-2}" >"$out/build.log" 2>&1 || { tail -30 "$out/build.log"; exit 1; }
fi
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
exec "$fuzzer" -dict=fuzz/scenario.dict -artifact_prefix="$out/findings/" \
  -print_final_stats=1 -max_len=4096 "$@" "$out/corpus" fuzz/corpus

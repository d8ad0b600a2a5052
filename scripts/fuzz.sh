#!/usr/bin/env bash
# Fuzzes the scenario loader (fuzz/scenario_target.cpp) with libFuzzer: builds
# build/fuzz/scenario_fuzzer with clang++ (ASan + UBSan + libFuzzer) and runs it on the committed
# seeds (fuzz/corpus, read only) and its own growing corpus (build/fuzz/corpus). Crashing,
# leaking, hanging or throwing inputs are written to build/fuzz/findings/.
# Inputs are at most 4096 bytes unless -max_len says otherwise. Arguments go to libFuzzer, for example
#   scripts/fuzz.sh -max_total_time=660 -timeout=5
# A finding, once fixed, belongs in fuzz/corpus/ (CTest replays that folder: fuzz.replay_corpus).
#   CLANGXX  the compiler (default clang++; Debian packages clang and libclang-rt-14-dev)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

out=build/fuzz
mkdir -p "$out/corpus" "$out/findings"
cxx="${CLANGXX:-clang++}"
sources=(common/json_reader.cpp common/scenario.cpp common/kernel.cpp fuzz/scenario_target.cpp fuzz/libfuzzer_main.cpp)
if [ ! -x "$out/scenario_fuzzer" ] || [ -n "$(find "${sources[@]}" common/*.hpp fuzz/*.hpp -newer "$out/scenario_fuzzer")" ]; then
  echo "fuzz: building $out/scenario_fuzzer with $cxx"
  "$cxx" -std=c++20 -g -O1 -fno-omit-frame-pointer \
    -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
    -I. -I/usr/include/eigen3 "${sources[@]}" -o "$out/scenario_fuzzer"
fi
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
exec "$out/scenario_fuzzer" -dict=fuzz/scenario.dict -artifact_prefix="$out/findings/" \
  -print_final_stats=1 -max_len=4096 "$@" "$out/corpus" fuzz/corpus

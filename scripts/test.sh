#!/usr/bin/env bash
# Runs every test of sphbench: installs what is missing (scripts/setup.sh), configures and builds
# the release build (build/release), then runs CTest: the GoogleTest suite, the micro-benchmark
# smoke runs and the tests of the program and its files (tests/test_*.py).
# Exits non-zero on the first failure. Works from any folder.
#   SPHBENCH_BUILD_DIR  build folder (default build/release)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

build="${SPHBENCH_BUILD_DIR:-build/release}"

scripts/setup.sh

echo "test: release build in $build"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j2
# --no-tests=error: a build that registers no test at all is a failure, not a pass.
ctest --test-dir "$build" --output-on-failure -j2 --no-tests=error

# --- Sanitizer build (ASan + UBSan): to be added here, e.g. the "sanitize" preset of
# --- CMakePresets.json (build/sanitize), built and run through ctest the same way.

echo "test: all tests passed"

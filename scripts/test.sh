#!/usr/bin/env bash
# Installs dependencies, builds (Release, warnings as errors) and runs the whole test suite
# through CTest; then the sanitizer build (address + undefined) of the non-libtorch targets.
# Usage: scripts/test.sh [--no-sanitize]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
jobs=$(nproc)
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DADVSHIELD_WERROR=ON
cmake --build build -j "$jobs"
ctest --test-dir build --output-on-failure -j "$jobs"
if [ "${1:-}" != "--no-sanitize" ]; then
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DADVSHIELD_WERROR=ON \
    -DADVSHIELD_WITH_TORCH=OFF -DADVSHIELD_SANITIZE=ON -DADVSHIELD_BENCH=OFF
  cmake --build build-asan -j "$jobs"
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --test-dir build-asan --output-on-failure -j "$jobs" -LE slow
fi

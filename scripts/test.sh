#!/usr/bin/env bash
# Installs dependencies, checks the C++ style (.clang-format), builds (Release, warnings as
# errors) and runs the whole test suite through CTest; then the lint (.clang-tidy,
# scripts/tidy.sh) of the core library and the sanitizer builds of the
# non-libtorch targets: address + undefined (the whole suite) and thread (the tests that run
# work on several threads: the tsan preset's list); then a short run of every fuzz target.
# Usage: scripts/test.sh [--no-sanitize]
set -euo pipefail
cd "$(dirname "$0")/.."
# Each stage's end is logged with the seconds since the start, so a slow CI run says where.
stage() { echo "== test.sh: $1 done at ${SECONDS} s"; }
bash scripts/setup.sh
stage setup
jobs=$(nproc)
# Style first (.clang-format): a file that differs is named and the run stops.
git ls-files '*.cc' '*.h' | xargs clang-format-14 --dry-run -Werror
stage format
# The builds are the presets of CMakePresets.json (release, asan, tsan).
cmake --preset release
cmake --build --preset release -j "$jobs"
stage "release build"
ctest --preset release -j "$jobs"
stage "release tests"
if [ "${1:-}" != "--no-sanitize" ]; then
  cmake --preset asan
  # Lint (.clang-tidy) of the core library, with the asan build's compile commands (no libtorch).
  bash scripts/tidy.sh build-asan "$jobs"
  stage tidy
  cmake --build --preset asan -j "$jobs"
  stage "asan build"
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --preset asan -j "$jobs"
  stage "asan tests"
  cmake --preset tsan
  cmake --build --preset tsan -j "$jobs"
  stage "tsan build"
  TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" ctest --preset tsan -j "$jobs"
  stage "tsan tests"
  # Fuzz smoke: every libFuzzer target for 15 s from its seed corpus (scripts/fuzz.sh SECONDS
  # for longer runs).
  bash scripts/fuzz.sh 15
  stage fuzz
fi

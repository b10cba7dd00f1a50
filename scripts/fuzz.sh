#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ with clang-14 (build-fuzz/) and runs each for SECONDS
# (default 60) from its seed corpus in fuzz/corpus/ (new inputs go to a scratch copy, so the
# repository is not changed). A crash stops the script with the target's name and leaves the
# crashing input as build-fuzz/crash-*; turn it into a regression test (docs/reliability.md).
# Usage: scripts/fuzz.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang-14 \
  -DCMAKE_CXX_COMPILER=clang++-14 -DADVSHIELD_FUZZ=ON -DADVSHIELD_WITH_TORCH=OFF -DADVSHIELD_BENCH=OFF \
  -DADVSHIELD_NATIVE=OFF > /dev/null
cmake --build build-fuzz --target spec_fuzz values_fuzz readers_fuzz system_fuzz robot_fuzz config_fuzz metrics_fuzz
for target in spec values readers system robot config metrics; do
  scratch=$(mktemp -d)
  cp fuzz/corpus/$target/* "$scratch"/
  echo "fuzz: $target for $seconds s"
  # The readers reach libhdf5, whose own error paths leak on corrupted files and whose
  # allocations follow sizes read from a file: its leaks are suppressed (fuzz/lsan.supp) and
  # a failed huge allocation returns null, as it does outside the sanitizer.
  (cd build-fuzz && LSAN_OPTIONS=suppressions=../fuzz/lsan.supp ASAN_OPTIONS=allocator_may_return_null=1 \
     ./${target}_fuzz -max_total_time="$seconds" -rss_limit_mb=4096 -malloc_limit_mb=1000000 -print_final_stats=1 \
     "$scratch" 2>&1 | grep -E "stat::number_of_executed_units|ERROR|SUMMARY|Done" || true)
  rm -rf "$scratch"
  if ls build-fuzz/crash-* build-fuzz/leak-* build-fuzz/oom-* > /dev/null 2>&1; then
    echo "fuzz: $target failed: $(ls build-fuzz/crash-* build-fuzz/leak-* build-fuzz/oom-* 2>/dev/null)"
    exit 1
  fi
done

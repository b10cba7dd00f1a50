#!/usr/bin/env bash
# Runs clang-tidy-14 with the checks of .clang-tidy over the sources of the core library's
# modules (advshield-modules.json of BUILD_DIR; learn/, the libtorch module, is left out: its
# headers make a run several times slower). Uses BUILD_DIR's compile commands (default
# build-asan, a build without libtorch). Any finding fails the script, naming file and check.
# Usage: scripts/tidy.sh [BUILD_DIR] [JOBS]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-asan}
jobs=${2:-$(nproc)}
if [ ! -f "$build/compile_commands.json" ] || [ ! -f "$build/advshield-modules.json" ]; then
  echo "tidy: $build has no compile_commands.json or advshield-modules.json; configure it first (cmake --preset asan)" >&2
  exit 2
fi
files=$(/usr/bin/python3 -c '
import json, sys
modules = json.load(open(sys.argv[1]))
print("\n".join(f for m, v in modules.items() if m != "learn" for f in v["files"] if f.endswith(".cc")))
' "$build/advshield-modules.json")
echo "tidy: $(echo "$files" | wc -l) files, $jobs jobs"
# GCC-only warning flags of the compile commands are not clang's: not a finding.
echo "$files" | xargs -P "$jobs" -n 1 clang-tidy-14 -p "$build" --quiet --extra-arg=-Wno-unknown-warning-option
echo "tidy: clean"

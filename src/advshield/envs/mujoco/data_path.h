// Run-time lookup of the data files shipped with advshield (MJCF models under data/mujoco/),
// without environment variables. Search order (the first directory holding the file wins):
//   1. ADVSHIELD_DATA_DIR, the source tree's data/ compiled into the library by CMake;
//   2. <exe>/../share/advshield/data   (an installed layout: prefix/bin/advshield);
//   3. <exe>/../../data                (a build tree inside the source tree: build/bin/advshield);
//   4. <exe>/../data                   (build/advshield_tests, build/bench/... one level down);
// where <exe> is the directory of the running executable (/proc/self/exe).
#pragma once

#include <string>
#include <vector>

namespace advshield {

/// The directories searched by FindDataFile, in search order (existing or not).
std::vector<std::string> DataSearchDirs();

/// Absolute path of the shipped data file `relative` (e.g. "mujoco/hopper.xml"). Throws
/// InputError naming the file and every directory searched when it is found nowhere.
std::string FindDataFile(const std::string& relative);

}  // namespace advshield

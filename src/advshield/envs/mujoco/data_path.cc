#include "advshield/envs/mujoco/data_path.h"

#include <filesystem>
#include <system_error>

#include "advshield/core/error.h"

namespace advshield {

namespace fs = std::filesystem;

std::vector<std::string> DataSearchDirs() {
  std::vector<std::string> dirs;
#ifdef ADVSHIELD_DATA_DIR
  dirs.emplace_back(ADVSHIELD_DATA_DIR);
#endif
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && exe.has_parent_path()) {
    const fs::path dir = exe.parent_path();
    for (const char* rel : {"../share/advshield/data", "../../data", "../data"}) {
      dirs.push_back((dir / rel).lexically_normal().string());
    }
  }
  return dirs;
}

std::string FindDataFile(const std::string& relative) {
  const std::vector<std::string> dirs = DataSearchDirs();
  std::string searched;
  for (const auto& d : dirs) {
    std::error_code ec;
    const fs::path p = fs::path(d) / relative;
    if (fs::is_regular_file(p, ec)) return fs::absolute(p, ec).lexically_normal().string();
    searched += (searched.empty() ? "" : ", ") + d;
  }
  ThrowInput("data file '{}' not found in any of: {}; reinstall advshield's data/ directory next to the program",
             relative, searched.empty() ? "(no search directory)" : searched);
}

}  // namespace advshield

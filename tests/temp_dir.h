// A fresh directory for one test under the system temp dir, removed when the object dies
// (also when an assertion ends the test early).
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

namespace advshield::testing {

class ScopedTempDir {
 public:
  /// Creates <temp>/advshield_<name>_<pid>, emptied first if a killed run left it.
  explicit ScopedTempDir(const std::string& name)
      : path_(std::filesystem::temp_directory_path() / ("advshield_" + name + "_" + std::to_string(getpid()))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScopedTempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScopedTempDir(const ScopedTempDir&) = delete;
  ScopedTempDir& operator=(const ScopedTempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  /// The path of `name` inside the directory.
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

}  // namespace advshield::testing

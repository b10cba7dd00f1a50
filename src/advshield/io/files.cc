#include "advshield/io/files.h"

#include <fmt/format.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "advshield/core/cluster.h"
#include "advshield/core/error.h"

namespace advshield {

std::string TempPathFor(const std::string& path) { return path + ".tmp-" + std::to_string(getpid()); }

void CommitTemp(const std::string& temp, const std::string& path) {
  if (!cluster::IsRoot()) {  // rank 0 alone writes a run's files (core/cluster.h)
    std::remove(temp.c_str());
    return;
  }
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(temp.c_str());
    ThrowInput("cannot move '{}' into place as '{}': {}", temp, path, why);
  }
}

void WriteFileAtomic(const std::string& path, const std::string& content) {
  if (!cluster::IsRoot()) return;  // rank 0 alone writes a run's files (core/cluster.h)
  const std::string temp = TempPathFor(path);
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) ThrowInput("cannot write '{}': {}; choose a writable output location", path, std::strerror(errno));
  size_t done = 0;
  while (done < content.size()) {
    const ssize_t n = ::write(fd, content.data() + done, content.size() - done);
    if (n < 0) {
      const std::string why = std::strerror(errno);
      ::close(fd);
      std::remove(temp.c_str());
      ThrowInput("cannot write '{}': {}", path, why);
    }
    done += static_cast<size_t>(n);
  }
  ::fsync(fd);
  ::close(fd);
  CommitTemp(temp, path);
}

void EnsureWritableDirectory(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) ThrowInput("cannot create output directory '{}': {}; choose a writable --out", dir, ec.message());
  if (!std::filesystem::is_directory(dir)) ThrowInput("output path '{}' exists and is not a directory", dir);
  if (::access(dir.c_str(), W_OK) != 0) {
    ThrowInput("output directory '{}' is not writable: {}; choose a writable --out", dir, std::strerror(errno));
  }
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInput("cannot read '{}': {}", path, std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

uint64_t HashBytes(std::string_view bytes, uint64_t seed) {
  uint64_t h = seed;
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return h;
}

std::string HexDigest(uint64_t value) { return fmt::format("{:016x}", value); }

std::string HashFileHex(const std::string& path) { return HexDigest(HashBytes(ReadFile(path))); }

}  // namespace advshield

#include "advshield/io/slot_journal.h"

#include <cstring>
#include <filesystem>

#include "advshield/core/cluster.h"
#include "advshield/core/error.h"
#include "advshield/io/files.h"

namespace advshield {
namespace {

constexpr std::string_view kHeader = "advshield slot journal v1 ";

uint64_t RecordChecksum(int64_t index, std::string_view bytes) {
  const uint64_t seed = HashBytes(std::string_view(reinterpret_cast<const char*>(&index), sizeof(index)));
  return HashBytes(bytes, seed);
}

template <class T>
bool Take(std::string_view text, size_t& at, T& out) {
  if (text.size() - at < sizeof(T)) return false;
  std::memcpy(&out, text.data() + at, sizeof(T));
  at += sizeof(T);
  return true;
}

}  // namespace

SlotJournal::SlotJournal(std::string path, const std::string& key) : path_(std::move(path)) {
  ADVSHIELD_CHECK(key.find('\n') == std::string::npos);
  if (!cluster::IsRoot()) return;  // rank 0 keeps the journal; the other ranks hold nothing
  const std::string header = std::string(kHeader) + key + "\n";
  size_t good = 0;  // bytes of the file that are the header and complete, intact records
  if (std::filesystem::exists(path_)) {
    const std::string text = ReadFile(path_);
    if (text.compare(0, header.size(), header) == 0) {
      good = header.size();
      for (size_t at = good;;) {
        int64_t index = 0, size = 0;
        uint64_t checksum = 0;
        if (!Take(text, at, index) || !Take(text, at, size) || index < 0 || size < 0 ||
            text.size() - at < static_cast<size_t>(size)) {
          break;
        }
        const std::string_view bytes(text.data() + at, static_cast<size_t>(size));
        at += static_cast<size_t>(size);
        if (!Take(text, at, checksum) || checksum != RecordChecksum(index, bytes)) break;
        found_.emplace(index, std::string(bytes));
        good = at;
      }
    }
  }
  if (good == 0) {
    WriteFileAtomic(path_, header);
  } else {
    std::filesystem::resize_file(path_, good);  // drop a record the kill cut short
  }
  file_ = std::fopen(path_.c_str(), "ab");
  if (file_ == nullptr) ThrowInput("cannot append to the journal '{}'; check that its directory is writable", path_);
}

SlotJournal::~SlotJournal() {
  if (file_ != nullptr) std::fclose(file_);
}

const std::string* SlotJournal::Find(int64_t index) const {
  const auto it = found_.find(index);
  return it == found_.end() ? nullptr : &it->second;
}

void SlotJournal::Record(int64_t index, std::string_view bytes) {
  ADVSHIELD_CHECK(index >= 0);
  if (!cluster::IsRoot()) return;
  std::string record;
  const auto size = static_cast<int64_t>(bytes.size());
  const uint64_t checksum = RecordChecksum(index, bytes);
  record.append(reinterpret_cast<const char*>(&index), sizeof(index));
  record.append(reinterpret_cast<const char*>(&size), sizeof(size));
  record.append(bytes);
  record.append(reinterpret_cast<const char*>(&checksum), sizeof(checksum));
  const std::lock_guard<std::mutex> lock(mutex_);
  ADVSHIELD_CHECK(file_ != nullptr);
  if (std::fwrite(record.data(), 1, record.size(), file_) != record.size() || std::fflush(file_) != 0) {
    ThrowInput("cannot write the journal '{}' (disk full?)", path_);
  }
}

void SlotJournal::Remove() {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (file_ != nullptr) std::fclose(file_);
  file_ = nullptr;
  if (cluster::IsRoot()) std::filesystem::remove(path_);
}

}  // namespace advshield

// A binary journal of finished tasks (docs/reliability.md "Resuming a ceiling"): a long loop of
// independent tasks appends each result as it finishes, so a killed run redoes only the
// unfinished ones. A result is the opaque bytes a task's cluster::SlotCodec writes.
#pragma once

#include <cstdint>
#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <string_view>

namespace advshield {

/// An append-only file: the line "advshield slot journal v1 KEY\n", then records of
/// (index: int64, size: int64, bytes, checksum: uint64 of index and bytes), little-endian as
/// the machine writes them. A file of another key is started afresh; a record cut short or
/// with a wrong checksum (the process was killed while writing it) ends what is kept, and the
/// file is cut back to the last good record. In an MPI job rank 0 alone keeps it: on the other
/// ranks it is empty and records nothing.
class SlotJournal {
 public:
  /// Opens the journal at `path` for `key` (one line, no newline). Throws InputError if it
  /// cannot be written.
  SlotJournal(std::string path, const std::string& key);
  ~SlotJournal();
  SlotJournal(const SlotJournal&) = delete;
  SlotJournal& operator=(const SlotJournal&) = delete;

  /// The bytes of task `index` found when the journal was opened, or nullptr. Thread-safe
  /// (records added since are not looked up).
  const std::string* Find(int64_t index) const;
  /// Appends a record and flushes it to the OS before returning. Thread-safe.
  void Record(int64_t index, std::string_view bytes);
  /// Records found when the journal was opened.
  int64_t Loaded() const { return static_cast<int64_t>(found_.size()); }
  /// Closes and deletes the file (once the outputs it served are written).
  void Remove();

 private:
  std::string path_;
  std::map<int64_t, std::string> found_;
  std::mutex mutex_;
  std::FILE* file_ = nullptr;
};

}  // namespace advshield

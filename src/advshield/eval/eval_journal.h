// A journal of finished evaluations (docs/reliability.md "Resuming an evaluation"): the
// evaluate stage appends every replay and performance episode as it finishes, so a run that
// is killed redoes only the unfinished ones and still writes the same files.
#pragma once

#include <cstdint>
#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <utility>

#include "advshield/attack/attack.h"

namespace advshield {

/// An append-only text file: a header line with the key of the work it belongs to, then one
/// line per finished evaluation (part, index and every scalar field of AttackEvaluation,
/// doubles in shortest round-trip form, so a reused record is bit for bit the evaluated one;
/// `delta` is not kept). A file of another key is started afresh; a truncated last line (the
/// process was killed while writing it) is dropped. In an MPI job rank 0 alone keeps it: on
/// the other ranks it is empty and records nothing.
class EvalJournal {
 public:
  /// Opens the journal at `path` for `key` (one line, no newline), keeping the records of that
  /// key and rewriting the file without a truncated tail. Throws InputError if it cannot be
  /// written.
  EvalJournal(std::string path, const std::string& key);
  ~EvalJournal();
  EvalJournal(const EvalJournal&) = delete;
  EvalJournal& operator=(const EvalJournal&) = delete;

  /// The record of evaluation `index` of `part` found when the journal was opened, or nullptr.
  /// Thread-safe (records added since are not looked up).
  const AttackEvaluation* Find(const std::string& part, int64_t index) const;
  /// Appends a record and flushes it to the OS before returning. Thread-safe. `part` is one
  /// word (letters, digits, '-', '_').
  void Record(const std::string& part, int64_t index, const AttackEvaluation& e);
  /// Records found when the journal was opened.
  int64_t Loaded() const { return static_cast<int64_t>(found_.size()); }
  /// Closes and deletes the file (once the outputs it served are written).
  void Remove();

 private:
  std::string path_;
  std::map<std::pair<std::string, int64_t>, AttackEvaluation> found_;
  std::mutex mutex_;
  std::FILE* file_ = nullptr;
};

/// One part of a journal ("defense", "performance-shield", ...) as the evaluation loops take
/// it; a null journal keeps nothing.
struct JournalPart {
  EvalJournal* journal = nullptr;
  std::string name;
};

}  // namespace advshield

#include "advshield/eval/eval_journal.h"

#include <cctype>
#include <charconv>
#include <filesystem>
#include <sstream>
#include <vector>

#include <fmt/format.h>

#include "advshield/core/cluster.h"
#include "advshield/core/error.h"
#include "advshield/io/files.h"

namespace advshield {
namespace {

constexpr const char* kHeader = "advshield evaluation journal v1 ";

bool IsWord(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) return false;
  }
  return true;
}

template <class T>
bool ParseNumber(const std::string& token, T& out) {
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, out);
  return ec == std::errc() && ptr == end;
}

std::string FormatRecord(const std::string& part, int64_t index, const AttackEvaluation& e) {
  return fmt::format("{} {} {} {} {} {} {} {} {} {} {}\n", part, index, e.k, e.unsafe ? 1 : 0, e.diverged ? 1 : 0,
                     e.steps, e.first_violation, e.interventions, e.start_unsafe ? 1 : 0, e.robustness, e.ret);
}

// One complete record line (without its newline), or false.
bool ParseRecord(const std::string& line, std::string& part, int64_t& index, AttackEvaluation& e) {
  std::istringstream in(line);
  std::vector<std::string> t;
  for (std::string w; in >> w;) t.push_back(w);
  if (t.size() != 11 || !IsWord(t[0])) return false;
  int unsafe = 0, diverged = 0, start_unsafe = 0;
  part = t[0];
  const bool ok = ParseNumber(t[1], index) && ParseNumber(t[2], e.k) && ParseNumber(t[3], unsafe) &&
                  ParseNumber(t[4], diverged) && ParseNumber(t[5], e.steps) && ParseNumber(t[6], e.first_violation) &&
                  ParseNumber(t[7], e.interventions) && ParseNumber(t[8], start_unsafe) &&
                  ParseNumber(t[9], e.robustness) && ParseNumber(t[10], e.ret);
  e.unsafe = unsafe != 0;
  e.diverged = diverged != 0;
  e.start_unsafe = start_unsafe != 0;
  return ok && index >= 0;
}

}  // namespace

EvalJournal::EvalJournal(std::string path, const std::string& key) : path_(std::move(path)) {
  ADVSHIELD_CHECK(key.find('\n') == std::string::npos);
  if (!cluster::IsRoot()) return;  // rank 0 keeps the journal; the other ranks hold nothing
  const std::string header = kHeader + key;
  std::string kept = header + "\n";
  if (std::filesystem::exists(path_)) {
    const std::string text = ReadFile(path_);
    // Only lines ended by a newline are complete; the text after the last one was cut short.
    std::vector<std::string> lines;
    for (size_t start = 0, nl; (nl = text.find('\n', start)) != std::string::npos; start = nl + 1) {
      lines.push_back(text.substr(start, nl - start));
    }
    if (!lines.empty() && lines[0] == header) {
      for (size_t i = 1; i < lines.size(); ++i) {
        std::string part;
        int64_t index = 0;
        AttackEvaluation e;
        if (!ParseRecord(lines[i], part, index, e)) break;  // a damaged record ends what can be trusted
        if (found_.emplace(std::make_pair(part, index), e).second) kept += lines[i] + "\n";
      }
    }
  }
  WriteFileAtomic(path_, kept);
  file_ = std::fopen(path_.c_str(), "ab");
  if (file_ == nullptr) ThrowInput("cannot append to the evaluation journal '{}'; check the run directory", path_);
}

EvalJournal::~EvalJournal() {
  if (file_ != nullptr) std::fclose(file_);
}

const AttackEvaluation* EvalJournal::Find(const std::string& part, int64_t index) const {
  const auto it = found_.find(std::make_pair(part, index));
  return it == found_.end() ? nullptr : &it->second;
}

void EvalJournal::Record(const std::string& part, int64_t index, const AttackEvaluation& e) {
  ADVSHIELD_CHECK(IsWord(part));
  if (!cluster::IsRoot()) return;
  const std::string line = FormatRecord(part, index, e);
  const std::lock_guard<std::mutex> lock(mutex_);
  ADVSHIELD_CHECK(file_ != nullptr);
  if (std::fwrite(line.data(), 1, line.size(), file_) != line.size() || std::fflush(file_) != 0) {
    ThrowInput("cannot write the evaluation journal '{}' (disk full?)", path_);
  }
}

void EvalJournal::Remove() {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (file_ != nullptr) std::fclose(file_);
  file_ = nullptr;
  if (cluster::IsRoot()) std::filesystem::remove(path_);
}

}  // namespace advshield

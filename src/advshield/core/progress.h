// A progress bar with rate and ETA on stderr, drawn only when stderr is a terminal.
// Tick() is thread-safe and cheap (one atomic add; redraws at most 10 times a second).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace advshield {

class Progress {
 public:
  /// `label` is printed before the bar; `total` is the number of ticks expected. On a
  /// terminal the bar is redrawn in place; into a file (a background run's log) a plain line
  /// goes out every 30 s and a last one at the end if any went out.
  /// `enabled` = false silences it (e.g. --json to a terminal still shows it; --quiet hides it).
  Progress(std::string label, int64_t total, bool enabled = true);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// Adds `n` completed units.
  void Tick(int64_t n = 1);
  /// Draws the final state and a newline (called by the destructor if not called).
  void Finish();

 private:
  void Draw(int64_t done, bool final);
  std::string label_;
  int64_t total_;
  bool enabled_;
  bool terminal_;      // stderr is a terminal: a redrawn bar, else a line every 30 s
  bool drew_ = false;  // guarded by draw_mutex_
  bool finished_ = false;
  std::atomic<int64_t> done_{0};
  std::atomic<int64_t> last_draw_ns_{0};
  std::mutex draw_mutex_;
  std::chrono::steady_clock::time_point start_;
};

/// True iff stderr is an interactive terminal.
bool StderrIsTerminal();

}  // namespace advshield

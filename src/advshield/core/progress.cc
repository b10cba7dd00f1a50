#include "advshield/core/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

#include "advshield/core/cluster.h"

namespace advshield {

bool StderrIsTerminal() { return isatty(fileno(stderr)) != 0; }

Progress::Progress(std::string label, int64_t total, bool enabled)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled && cluster::IsRoot()),  // one bar per job: rank 0's
      terminal_(StderrIsTerminal()),
      start_(std::chrono::steady_clock::now()) {}

Progress::~Progress() { Finish(); }

void Progress::Tick(int64_t n) {
  const int64_t done = done_.fetch_add(n, std::memory_order_relaxed) + n;
  if (!enabled_) return;
  const int64_t now =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start_).count();
  int64_t last = last_draw_ns_.load(std::memory_order_relaxed);
  // A terminal gets a bar redrawn every 0.1 s; a log file a line every 30 s.
  const int64_t every = terminal_ ? 100'000'000 : 30'000'000'000;
  if (now - last < every && (done < total_ || !terminal_)) return;
  if (!last_draw_ns_.compare_exchange_strong(last, now)) return;
  Draw(done, false);
}

void Progress::Finish() {
  if (finished_) return;
  finished_ = true;
  // A log file gets a last line only if it got one before (short stages stay quiet there).
  if (enabled_ && (terminal_ || drew_)) Draw(done_.load(), true);
}

void Progress::Draw(int64_t done, bool final) {
  std::lock_guard<std::mutex> lock(draw_mutex_);
  drew_ = true;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double frac = total_ > 0 ? static_cast<double>(done) / static_cast<double>(total_) : 1.0;
  constexpr int kWidth = 30;
  const auto filled = static_cast<int>(std::lround(frac * kWidth));
  char bar[kWidth + 1];
  for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '.';
  bar[kWidth] = '\0';
  const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
  const double eta = (rate > 0 && done < total_) ? static_cast<double>(total_ - done) / rate : 0.0;
  if (terminal_) {
    std::fprintf(stderr, "\r%s [%s] %lld/%lld  %.1f/s  elapsed %.1fs  eta %.1fs   ", label_.c_str(), bar,
                 static_cast<long long>(done), static_cast<long long>(total_), rate, elapsed, eta);
    if (final) std::fputc('\n', stderr);
  } else {
    std::fprintf(stderr, "%s: %lld/%lld  %.3g/s  elapsed %.0fs  eta %.0fs\n", label_.c_str(),
                 static_cast<long long>(done), static_cast<long long>(total_), rate, elapsed, eta);
  }
  std::fflush(stderr);
}

}  // namespace advshield

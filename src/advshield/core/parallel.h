// Deterministic parallel loops over independent tasks (oneTBB underneath; plain threads in
// the ThreadSanitizer build).
// Each task i must write only its own output slot and seed itself from StreamSeed(seed, i);
// then results are identical for any thread count.
#pragma once

#include <cstdint>
#include <functional>

namespace advshield {

/// Number of worker threads to use for `requested` (0 = all hardware threads).
int ResolveThreads(int requested);

/// Runs body(worker, i) for i in [0, n) on `threads` workers (0 = all cores).
/// `worker` in [0, threads) identifies the calling worker so that callers can keep one
/// mutable simulator per worker. The body must be thread-safe across workers.
void ParallelFor(int64_t n, int threads, const std::function<void(int worker, int64_t i)>& body);

}  // namespace advshield

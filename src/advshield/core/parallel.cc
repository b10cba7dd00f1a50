#include "advshield/core/parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <thread>

#include "advshield/core/error.h"

namespace advshield {

int ResolveThreads(int requested) {
  if (requested < 0) ThrowInput("--threads {} is negative; use 0 (all cores) or a positive count", requested);
  if (requested == 0) {
    const unsigned hw = std::thread::hardware_concurrency();
    return hw == 0 ? 1 : static_cast<int>(hw);
  }
  return requested;
}

void ParallelFor(int64_t n, int threads, const std::function<void(int worker, int64_t i)>& body) {
  const int t = ResolveThreads(threads);
  if (n <= 0) return;
  if (t == 1) {
    for (int64_t i = 0; i < n; ++i) body(0, i);
    return;
  }
  tbb::task_arena arena(t);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, n, 1), [&](const tbb::blocked_range<int64_t>& r) {
      const int worker = tbb::this_task_arena::current_thread_index();
      ADVSHIELD_CHECK(worker >= 0 && worker < t);
      for (int64_t i = r.begin(); i != r.end(); ++i) body(worker, i);
    });
  });
}

}  // namespace advshield

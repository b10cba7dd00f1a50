#include "advshield/core/parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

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
#ifdef ADVSHIELD_PLAIN_THREADS
  // The ThreadSanitizer build: t plain threads take tasks from a shared counter (the same
  // contract as below: each task once, on a worker in [0, t)).
  std::atomic<int64_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  std::vector<std::thread> pool;
  pool.reserve(static_cast<size_t>(t));
  for (int worker = 0; worker < t; ++worker) {
    pool.emplace_back([&, worker] {
      for (int64_t i = next.fetch_add(1); i < n; i = next.fetch_add(1)) {
        try {
          body(worker, i);
        } catch (...) {
          const std::lock_guard<std::mutex> lock(error_mutex);
          if (!error) error = std::current_exception();
          next.store(n);
        }
      }
    });
  }
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
#else
  tbb::task_arena arena(t);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, n, 1), [&](const tbb::blocked_range<int64_t>& r) {
      const int worker = tbb::this_task_arena::current_thread_index();
      ADVSHIELD_CHECK(worker >= 0 && worker < t);
      for (int64_t i = r.begin(); i != r.end(); ++i) body(worker, i);
    });
  });
#endif
}

}  // namespace advshield

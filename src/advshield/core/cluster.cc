#include "advshield/core/cluster.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <mutex>
#include <string_view>
#include <thread>
#include <vector>

#include "advshield/core/error.h"
#include "advshield/core/parallel.h"

#ifdef ADVSHIELD_HAVE_MPI
#define OMPI_SKIP_MPICXX 1  // the C API only: MPI's C++ bindings need their own library
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace advshield::cluster {
namespace {

int g_rank = 0;
int g_size = 1;
#ifdef ADVSHIELD_HAVE_MPI
bool g_joined = false;  // MPI_Init was called
#endif

bool LaunchedByMpi() {
  for (const char* var : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"}) {
    if (std::getenv(var) != nullptr) return true;
  }
  return false;
}

#ifdef ADVSHIELD_HAVE_MPI
// Message tags of DistributedFor.
constexpr int kTagRequest = 1;  // worker -> root: "give me work" (no payload)
constexpr int kTagWork = 2;     // root -> worker: task indices (int64), empty = none left
constexpr int kTagResult = 3;   // worker -> root: [i][bytes length][bytes]...
constexpr int kTagDone = 4;     // worker rank -> root: all of its threads have stopped

// Waits for `request` without spinning a core (the ranks share the machine's cores with the
// workers still computing).
void WaitQuietly(MPI_Request& request) {
  for (;;) {
    int done = 0;
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
}

// Waits for a message from `source` with `tag` the same way (Iprobe, then a sleep that grows
// from 20 us to 1 ms while nothing comes); returns its status.
MPI_Status ProbeQuietly(int source, int tag) {
  for (int sleep_us = 20;; sleep_us = std::min(2 * sleep_us, 1000)) {
    int flag = 0;
    MPI_Status st;
    MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, &st);
    if (flag) return st;
    std::this_thread::sleep_for(std::chrono::microseconds(sleep_us));
  }
}

void SendBytes(const std::string& bytes, int dest, int tag) {
  MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, dest, tag, MPI_COMM_WORLD);
}

// The pending tasks of rank 0, handed out in guided chunks: ceil(left / (4 * workers)).
class TaskQueue {
 public:
  TaskQueue(std::vector<int64_t> tasks, int64_t workers) : tasks_(std::move(tasks)), workers_(workers) {}
  std::vector<int64_t> Claim() {
    const std::lock_guard<std::mutex> lock(mutex_);
    const size_t left = tasks_.size() - next_;
    const size_t chunk = std::min(left, std::max<size_t>(1, (left + 4 * workers_ - 1) / (4 * workers_)));
    std::vector<int64_t> out(tasks_.begin() + static_cast<std::ptrdiff_t>(next_),
                             tasks_.begin() + static_cast<std::ptrdiff_t>(next_ + chunk));
    next_ += chunk;
    return out;
  }

 private:
  std::mutex mutex_;
  std::vector<int64_t> tasks_;
  size_t next_ = 0;
  size_t workers_;
};

void AppendSlot(const SlotCodec& codec, int64_t i, std::string& out) {
  ByteWriter w(out);
  w.Put<int64_t>(i);
  const size_t at = out.size();
  w.Put<int64_t>(0);  // length, patched below
  codec.save(i, w);
  const int64_t len = static_cast<int64_t>(out.size() - at - sizeof(int64_t));
  std::memcpy(out.data() + at, &len, sizeof(len));
}

// Loads every [i][length][bytes] record of `msg`; calls `filled(i)` after each.
void LoadSlots(const SlotCodec& codec, std::string_view msg, const std::function<void(int64_t)>& filled) {
  constexpr size_t kHead = 2 * sizeof(int64_t);
  for (size_t pos = 0; pos < msg.size();) {
    ByteReader head(msg.substr(pos, kHead));
    const auto i = head.Get<int64_t>();
    const auto len = head.Get<int64_t>();
    pos += kHead;
    ADVSHIELD_CHECK(len >= 0 && pos + static_cast<size_t>(len) <= msg.size(), "corrupt task result message");
    ByteReader slot(msg.substr(pos, static_cast<size_t>(len)));
    codec.load(i, slot);
    ADVSHIELD_CHECK(slot.AtEnd(), "a task result was not read to its end");
    if (filled) filled(i);
    pos += static_cast<size_t>(len);
  }
}

void RootLoop(int64_t n, int threads, const std::function<void(int, int64_t)>& body, const SlotCodec& codec,
              const std::function<bool(int64_t)>& root_only, const std::function<void(int64_t)>& on_root_filled) {
  std::vector<int64_t> local_first, pending;
  for (int64_t i = 0; i < n; ++i) (root_only && root_only(i) ? local_first : pending).push_back(i);
  ParallelFor(static_cast<int64_t>(local_first.size()), threads,
              [&](int w, int64_t j) { body(w, local_first[static_cast<size_t>(j)]); });
  TaskQueue queue(std::move(pending), static_cast<int64_t>(threads) * g_size);
  std::exception_ptr service_error;
  std::thread service([&] {
    try {
      int done_ranks = 0;
      std::string msg;
      while (done_ranks < g_size - 1) {
        const MPI_Status st = ProbeQuietly(MPI_ANY_SOURCE, MPI_ANY_TAG);
        int count = 0;
        MPI_Get_count(&st, MPI_BYTE, &count);
        msg.resize(static_cast<size_t>(count));
        MPI_Recv(msg.data(), count, MPI_BYTE, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        if (st.MPI_TAG == kTagRequest) {
          const std::vector<int64_t> work = queue.Claim();
          MPI_Send(work.data(), static_cast<int>(work.size() * sizeof(int64_t)), MPI_BYTE, st.MPI_SOURCE, kTagWork,
                   MPI_COMM_WORLD);
        } else if (st.MPI_TAG == kTagResult) {
          LoadSlots(codec, msg, on_root_filled);
        } else if (st.MPI_TAG == kTagDone) {
          ++done_ranks;
        }
      }
    } catch (...) {
      service_error = std::current_exception();
    }
  });
  try {
    ParallelFor(threads, threads, [&](int w, int64_t) {
      for (std::vector<int64_t> work = queue.Claim(); !work.empty(); work = queue.Claim()) {
        for (int64_t i : work) body(w, i);
      }
    });
  } catch (...) {
    service.detach();  // the job is ended by the caller's Abort
    throw;
  }
  service.join();
  if (service_error) std::rethrow_exception(service_error);
  std::string all;
  for (int64_t i = 0; i < n; ++i) AppendSlot(codec, i, all);
  Broadcast(all);
}

void WorkerLoop(int64_t n, int threads, const std::function<void(int, int64_t)>& body, const SlotCodec& codec) {
  std::mutex mpi;  // MPI_THREAD_SERIALIZED: one thread in MPI at a time
  ParallelFor(threads, threads, [&](int w, int64_t) {
    std::vector<int64_t> work;
    std::string result;
    for (;;) {
      {
        const std::lock_guard<std::mutex> lock(mpi);
        MPI_Send(nullptr, 0, MPI_BYTE, 0, kTagRequest, MPI_COMM_WORLD);
        const MPI_Status st = ProbeQuietly(0, kTagWork);
        int count = 0;
        MPI_Get_count(&st, MPI_BYTE, &count);
        work.resize(static_cast<size_t>(count) / sizeof(int64_t));
        MPI_Recv(work.data(), count, MPI_BYTE, 0, kTagWork, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      }
      if (work.empty()) return;
      result.clear();
      for (int64_t i : work) {
        ADVSHIELD_CHECK(i >= 0 && i < n, "rank 0 sent a task index out of range");
        body(w, i);
        AppendSlot(codec, i, result);
      }
      const std::lock_guard<std::mutex> lock(mpi);
      SendBytes(result, 0, kTagResult);
    }
  });
  MPI_Send(nullptr, 0, MPI_BYTE, 0, kTagDone, MPI_COMM_WORLD);
  std::string all;
  Broadcast(all);
  LoadSlots(codec, all, nullptr);
}
#endif

}  // namespace

Session::Session(int* argc, char*** argv) {
  if (!LaunchedByMpi()) return;
#ifdef ADVSHIELD_HAVE_MPI
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided);
  g_joined = true;
  if (provided < MPI_THREAD_SERIALIZED) {
    std::fprintf(stderr, "advshield: error: the MPI library offers no MPI_THREAD_SERIALIZED support\n");
    MPI_Abort(MPI_COMM_WORLD, 2);
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_size);
  if (g_rank != 0 && std::freopen("/dev/null", "w", stdout) == nullptr) std::perror("advshield: /dev/null");
#else
  (void)argc;
  (void)argv;
  const char* size = std::getenv("OMPI_COMM_WORLD_SIZE");
  if (size == nullptr) size = std::getenv("PMI_SIZE");
  if (size != nullptr && std::atoi(size) > 1) {
    ThrowInput(
        "advshield was started by an MPI launcher with {} ranks but was built without MPI: install "
        "libopenmpi-dev (scripts/setup.sh does) and rebuild, or run it without mpirun",
        size);
  }
#endif
}

Session::~Session() {
#ifdef ADVSHIELD_HAVE_MPI
  if (g_joined) MPI_Finalize();
#endif
}

bool Built() {
#ifdef ADVSHIELD_HAVE_MPI
  return true;
#else
  return false;
#endif
}

int Rank() { return g_rank; }
int Size() { return g_size; }

void Barrier() {
#ifdef ADVSHIELD_HAVE_MPI
  if (g_size == 1) return;
  MPI_Request r;
  MPI_Ibarrier(MPI_COMM_WORLD, &r);
  WaitQuietly(r);
#endif
}

void Abort(int code) {
#ifdef ADVSHIELD_HAVE_MPI
  if (g_joined) MPI_Abort(MPI_COMM_WORLD, code);
#endif
  std::exit(code);
}

void Broadcast(std::string& bytes) {
#ifdef ADVSHIELD_HAVE_MPI
  if (g_size == 1) return;
  int64_t len = static_cast<int64_t>(bytes.size());
  MPI_Request r;
  MPI_Ibcast(&len, 1, MPI_INT64_T, 0, MPI_COMM_WORLD, &r);
  WaitQuietly(r);
  bytes.resize(static_cast<size_t>(len));
  // In pieces below 2^31 bytes (MPI counts are int).
  constexpr int64_t kPiece = int64_t{1} << 30;
  for (int64_t at = 0; at < len; at += kPiece) {
    MPI_Ibcast(bytes.data() + at, static_cast<int>(std::min(kPiece, len - at)), MPI_BYTE, 0, MPI_COMM_WORLD, &r);
    WaitQuietly(r);
  }
#else
  (void)bytes;
#endif
}

void DistributedFor(int64_t n, int threads, const std::function<void(int, int64_t)>& body, const SlotCodec& codec,
                    const std::function<bool(int64_t)>& root_only, const std::function<void(int64_t)>& on_root_filled) {
  if (g_size == 1) {
    ParallelFor(n, threads, body);
    return;
  }
#ifdef ADVSHIELD_HAVE_MPI
  const int t = ResolveThreads(threads);
  if (g_rank == 0) {
    RootLoop(n, t, body, codec, root_only, on_root_filled);
  } else {
    WorkerLoop(n, t, body, codec);
  }
#else
  (void)codec;
  (void)root_only;
  (void)on_root_filled;
#endif
}

}  // namespace advshield::cluster

// The processes of one run (docs/cluster.md): a single process with threads, or the ranks of
// an MPI job started by mpirun or srun. Every rank runs the same program on the same inputs;
// the loops over independent tasks (attacked states, random samples, replays, episodes,
// certificate searches) are spread over the ranks by DistributedFor, after which every rank
// holds every result, so the ranks stay identical and rank 0 alone writes the files.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "advshield/core/bytes.h"

namespace advshield::cluster {

/// Joins the MPI job when the process was started by an MPI launcher (OMPI_COMM_WORLD_SIZE,
/// PMI_SIZE or PMIX_RANK set) and leaves it on destruction; otherwise the cluster is this
/// process alone. Construct one, first thing in main. On ranks other than 0 it sends stdout
/// to /dev/null. Throws InputError when launched by MPI but built without it.
class Session {
 public:
  Session(int* argc, char*** argv);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
};

/// True when this build can join an MPI job (MPI was found at configure time).
bool Built();
/// This process's rank in [0, Size()).
int Rank();
/// Number of ranks (1 without MPI).
int Size();
/// True on rank 0, the rank that writes the files.
inline bool IsRoot() { return Rank() == 0; }
/// Waits until every rank has arrived (no-op on one rank). Idle ranks sleep, not spin.
void Barrier();
/// Ends every rank of the job with exit code `code` (after an error on one rank).
[[noreturn]] void Abort(int code);
/// Rank 0's `bytes` on every rank.
void Broadcast(std::string& bytes);

/// How the result slot of task i travels between ranks: `save` appends slot i, `load` fills
/// slot i from what `save` wrote (bit for bit). Both touch slot i only.
struct SlotCodec {
  std::function<void(int64_t i, ByteWriter&)> save;
  std::function<void(int64_t i, ByteReader&)> load;
};

/// Runs body(worker, i) for every i in [0, n), each exactly once somewhere in the cluster,
/// with `threads` workers (0 = all cores) in each rank, `worker` in [0, threads) as in
/// ParallelFor. Collective: every rank calls it with the same n and codec. Work is handed out
/// dynamically by rank 0 in shrinking chunks (guided self-scheduling), so tasks may differ
/// in length by orders of magnitude. On return every rank holds all n slots; since each task
/// seeds itself from its index, the slots are the same as a single process's for any rank
/// and thread count. On one rank this is ParallelFor(n, threads, body).
/// `root_only(i)` (optional, read on rank 0): task i is cheap there (its result is in a
/// journal) and is never sent to another rank. `on_root_filled(i)` (optional) is called on
/// rank 0 when a slot computed elsewhere has been loaded (from a service thread; it must be
/// thread-safe), so that rank 0 can journal it.
void DistributedFor(int64_t n, int threads, const std::function<void(int worker, int64_t i)>& body,
                    const SlotCodec& codec, const std::function<bool(int64_t i)>& root_only = nullptr,
                    const std::function<void(int64_t i)>& on_root_filled = nullptr);

}  // namespace advshield::cluster

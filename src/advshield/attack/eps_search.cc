#include "advshield/attack/eps_search.h"

#include <cmath>

#include "advshield/core/error.h"
#include "advshield/core/parallel.h"
#include "advshield/rollout/rollout.h"

namespace advshield {

EpsSearchResult EpsSearch(const Env& env, const std::vector<const Policy*>& victims, const Spec& spec,
                          const Names& filter, const EpsSearchOptions& o) {
  if (victims.empty()) ThrowInput("eps search needs at least one victim policy");
  if (!(o.start > 0.0) || !std::isfinite(o.start)) ThrowInput("--start {} must be finite and > 0", o.start);
  if (!(o.step > 0.0) || !std::isfinite(o.step)) ThrowInput("--step {} must be finite and > 0", o.step);
  if (!(o.max_eps >= o.start) || !std::isfinite(o.max_eps)) {
    ThrowInput("--max-eps {} must be finite and at least --start {}", o.max_eps, o.start);
  }
  if (o.trials < 1) ThrowInput("--trials {} must be at least 1", o.trials);
  const std::vector<int> dims = ResolveAttackDims(env.Spec(), filter);
  const int threads = ResolveThreads(o.threads);
  std::vector<std::unique_ptr<Env>> envs;
  std::vector<RolloutWorkspace> work;
  for (int w = 0; w < threads; ++w) {
    envs.push_back(env.Clone());
    work.emplace_back(env.Spec());
  }
  // Unit directions per trial, shared by every eps and victim.
  std::vector<std::vector<double>> unit(static_cast<size_t>(o.trials), std::vector<double>(dims.size()));
  for (int i = 0; i < o.trials; ++i) {
    Rng rng(StreamSeed(o.seed ^ 0x5EED5EEDULL, static_cast<uint64_t>(i)));
    for (auto& u : unit[static_cast<size_t>(i)]) u = rng.Uniform(-1.0, 1.0);
  }
  EpsSearchResult result;
  RolloutOptions ro;
  ro.steps = o.horizon;
  ro.stop_at_violation = true;
  // Integer step count avoids accumulating rounding in eps.
  for (int step = 0;; ++step) {
    const double eps = o.start + step * o.step;
    if (eps > o.max_eps * (1.0 + 1e-12)) break;
    std::vector<int64_t> counts(victims.size(), 0);
    std::vector<uint8_t> unsafe(static_cast<size_t>(o.trials) * victims.size(), 0);
    ParallelFor(static_cast<int64_t>(o.trials) * static_cast<int64_t>(victims.size()), threads, [&](int w, int64_t t) {
      const size_t v = static_cast<size_t>(t) % victims.size();
      const int64_t i = t / static_cast<int64_t>(victims.size());
      Env& e = *envs[static_cast<size_t>(w)];
      e.Reset(StreamSeed(o.seed, static_cast<uint64_t>(i)));
      std::vector<double> delta(unit[static_cast<size_t>(i)]);
      for (auto& d : delta) d *= eps;
      e.Perturb(dims, delta);
      ActContext ctx;
      ctx.rng.Seed(StreamSeed(o.seed + 1, static_cast<uint64_t>(i)));
      const EpisodeResult r = RunEpisode(e, *victims[v], spec, ro, ctx, work[static_cast<size_t>(w)]);
      unsafe[static_cast<size_t>(t)] = r.safe ? 0 : 1;
    });
    for (size_t t = 0; t < unsafe.size(); ++t) counts[t % victims.size()] += unsafe[t];
    result.eps_tried.push_back(eps);
    result.unsafe.push_back(counts);
    bool all = true;
    for (auto c : counts) all = all && c > 0;
    if (all) {
      result.found = true;
      result.eps = eps;
      break;
    }
  }
  return result;
}

}  // namespace advshield

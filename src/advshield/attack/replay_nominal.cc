#include "advshield/attack/replay_nominal.h"

#include "advshield/core/error.h"
#include "advshield/core/rng.h"

namespace advshield {

NominalTrajectory ReplayNominal(const Env& proto, const Policy& policy, const Spec& spec, const AttackSet& set) {
  const EnvSpec& es = proto.Spec();
  const Trajectory& stored = set.nominal.trajectory;
  if (set.env != es.name) {
    ThrowInput("the attack set was made on env '{}', not '{}'; pass --env {}", set.env, es.name, set.env);
  }
  if (stored.states.rows() < 2 || stored.states.cols() != es.StateDim() || stored.obs.cols() != es.ObsDim()) {
    ThrowInput("the attack set's nominal trajectory has {} states of {} entries, env '{}' has {} state entries: the "
               "attack set was made with another env",
               stored.states.rows(), stored.states.cols(), es.name, es.StateDim());
  }
  const int T = static_cast<int>(stored.states.rows()) - 1;
  auto env = proto.Clone();
  RolloutWorkspace work(es);
  NominalTrajectory nom;
  nom.reset_seed = set.nominal.reset_seed;
  nom.draws = set.nominal.draws;
  nom.unsafe_draws = set.nominal.unsafe_draws;
  nom.snapshots.assign(static_cast<size_t>(T) + 1, SimState{});
  env->Reset(nom.reset_seed);
  ActContext ctx;
  // MakeNominal seeds draw a's policy stream with StreamSeed(seed + 1, a).
  const uint64_t a = static_cast<uint64_t>(std::max(set.nominal.draws - 1, 0));
  ctx.rng.Seed(StreamSeed(set.options.seed + 1, a));
  RolloutOptions one;
  one.record = true;
  Trajectory& tr = nom.trajectory;
  tr.states.resize(T + 1, es.StateDim());
  tr.obs.resize(T + 1, es.ObsDim());
  tr.actions.resize(T, es.ActionDim());
  tr.rewards.resize(T);
  tr.robustness.resize(T + 1);
  for (int t = 0; t <= T; ++t) {
    env->Save(nom.snapshots[static_cast<size_t>(t)]);
    one.steps = t < T ? 1 : 0;
    const EpisodeResult r = RunEpisode(*env, policy, spec, one, ctx, work);
    const Trajectory& st = *r.trajectory;
    if (st.states.row(0) != stored.states.row(t)) {
      ThrowInput("replaying the attack set's nominal trajectory with policy '{}' on env '{}' gives another state at "
                 "step {} than the stored one: the attack set was made with another policy or env (options)",
                 policy.Describe(), es.name, t);
    }
    tr.states.row(t) = st.states.row(0);
    tr.obs.row(t) = st.obs.row(0);
    tr.robustness[t] = st.robustness[0];
    if (t < T) {
      tr.actions.row(t) = st.actions.row(0);
      tr.rewards[t] = st.rewards[0];
      nom.ret += st.rewards[0];
    }
  }
  return nom;
}

}  // namespace advshield

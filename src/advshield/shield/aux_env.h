// The training system M' of the auxiliary policy (docs/pipeline.md "Auxiliary policy"): the
// victim's env with the reward replaced by
//   r' = w_det * [detector says safe on o(s')] + w_safe * clip(L(phi)(s'), -l_clip, l_clip)
//        (+ w_task * r, the env's own reward; 0 in the paper),
// where s' is the state after the step; an episode ends at the first unsafe state, and starts
// either from a state of the attack data (probability attack_start_fraction) or from the
// env's initial set. Train() (learn/train.h) runs on it unchanged.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "advshield/core/schema.h"
#include "advshield/envs/env.h"
#include "advshield/shield/detector.h"
#include "advshield/spec/spec.h"

namespace advshield {

struct AuxRewardOptions {
  double w_det = 1.0;                  ///< Weight of the detector term.
  double w_safe = 1.0;                 ///< Weight of the robustness term.
  double w_task = 0.0;                 ///< Weight of the env's own reward (paper: 0).
  double threshold = 0.0;              ///< C used for "detector says safe" (margin > C).
  double l_clip = 10.0;                ///< |L| is clipped so that a diverged state (L = -inf) stays finite.
  bool end_at_unsafe = true;           ///< Terminate the episode at the first unsafe state.
  double attack_start_fraction = 0.5;  ///< Share of episodes started from attack states.
  int horizon = -1;                    ///< Episode length; -1 = the env's horizon.
};

/// The schema of AuxRewardOptions (core/schema.h): the `aux.*` reward keys and `aux train`'s
/// flags. The threshold is the shield's C (`detector.threshold`, `--c`), set by the caller.
template <class V>
void VisitFields(V& v, AuxRewardOptions& o) {
  v("w_det", o.w_det, "weight of [detector says safe]");
  v("w_safe", o.w_safe, "weight of the robustness L(phi)(s), clipped to +-l_clip");
  v("w_task", o.w_task, "weight of the env's own reward (paper: 0)");
  v("l_clip", o.l_clip, "clip of |L(phi)(s)| in the reward", schema::Above(0));
  v("end_at_unsafe", o.end_at_unsafe, "end an episode at its first unsafe state");
  v("attack_start_fraction", o.attack_start_fraction, "share of episodes started from attack states",
    schema::Rule{"be in [0, 1]", [](double x) { return x >= 0.0 && x <= 1.0; }, {}});
  v("horizon", o.horizon, "episode length", schema::MinusOneOrPositive("the env's horizon"));
}

/// Start states of M' from an attack set: the perturbed start state of every unsafe
/// evaluation and the states of its recorded rollout before the violation (rows x StateDim);
/// with `perturbed_only` just the perturbed start states, i.e. exactly the adversarial states.
RowMat AuxStartStates(const AttackSet& set, bool perturbed_only = false);

/// Wraps a clone of `env`. `start_states` (n x StateDim, may be empty: then every episode
/// starts from the initial set) are shared by every clone.
std::unique_ptr<Env> MakeAuxTrainingEnv(const Env& env, std::shared_ptr<const Detector> detector,
                                        std::shared_ptr<const Spec> spec, std::shared_ptr<const RowMat> start_states,
                                        const AuxRewardOptions& options);

/// Checks the schema's rules and that every weight and C are finite (InputError "`where`:
/// 'NAME' ..." with each field spelt by `name_of`).
void ValidateAuxRewardOptions(const AuxRewardOptions& options, const std::string& where,
                              const schema::NameOf& name_of = schema::AsNamed);

}  // namespace advshield

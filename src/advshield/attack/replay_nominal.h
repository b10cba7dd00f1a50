// Rebuilding a nominal trajectory's exact snapshots from a stored attack set (the file keeps
// the recorded arrays, not the simulator snapshots), e.g. to replay its evaluations.
#pragma once

#include "advshield/attack/attack.h"

namespace advshield {

/// Re-runs the accepted draw of MakeNominal: Reset(set.nominal.reset_seed), then the victim
/// for T = set.nominal.trajectory.states.rows() - 1 steps, keeping each state's snapshot.
/// The policy's random stream is MakeNominal's for draw set.nominal.draws - 1 of seed
/// set.options.seed. Checks that every replayed state equals the stored one; otherwise (or if
/// the env name or dims differ) throws InputError saying the attack set was made with another
/// policy or env.
NominalTrajectory ReplayNominal(const Env& env, const Policy& policy, const Spec& spec, const AttackSet& set);

}  // namespace advshield

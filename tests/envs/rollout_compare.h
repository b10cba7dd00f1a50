// Seeded rollouts of an env and a bit-for-bit comparison of two sets of them: how a system
// file is checked against the builtin env it writes down.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "advshield/envs/env.h"
#include "advshield/policy/policy.h"
#include "advshield/rollout/rollout.h"
#include "advshield/spec/spec.h"

namespace advshield::testing {

/// `episodes` recorded episodes of `policy_arg` (as --policy takes it) on `env`, seed 7.
inline std::vector<EpisodeResult> Rollouts(const Env& env, const std::string& policy_arg, int episodes) {
  const auto policy = ResolvePolicy(policy_arg, env);
  const Spec spec = Spec::Parse(env.Spec().default_spec, env.Spec().variables);
  BatchOptions o;
  o.episodes = episodes;
  o.seed = 7;
  o.threads = 2;
  o.rollout.record = true;
  return RunEpisodes(env, *policy, spec, o);
}

/// Every return, robustness, length, state and action of two sets of episodes agree bit for bit.
inline void ExpectIdentical(const std::vector<EpisodeResult>& a, const std::vector<EpisodeResult>& b,
                            const std::string& what) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].ret, b[i].ret) << what << " episode " << i;
    EXPECT_EQ(a[i].min_robustness, b[i].min_robustness) << what << " episode " << i;
    EXPECT_EQ(a[i].steps, b[i].steps) << what << " episode " << i;
    ASSERT_TRUE(a[i].trajectory && b[i].trajectory);
    EXPECT_TRUE(a[i].trajectory->states == b[i].trajectory->states) << what << " episode " << i;
    EXPECT_TRUE(a[i].trajectory->actions == b[i].trajectory->actions) << what << " episode " << i;
  }
}

}  // namespace advshield::testing

// The run configuration: strict YAML loading with errors that name the key, the effective
// config's round trip, and defaults that are the modules' own. No libtorch: these run in the
// sanitizer builds too.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "advshield/core/error.h"
#include "advshield/io/json_schema.h"
#include "advshield/pipeline/config.h"

namespace advshield {
namespace {

namespace fs = std::filesystem;

const std::string kSource = ADVSHIELD_SOURCE_DIR;
const std::string kRobust = kSource + "/configs/pendulum-ddpg-quick.yaml";

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseRunConfig(yaml, kSource + "/configs", "test.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(RunConfig, APathTheFileSystemRefusesIsAnInputErrorNamingIt) {
  // A component longer than the file system allows: weakly_canonical fails (found by
  // config_fuzz, where the filesystem_error escaped).
  const std::string name(300, 'a');
  const std::string victim = ErrorOf("env: pendulum\nvictim: " + name + ".policy\n");
  EXPECT_NE(victim.find("the policy '" + name + ".policy' is not a usable path"), std::string::npos) << victim;
  const std::string system = ErrorOf("env: " + name + ".yaml\nvictim: lqr\n");
  EXPECT_NE(system.find("the system file '" + name + ".yaml' is not a usable path"), std::string::npos) << system;
  // Also where canonicalisation would not probe the long name (a missing directory before it).
  const std::string hidden = ErrorOf("env: pendulum\nvictim: 0.35*/missing/../" + name + ".policy\n");
  EXPECT_NE(hidden.find("is not a usable path"), std::string::npos) << hidden;
}

TEST(RunConfig, RejectsUnknownKeysAndBadValuesNamingThem) {
  const std::string base = "env: pendulum\nvictim: lqr\n";
  EXPECT_NE(ErrorOf(base + "detecter: {}\n").find("unknown key 'detecter'"), std::string::npos);
  EXPECT_NE(ErrorOf(base + "detector: {kind: svm}\n").find("'kind' must be one of mlp, forest, got svm"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "bo: {calls: 5, initial: 10}\n").find("initial"), std::string::npos);
  EXPECT_NE(ErrorOf(base + "attack: {eps: -1}\n").find("'eps' must be > 0"), std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {hyper: {learning_rat: 0.1}}\n").find("learning_rat"), std::string::npos);
  EXPECT_NE(ErrorOf(base + "random: {samples: many}\n").find("must be an integer"), std::string::npos);
  EXPECT_NE(ErrorOf("victim: lqr\n").find("'env' is required"), std::string::npos);
  EXPECT_NE(ErrorOf(base + "bo: [1, 2\n").find("YAML syntax error"), std::string::npos);
  EXPECT_NE(ErrorOf(base + "detector: {data: [bo, sobol]}\n")
                .find("'data' must be a non-empty list with every entry one of bo, random"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf(base + "detector: {min_epochs: 9, max_epochs: 3}\n").find("'min_epochs' (9) must be <= 'max_epochs' (3)"),
      std::string::npos);
  EXPECT_NE(ErrorOf(base + "detector: {hidden: [64, 0.5]}\n").find("'hidden' must hold integers"), std::string::npos);
  EXPECT_NE(ErrorOf(base + "features: {fractions: [0.2, 1.5]}\n").find("'fractions' must be fractions in (0, 1]"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "evaluate: {c_sweep: 1}\n").find("'c_sweep' must be 0 (off) or >= 2, got 1"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {attack_start_fraction: 2}\n").find("'attack_start_fraction' must be in [0, 1]"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "attack: {horizon: 0}\n").find("'horizon' must be -1"), std::string::npos);
  EXPECT_EQ(ErrorOf(base), "");
  EXPECT_EQ(ErrorOf(base + "aux: {policy: lqr}\n"), "");
  EXPECT_EQ(ErrorOf(base + "bo: {method: turbo}\n"), "");
  EXPECT_NE(ErrorOf(base + "bo: {method: tpe}\n").find("'method' must be one of gp-ei, turbo, hesbo, got tpe"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "bo: {turbo_length_init: 2}\n").find("min < init <= max"), std::string::npos);
  EXPECT_EQ(ErrorOf(base + "aux: {algo: ddpg, init: x.policy}\n"), "");    // off-policy actors warm-start too
  EXPECT_EQ(ErrorOf(base + "aux: {algo: dagger, init: x.policy}\n"), "");  // the student starts from it
  EXPECT_NE(ErrorOf(base + "aux: {algo: dagger, dagger_rounds: 0}\n").find("'dagger_rounds' must be >= 1"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf(base + "aux: {start_states: near}\n").find("'start_states' must be one of rollouts, perturbed, got near"),
      std::string::npos);
  EXPECT_NE(
      ErrorOf(base + "ceiling: {method: simplex}\n").find("'method' must be one of auto, lp, sampling, got simplex"),
      std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {mpc_horizon: 0}\n").find("'mpc_horizon' must be >= 1"), std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {mpc_samples: 0}\n").find("'mpc_samples'"), std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {policy: mpc, library_search_samples: 8}\n").find("a plan library's search"),
            std::string::npos);
  // A DAgger student may learn from a plan library with its search; an MPC teacher has none.
  EXPECT_EQ(ErrorOf(base + "aux: {algo: dagger, teacher: lib.h5, library_search_samples: 8}\n"), "");
  EXPECT_NE(
      ErrorOf(base + "aux: {algo: dagger, teacher: mpc, library_search_samples: 8}\n").find("or a dagger's 'teacher'"),
      std::string::npos);
  // Re-planning at every step is a library's too, and only those two values mean something.
  EXPECT_EQ(ErrorOf(base + "aux: {algo: dagger, teacher: lib.h5, library_search_replan: every-step}\n"), "");
  EXPECT_NE(ErrorOf(base + "aux: {policy: lqr, library_search_replan: every-step}\n")
                .find("'library_search_replan' and 'library_search_pick' say when and what a plan library chooses"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {policy: mpc, library_search_pick: smallest}\n").find("'library_search_pick'"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {library_search_pick: least}\n")
                .find("'library_search_pick' must be one of first, smallest, got least"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {library_search_replan: always}\n")
                .find("'library_search_replan' must be one of hand-over, every-step, got always"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {library_search_iterations: 0}\n").find("'library_search_iterations' must be >= 1"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {library_search_start: nearest}\n")
                .find("'library_search_start' must be one of best, victim, both, got nearest"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "evaluate: {defense_states: some}\n")
                .find("'defense_states' must be one of all, ceiling, recoverable, got some"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf(base + "ceiling: {enabled: false}\nevaluate: {defense_states: ceiling}\n").find("needs the ceiling"),
      std::string::npos);
  EXPECT_NE(ErrorOf(base + "ceiling: {enabled: false}\nevaluate: {defense_states: recoverable}\n")
                .find("'defense_states: recoverable' needs the ceiling stage"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {algo: ppo, policy: lqr, init: x.policy}\n").find("drop"), std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {algo: bc}\n").find("'algo' must be"), std::string::npos);
  EXPECT_EQ(ErrorOf(base + "aux: {algo: ppo, init: x.policy}\n"), "");
  // Found by config_fuzz (session 14): a mapping as a key, or as an env option's value,
  // escaped as a yaml-cpp exception.
  EXPECT_NE(ErrorOf(base + "aux:\n  ? algo: dagger\n  : x\n").find("every key must be a plain value"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "env_options: {variant: [1]}\n").find("'env_options: variant' must be a plain value"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {hyper: {? [1] : 2}}\n").find("every key must be a plain value"), std::string::npos);
  // A carriage return inside a quoted value did not survive the effective config's reload.
  EXPECT_NE(ErrorOf("env: pendulum\nvictim: \"lqr\\r\"\n").find("'victim' holds a control character (byte 0x0d)"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "features: {fractions: [0.2]}\nattack: {filter: [\"x0\\r\"]}\n")
                .find("'filter' holds a control character (byte 0x0d)"),
            std::string::npos);  // lists of strings too
  // Nor did bytes that are not UTF-8 (YAML's emitter replaces them), found by config_fuzz;
  // UTF-8 text itself is fine.
  EXPECT_NE(ErrorOf("env: pendulum\nvictim: \"a\xa3"
                    "b.policy\"\n")
                .find("'victim' is not UTF-8 text (byte 0xa3 at offset 1)"),
            std::string::npos);
  EXPECT_NE(ErrorOf("env: pendulum\nvictim: lqr\nname: \"x\xe2\x82\"\n").find("is not UTF-8 text"), std::string::npos);
  EXPECT_EQ(ErrorOf("env: pendulum\nvictim: lqr\nname: \"caf\xc3\xa9 \xe2\x82\xac\"\n"), "");
}

TEST(RunConfig, EffectiveConfigRoundTripsAndResolvesPathsAgainstTheFile) {
  const RunConfig c = LoadRunConfig(kRobust);
  EXPECT_EQ(c.victim, fs::weakly_canonical(kSource + "/zoo/pendulum-ddpg/pendulum-ddpg.policy").string());
  EXPECT_TRUE(c.eps_from_initial_set);
  EXPECT_TRUE(c.attack.safe_start_only);
  EXPECT_EQ(c.bo.stride, 20);
  const std::string yaml = RunConfigYaml(c);
  const RunConfig back = ParseRunConfig(yaml, "/nonexistent", "effective");
  EXPECT_EQ(RunConfigYaml(back), yaml);
  EXPECT_EQ(back.victim, c.victim);
}

// The pipeline's config starts from the same structs: an empty section is the schema's defaults.
TEST(RunConfig, SectionsDefaultToTheModulesStructsAndTheCliShowsTheSame) {
  const RunConfig c = ParseRunConfig("env: pendulum\nvictim: lqr\n", kSource, "test.yaml");
  EXPECT_EQ(schema::ToJson(c.bo.options), schema::ToJson(bo::BoOptions{}));
  EXPECT_EQ(schema::ToJson(c.attack), schema::ToJson(AttackOptions{}));
  EXPECT_EQ(schema::ToJson(c.ceiling.options), schema::ToJson(CeilingOptions{}));
  EXPECT_EQ(schema::ToJson(c.features.forest), schema::ToJson(forest::ForestOptions{}));
  EXPECT_EQ(schema::ToJson(c.detector.forest), schema::ToJson(forest::ForestOptions{}));
  EXPECT_EQ(schema::ToJson(c.detector.mlp), schema::ToJson(learn::DetectorTrainOptions{}));
  EXPECT_EQ(schema::ToJson(static_cast<const ShieldEvaluationOptions&>(c.evaluate)),
            schema::ToJson(ShieldEvaluationOptions{}));
  EXPECT_EQ(schema::ToJson(c.aux.mpc), schema::ToJson(MpcOptions{}));
  EXPECT_EQ(schema::ToJson(c.aux.reward), schema::ToJson(AuxRewardOptions{}));
}

// Every committed config survives load -> effective config -> load unchanged.
TEST(RunConfig, EveryCommittedConfigRoundTrips) {
  int n = 0;
  for (const auto& entry : fs::directory_iterator(kSource + "/configs")) {
    if (entry.path().extension() != ".yaml") continue;
    const RunConfig c = LoadRunConfig(entry.path().string());
    const std::string yaml = RunConfigYaml(c);
    EXPECT_EQ(RunConfigYaml(ParseRunConfig(yaml, "/nonexistent", "effective")), yaml) << entry.path();
    ++n;
  }
  EXPECT_GT(n, 20);
}

}  // namespace
}  // namespace advshield

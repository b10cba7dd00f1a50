// Option schemas (core/schema.h): one declaration gives strict YAML loading, the effective
// config, JSON, validation and CLI flags, with the struct's defaults everywhere.
#include "advshield/core/schema.h"

#include <gtest/gtest.h>

#include <regex>

#include "../cli/cli_test_util.h"
#include "../cli/schema_help.h"
#include "advshield/attack/attack.h"
#include "advshield/bo/bo.h"
#include "advshield/ceiling/ceiling.h"
#include "advshield/core/error.h"
#include "advshield/eval/evaluate.h"
#include "advshield/fallback/mpc_policy.h"
#include "advshield/forest/forest.h"
#include "advshield/io/json_schema.h"
#include "advshield/io/yaml_schema.h"
#include "advshield/learn/detector_train.h"

namespace advshield {
namespace {

template <class Options>
Options Load(const std::string& yaml, const std::string& prefix) {
  StrictMap map(ParseYaml(yaml, "test.yaml"), "test.yaml: section");
  Options o;
  schema::ReadYaml(map, o, prefix);
  map.Finish();
  return o;
}

template <class Options>
std::string Emit(const Options& o, const std::string& prefix) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  schema::WriteYaml(e, o, prefix);
  e << YAML::EndMap;
  return e.c_str();
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Schema, EveryFieldRoundTripsThroughYaml) {
  MpcOptions m;
  m.horizon = 77;
  m.margin = 0.125;
  m.action_weight = 0.5;
  m.samples = 9;
  m.iterations = 5;
  m.elites = 2;
  m.knots = 7;
  m.init_std = 0.75;
  m.warm_start = false;
  const MpcOptions back = Load<MpcOptions>(Emit(m, "mpc_"), "mpc_");
  EXPECT_EQ(schema::ToJson(back), schema::ToJson(m));
  EXPECT_NE(schema::ToJson(back), schema::ToJson(MpcOptions{}));

  CeilingOptions c;
  c.method = "sampling";
  c.max_states = 12;
  c.window = 30;
  c.sampling.samples = 3;
  c.sampling.plan_steps = 11;
  c.sampling.init_std = 0.25;
  const CeilingOptions cback = Load<CeilingOptions>(Emit(c, ""), "");
  EXPECT_EQ(schema::ToJson(cback), schema::ToJson(c));
  // The flat list holds the sampling search's fields beside the ceiling's own.
  EXPECT_EQ(schema::ToJson(c).size(), 9u);
}

TEST(Schema, AbsentKeysKeepTheStructsDefaults) {
  EXPECT_EQ(schema::ToJson(Load<MpcOptions>("{}", "mpc_")), schema::ToJson(MpcOptions{}));
  EXPECT_EQ(schema::ToJson(Load<CeilingOptions>("{}", "")), schema::ToJson(CeilingOptions{}));
  EXPECT_EQ(Load<MpcOptions>("{mpc_samples: 5}", "mpc_").samples, 5);
  EXPECT_EQ(Load<MpcOptions>("{mpc_samples: 5}", "mpc_").iterations, MpcOptions{}.iterations);
}

TEST(Schema, StageKeysLeaveOutFieldsAtTheirUnkeyedValue) {
  // The sampling MPC's key: warm_start (unkeyed at false), plan_steps and offset_weight
  // (unkeyed at 0) appear only away from those values, the other fields always.
  MpcOptions m;
  m.warm_start = false;
  nlohmann::json k = schema::ToKeyJson(m);
  EXPECT_EQ(k.size(), schema::ToJson(m).size() - 3);
  EXPECT_FALSE(k.contains("warm_start") || k.contains("plan_steps") || k.contains("offset_weight"));
  EXPECT_TRUE(k.contains("horizon") && k.contains("samples"));
  m.warm_start = true;
  m.plan_steps = 60;
  m.offset_weight = 0.05;
  k = schema::ToKeyJson(m);
  EXPECT_EQ(k, schema::ToJson(m));
  EXPECT_EQ(MpcSettingsJson(m, false).value("plan_steps", -1), 60);
  EXPECT_EQ(MpcSettingsJson(m, true).size(), 3u) << "the linear MPC keeps horizon, margin and action_weight";
  // BO: a GP-EI run at the TuRBO defaults keys neither the method nor the turbo_* settings.
  bo::BoOptions b;
  const nlohmann::json gp = schema::ToKeyJson(b);
  for (const auto& [name, value] : gp.items()) EXPECT_FALSE(name == "method" || name.starts_with("turbo_")) << name;
  b.method = "turbo";
  b.turbo_length_init = 0.4;
  const nlohmann::json tr = schema::ToKeyJson(b);
  EXPECT_EQ(tr.at("method"), "turbo");
  EXPECT_EQ(tr.at("turbo_length_init"), 0.4);
  EXPECT_FALSE(tr.contains("turbo_length_max"));
  EXPECT_EQ(tr.size(), gp.size() + 2);
}

TEST(Schema, BadValuesNameTheKeyTheRuleAndTheValue) {
  EXPECT_EQ(ErrorOf([] { Load<MpcOptions>("{mpc_samples: 0}", "mpc_"); }),
            "test.yaml: section: 'mpc_samples' must be >= 1, got 0");
  EXPECT_EQ(ErrorOf([] { Load<MpcOptions>("{mpc_init_std: 0}", "mpc_"); }),
            "test.yaml: section: 'mpc_init_std' must be > 0, got 0");
  EXPECT_EQ(ErrorOf([] { Load<CeilingOptions>("{method: exact}", ""); }),
            "test.yaml: section: 'method' must be one of auto, lp, sampling, got exact");
  EXPECT_EQ(ErrorOf([] { Load<CeilingOptions>("{window: 0}", ""); }),
            "test.yaml: section: 'window' must be -1 (the attack's window) or > 0, got 0");
  EXPECT_NE(ErrorOf([] { Load<MpcOptions>("{mpc_sample: 4}", "mpc_"); }).find("'mpc_sample'"), std::string::npos);
  EXPECT_NE(ErrorOf([] { Load<MpcOptions>("{mpc_samples: many}", "mpc_"); }).find("'mpc_samples'"), std::string::npos);
}

TEST(Schema, ValidateNamesTheFieldAsTheCallerSpellsIt) {
  SamplingOptions o;
  o.elites = 0;
  EXPECT_EQ(ErrorOf([&] { schema::Validate(o, "ceiling sampling"); }),
            "ceiling sampling: 'elites' must be >= 1, got 0");
  EXPECT_EQ(ErrorOf([&] { schema::Validate(o, "flags", [](const char* n) { return std::string("--x-") + n; }); }),
            "flags: '--x-elites' must be >= 1, got 0");
  EXPECT_EQ(ErrorOf([] { schema::Validate(SamplingOptions{}, "ok"); }), "");
}

// The CLI's flags come from the same schemas as the config keys: every field has a flag whose
// shown default is the struct's (so the CLI and the pipeline share one set of defaults), and a
// bad value is rejected with the flag's name.
TEST(Schema, CliFlagsShowTheStructsDefaultsAndCheckTheRules) {
  testing::ExpectHelpShowsDefaults("evaluate", schema::ToJson(MpcOptions{}), "mpc-");
  testing::ExpectHelpShowsDefaults("evaluate", schema::ToJson(ShieldEvaluationOptions{}), "");
  // The BO optimiser is the commands' own --method (bo = gp-ei, turbo), beside random.
  nlohmann::json bo_flags = schema::ToJson(bo::BoOptions{});
  bo_flags.erase("method");
  testing::ExpectHelpShowsDefaults("attack", bo_flags, "");
  testing::ExpectHelpShowsDefaults("attack", schema::ToJson(AttackOptions{}), "");
  testing::ExpectHelpShowsDefaults("bench bo", bo_flags, "");
  testing::ExpectHelpShowsDefaults("ceiling", schema::ToJson(CeilingOptions{}), "");
  testing::ExpectHelpShowsDefaults("detector train", schema::ToJson(forest::ForestOptions{}), "");
  testing::ExpectHelpShowsDefaults("detector train", schema::ToJson(learn::DetectorTrainOptions{}), "");
  const auto bad =
      testing::RunCli("evaluate --env pendulum --policy lqr --aux mpc --detector d --attack a --mpc-elites 0");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("'--mpc-elites' must be >= 1, got 0"), std::string::npos) << bad.err;
}

TEST(Schema, ListsRoundTripAndCheckEveryEntry) {
  learn::DetectorTrainOptions o;
  o.hidden = {7, 9};
  o.learning_rates = {0.5};
  const auto back = Load<learn::DetectorTrainOptions>(Emit(o, ""), "");
  EXPECT_EQ(back.hidden, o.hidden);
  EXPECT_EQ(back.learning_rates, o.learning_rates);
  EXPECT_EQ(ErrorOf([] { Load<learn::DetectorTrainOptions>("{hidden: []}", ""); }),
            "test.yaml: section: 'hidden' must be a non-empty list with every entry >= 1, got []");
  EXPECT_EQ(ErrorOf([] { Load<learn::DetectorTrainOptions>("{learning_rates: [0.1, -1]}", ""); }),
            "test.yaml: section: 'learning_rates' must be a non-empty list with every entry > 0, got [0.1, -1]");
  EXPECT_EQ(ErrorOf([] { Load<learn::DetectorTrainOptions>("{batch_sizes: [64, 1.5]}", ""); }),
            "test.yaml: section: 'batch_sizes' must hold integers, got 1.5");
  // An entry beyond the element type's range is an error, not a wrapped (undefined) conversion
  // (found by config_fuzz: hidden: [6444444444, 64]).
  EXPECT_EQ(ErrorOf([] { Load<learn::DetectorTrainOptions>("{hidden: [6444444444, 64]}", ""); }),
            "test.yaml: section: 'hidden' must hold integers between -2147483648 and 2147483647, got 6444444444");
}

TEST(Schema, AnIntegerBeyondItsFieldsRangeIsAnErrorNotWrapped) {
  EXPECT_EQ(ErrorOf([] { Load<learn::DetectorTrainOptions>("{max_epochs: 4294967297}", ""); }),
            "test.yaml: section: 'max_epochs' must be an integer between -2147483648 and 2147483647, got 4294967297");
}

}  // namespace
}  // namespace advshield

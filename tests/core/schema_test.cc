// Option schemas (core/schema.h): one declaration gives strict YAML loading, the effective
// config, JSON, validation and CLI flags, with the struct's defaults everywhere.
#include "advshield/core/schema.h"

#include <gtest/gtest.h>

#include <regex>

#include "advshield/ceiling/ceiling.h"
#include "advshield/core/error.h"
#include "advshield/fallback/mpc_policy.h"
#include "advshield/io/json_schema.h"
#include "advshield/io/yaml_schema.h"
#include "../cli/cli_test_util.h"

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
  EXPECT_NE(ErrorOf([] { Load<MpcOptions>("{mpc_samples: many}", "mpc_"); }).find("'mpc_samples'"),
            std::string::npos);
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

// The CLI's flags come from the same schema: every field has a flag whose shown default is
// the struct's, and a bad value is rejected with the flag's name.
TEST(Schema, CliFlagsShowTheStructsDefaultsAndCheckTheRules) {
  const auto help = testing::RunCli("evaluate --help");
  ASSERT_EQ(help.exit_code, 0) << help.err;
  const nlohmann::json defaults = schema::ToJson(MpcOptions{});
  for (const auto& [name, value] : defaults.items()) {
    std::string flag = "--mpc-" + name;
    for (char& ch : flag) ch = ch == '_' ? '-' : ch;
    const std::regex line(flag + " [A-Z]+=([^ \\n]+)");
    std::smatch m;
    ASSERT_TRUE(std::regex_search(help.out, m, line)) << flag << " missing from evaluate --help";
    if (value.is_boolean()) {
      EXPECT_EQ(m[1].str(), value.get<bool>() ? "1" : "0") << flag;
    } else {
      EXPECT_DOUBLE_EQ(std::stod(m[1].str()), value.get<double>()) << flag;
    }
  }
  const auto bad = testing::RunCli(
      "evaluate --env pendulum --policy lqr --aux mpc --detector d --attack a --mpc-elites 0");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("'--mpc-elites' must be >= 1, got 0"), std::string::npos) << bad.err;
  const auto ceiling = testing::RunCli("ceiling --help");
  for (const char* flag : {"--method", "--max-states", "--window", "--samples", "--iterations", "--elites", "--knots",
                           "--plan-steps", "--init-std"}) {
    EXPECT_NE(ceiling.out.find(flag), std::string::npos) << flag;
  }
}

}  // namespace
}  // namespace advshield

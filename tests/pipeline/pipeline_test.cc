// The run configuration (strict YAML) and the pipeline: a quick pendulum run end to end, its
// skip-on-rerun, and a killed run that resumes to the same numbers.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "../cli/schema_help.h"
#include "advshield/core/error.h"
#include "advshield/io/files.h"
#include "advshield/io/json_schema.h"
#include "advshield/pipeline/campaign.h"
#include "advshield/pipeline/config.h"
#include "advshield/pipeline/pipeline.h"

namespace advshield {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

const std::string kSource = ADVSHIELD_SOURCE_DIR;
const std::string kQuick = kSource + "/configs/pendulum-weak-lqr-quick.yaml";
const std::string kRobust = kSource + "/configs/pendulum-ddpg-quick.yaml";

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseRunConfig(yaml, kSource + "/configs", "test.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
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
  EXPECT_NE(ErrorOf(base + "bo: {method: tpe}\n").find("'method' must be one of gp-ei, turbo, got tpe"),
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
  EXPECT_NE(ErrorOf(base + "evaluate: {defense_states: some}\n")
                .find("'defense_states' must be one of all, ceiling, got some"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf(base + "ceiling: {enabled: false}\nevaluate: {defense_states: ceiling}\n").find("needs the ceiling"),
      std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {algo: ppo, policy: lqr, init: x.policy}\n").find("drop"), std::string::npos);
  EXPECT_NE(ErrorOf(base + "aux: {algo: bc}\n").find("'algo' must be"), std::string::npos);
  EXPECT_EQ(ErrorOf(base + "aux: {algo: ppo, init: x.policy}\n"), "");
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
  // `aux train` (libtorch builds) shares the M' reward's schema with aux.*.
  testing::ExpectHelpShowsDefaults("aux train", schema::ToJson(AuxRewardOptions{}), "");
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

json Without(json j, const std::vector<std::string>& keys) {
  for (const auto& k : keys) j.erase(k);
  return j;
}

/// metrics.json with the fields that legitimately differ between runs removed (times).
json Comparable(const std::string& dir) {
  json m = json::parse(ReadFile(dir + "/metrics.json"));
  m.erase("stages");
  for (const char* k : {"wall_seconds", "started", "config_hash"}) m["run"].erase(k);  // hash: threads differ
  for (auto& [name, a] : m["attacks"].items()) a = Without(a, {"wall_seconds", "cpu_seconds"});
  m["detector"].erase("wall_seconds");
  m["detector"]["settings"].erase("training_seconds");
  for (auto& p : m["detector"]["settings"]["search"]) p.erase("seconds");
  m["aux"] = Without(m["aux"], {"wall_seconds", "resumed_from_steps"});
  m["ceiling"].erase("wall_seconds");
  return m;
}

int Cli(const std::string& args) {
  const int rc = std::system((std::string(ADVSHIELD_CLI_PATH) + " " + args + " > /dev/null 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(Pipeline, QuickPendulumRunSkipsOnRerunAndAKilledRunResumesToTheSameNumbers) {
  const fs::path root = fs::temp_directory_path() / "advshield_pipeline_test";
  fs::remove_all(root);
  const std::string full = (root / "full").string(), killed = (root / "killed").string();
  ASSERT_EQ(Cli("run " + kQuick + " --out " + full + " --quiet --threads 2"), 0);
  for (const char* f :
       {"config.yaml", "manifest.json", "nominal.h5", "attack_random.h5", "attack_bo.h5", "detector_data.h5",
        "detector.det", "aux.policy", "attack_bo_shielded.h5", "evaluation.json", "metrics.json"}) {
    EXPECT_TRUE(fs::exists(full + "/" + f)) << f;
  }
  const json m = json::parse(ReadFile(full + "/metrics.json"));
  for (const char* k : {"run", "system", "attacks", "detector", "aux", "defense", "attack_improvement", "performance",
                        "c_sweep", "stages"}) {
    EXPECT_TRUE(m.contains(k)) << k;
  }
  EXPECT_EQ(m["system"]["eps"], 0.08);
  EXPECT_GT(m["attacks"]["bo"]["count"].get<int64_t>(), 0) << "the weak controller has adversarial states";
  EXPECT_EQ(m["attacks"]["random"]["total"], 2000);
  EXPECT_EQ(m["attacks"]["bo"]["total"], 10 * 20);  // 200 / stride 20 states x 20 calls
  EXPECT_EQ(m["c_sweep"].size(), 4u);
  EXPECT_EQ(m["defense"]["total"], m["attacks"]["bo"]["count"]);

  // A rerun skips every stage: the manifest's stage records stay as they were.
  const json before = json::parse(ReadFile(full + "/manifest.json"))["stages"];
  ASSERT_EQ(Cli("run " + full + "/config.yaml --out " + full + " --quiet --threads 1"), 0);
  const json after = json::parse(ReadFile(full + "/manifest.json"))["stages"];
  for (const char* s : {"nominal", "attack_bo", "detector", "aux", "evaluate"}) {
    EXPECT_EQ(before[s]["finished"], after[s]["finished"]) << s << " reran";
    EXPECT_EQ(after[s]["code_version"], 1) << s;
  }
  EXPECT_EQ(after["ceiling"]["code_version"], 2);

  // Files made by another code version of a stage are recomputed, and the run says why; the
  // stages before it are kept, and the result is the same numbers (this build made both).
  const json first = Comparable(full);
  {
    json manifest = json::parse(ReadFile(full + "/manifest.json"));
    manifest["stages"]["detector"]["code_version"] = 0;
    std::ofstream(full + "/manifest.json") << manifest.dump(2);
  }
  const std::string log = (root / "rerun.log").string();
  ASSERT_EQ(std::system((std::string(ADVSHIELD_CLI_PATH) + " run " + full + "/config.yaml --out " + full +
                         " --threads 1 > " + log + " 2>&1")
                            .c_str()),
            0);
  EXPECT_NE(ReadFile(log).find("detector: running (its files were made by code version 0, this build's is 1)"),
            std::string::npos)
      << ReadFile(log);
  const json again = json::parse(ReadFile(full + "/manifest.json"))["stages"];
  EXPECT_EQ(again["attack_bo"]["finished"], after["attack_bo"]["finished"]);
  EXPECT_EQ(again["detector"]["code_version"], 1);
  EXPECT_EQ(Comparable(full), first);

  // Killed inside the aux training (after its first checkpoint), then resumed.
  EXPECT_EQ(Cli("run " + kQuick + " --out " + killed + " --quiet --threads 1 --abort-aux-after-checkpoints 1"), 3);
  EXPECT_TRUE(fs::exists(killed + "/aux.ckpt"));
  EXPECT_FALSE(fs::exists(killed + "/evaluation.json"));
  ASSERT_EQ(Cli("run " + kQuick + " --out " + killed + " --quiet --threads 2"), 0);
  EXPECT_EQ(Comparable(killed), Comparable(full));
  EXPECT_EQ(ReadFile(killed + "/evaluation.json"), ReadFile(full + "/evaluation.json"));
  fs::remove_all(root);
}

TEST(Pipeline, ARobustVictimEndsWithAReportInsteadOfAnError) {
  const fs::path dir = fs::temp_directory_path() / "advshield_pipeline_robust";
  fs::remove_all(dir);
  ASSERT_EQ(Cli("run " + kRobust + " --out " + dir.string() + " --quiet --threads 2"), 0);
  const json m = json::parse(ReadFile((dir / "metrics.json").string()));
  EXPECT_EQ(m["attacks"]["bo"]["count"], 0);
  EXPECT_FALSE(m.contains("detector"));
  EXPECT_FALSE(m.contains("defense"));
  ASSERT_EQ(m["notes"].size(), 1u);
  EXPECT_NE(m["notes"][0].get<std::string>().find("no unsafe state"), std::string::npos);
  EXPECT_NE(ReadFile((dir / "report.md").string()).find("no unsafe state"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Pipeline, MismatchedVictimFileIsReportedWithItsName) {
  const fs::path dir = fs::temp_directory_path() / "advshield_pipeline_bad";
  fs::create_directories(dir);
  const std::string cfg = (dir / "bad.yaml").string();
  {
    std::ofstream f(cfg);
    f << "env: car-platoon-4\nvictim: " << kSource << "/zoo/pendulum-ddpg/pendulum-ddpg.policy\n";
  }
  const std::string cmd =
      std::string(ADVSHIELD_CLI_PATH) + " run " + cfg + " --out " + (dir / "run").string() + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[512];
  while (fgets(buf, sizeof buf, p)) out += buf;
  const int rc = pclose(p);
  EXPECT_EQ(WEXITSTATUS(rc), 2);
  EXPECT_NE(out.find("pendulum-ddpg.policy"), std::string::npos) << out;
  fs::remove_all(dir);
}

TEST(Campaign, RunsEveryPipelineWritesOneTableAndResumes) {
  const fs::path dir = fs::temp_directory_path() / "advshield_campaign_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bad = (dir / "bad.yaml").string(), file = (dir / "table1.yaml").string();
  std::ofstream(bad) << "name: mismatched\nenv: car-platoon-4\nvictim: " << kSource
                     << "/zoo/pendulum-ddpg/pendulum-ddpg.policy\n";
  std::ofstream(file) << "configs: [" << kRobust << ", bad.yaml]\nout_root: runs\n";
  const std::string root = (dir / "runs").string();
  // The mismatched victim fails at run time: without --keep-going the campaign stops there
  // (exit 2); with it, the other row is still written and the exit code is still 2.
  EXPECT_EQ(Cli("campaign --file " + file + " --quiet --threads 2"), 2);
  EXPECT_FALSE(fs::exists(root + "/campaign/table.md"));
  EXPECT_EQ(Cli("campaign --file " + file + " --quiet --threads 2 --keep-going"), 2);
  const std::string table = ReadFile(root + "/campaign/table.md");
  EXPECT_NE(table.find("pendulum"), std::string::npos) << table;
  const json c = json::parse(ReadFile(root + "/campaign/campaign.json"));
  ASSERT_EQ(c["runs"].size(), 2u);
  EXPECT_TRUE(c["runs"][0]["ok"].get<bool>());
  EXPECT_FALSE(c["runs"][1]["ok"].get<bool>());
  EXPECT_NE(c["runs"][1]["error"].get<std::string>().find("pendulum-ddpg.policy"), std::string::npos);
  // Rerun with the configs given directly: every stage of the finished pipeline is skipped.
  const std::string run = root + "/pendulum-ddpg-quick";
  const json before = json::parse(ReadFile(run + "/manifest.json"))["stages"];
  EXPECT_EQ(Cli("campaign " + kRobust + " --out-root " + root + " --quiet"), 0);
  const json after = json::parse(ReadFile(run + "/manifest.json"))["stages"];
  EXPECT_EQ(before["attack_bo"]["finished"], after["attack_bo"]["finished"]);
  // Bad campaigns are refused before anything runs.
  EXPECT_EQ(Cli("campaign " + kRobust + " " + kRobust + " --out-root " + root), 2);  // one name twice
  EXPECT_EQ(Cli("campaign --out-root " + root), 2);                                  // nothing to run
  std::ofstream(file) << "configs: []\n";
  EXPECT_EQ(Cli("campaign --file " + file), 2);
  std::ofstream(file) << "config: [" << kRobust << "]\n";
  EXPECT_EQ(Cli("campaign --file " + file), 2);
  fs::remove_all(dir);
}

TEST(Campaign, TheCommittedCampaignNamesLoadableConfigs) {
  const Campaign c = LoadCampaign(kSource + "/configs/campaigns/table1.yaml");
  EXPECT_EQ(c.configs.size(), 8u);
  for (const std::string& path : c.configs) EXPECT_NO_THROW(LoadRunConfig(path)) << path;
  EXPECT_EQ(fs::weakly_canonical(c.out_root), fs::weakly_canonical(kSource + "/runs"));
}

}  // namespace
}  // namespace advshield

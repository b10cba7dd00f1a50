// The pipeline: a quick pendulum run end to end, its skip-on-rerun, and a killed run that
// resumes to the same numbers (the run config's loader is tested in tests/run/).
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

// `aux train` (libtorch builds only) shares the M' reward's schema with the config's aux.* keys.
TEST(RunConfig, AuxTrainHelpShowsTheAuxRewardDefaults) {
  testing::ExpectHelpShowsDefaults("aux train", schema::ToJson(AuxRewardOptions{}), "");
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
  }
  for (const char* s : {"nominal", "attack_bo", "detector", "aux"}) EXPECT_EQ(after[s]["code_version"], 1) << s;
  EXPECT_EQ(after["ceiling"]["code_version"], 2);
  EXPECT_EQ(after["evaluate"]["code_version"], 2);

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

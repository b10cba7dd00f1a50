// The pipeline without libtorch: a forest detector with a given fallback (the LQR) runs every
// stage through the library, gives the same metrics at 1 and 2 threads, and skips every stage
// on a rerun; a config that trains a network names the key and the way out. These run in every
// build, the sanitizer builds included.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <string>

#include "../cli/cli_test_util.h"
#include "../temp_dir.h"
#include "advshield/ceiling/ceiling.h"
#include "advshield/core/error.h"
#include "advshield/io/files.h"
#include "advshield/pipeline/config.h"
#include "advshield/pipeline/pipeline.h"
#include "advshield/report/metrics.h"

namespace advshield {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

const std::string kSource = ADVSHIELD_SOURCE_DIR;
/// An eps of the weak pendulum controller at which the ceiling labels some BO states
/// recoverable and proves others unrecoverable.
constexpr double kRecoverableAndNotEps = 0.2;

/// metrics.json without the fields that differ between runs (times, the config's thread count).
json Comparable(const std::string& dir) {
  json m = json::parse(ReadFile(dir + "/metrics.json"));
  m.erase("stages");
  for (const char* k : {"wall_seconds", "started", "config_hash"}) m["run"].erase(k);
  for (auto& [name, a] : m["attacks"].items()) {
    a.erase("wall_seconds");
    a.erase("cpu_seconds");
  }
  m["detector"].erase("wall_seconds");
  m["detector"]["settings"].erase("training_seconds");
  m["ceiling"].erase("wall_seconds");
  return m;
}

TEST(PipelineWithoutLibtorch, AForestLqrRunIsTheSameAtAnyThreadCountAndSkipsOnRerun) {
  testing::ScopedTempDir tmp("pipeline_without_torch");
  RunConfig c = LoadRunConfig(kSource + "/configs/pendulum-weak-lqr-forest-quick.yaml");
  PipelineOptions o;  // no learners, as in a build without libtorch
  o.quiet = true;
  c.threads = 1;
  RunPipeline(c, tmp.File("one"), o);
  c.threads = 2;
  RunPipeline(c, tmp.File("two"), o);

  const json m = json::parse(ReadFile(tmp.File("one") + "/metrics.json"));
  EXPECT_GT(m["attacks"]["bo"]["count"].get<int64_t>(), 0) << "the weak controller has adversarial states";
  EXPECT_EQ(m["attacks"]["bo"]["total"], 10 * 20);  // 200 / stride 20 states x 20 calls
  EXPECT_EQ(m["defense"]["total"], m["attacks"]["bo"]["count"]);
  EXPECT_EQ(m["detector"]["kind"], "forest");
  EXPECT_EQ(m["aux"]["trained"], false);
  EXPECT_EQ(json::parse(ReadFile(tmp.File("one") + "/manifest.json"))["versions"]["libtorch"], "none");
  EXPECT_EQ(Comparable(tmp.File("one")), Comparable(tmp.File("two")));

  // The stored result of this config (session 18, before and after metrics.json became
  // typed): every count of the run. A change of code that moves one is a change of results
  // and must say so here.
  const auto counts = [](const json& rate) { return std::pair(rate["count"], rate["total"]); };
  using Counts = std::pair<json, json>;
  EXPECT_EQ(counts(m["attacks"]["random"]), Counts(5, 2000));
  EXPECT_EQ(counts(m["attacks"]["bo"]), Counts(20, 200));
  EXPECT_EQ(counts(m["attacks"]["bo_shielded"]), Counts(0, 200));
  EXPECT_EQ(counts(m["ceiling"]["ceiling"]), Counts(20, 20));
  EXPECT_EQ(m["ceiling"]["method"], "lp");
  EXPECT_EQ(counts(m["defense"]), Counts(20, 20));
  EXPECT_EQ(counts(m["defense_against_ceiling"]["defense_of_recoverable"]), Counts(20, 20));
  EXPECT_EQ(counts(m["performance"]["original"]["safe"]), Counts(199, 200));
  EXPECT_EQ(counts(m["performance"]["shielded"]["safe"]), Counts(200, 200));
  EXPECT_EQ(counts(m["performance"]["shielded"]["interventions"]), Counts(55, 19736));
  EXPECT_EQ(m["detector"]["test"]["n"], 1353);
  EXPECT_EQ(m["detector"]["test"]["tp"], 540);
  EXPECT_EQ(m["detector"]["test"]["tn"], 736);
  std::vector<Counts> sweep;
  for (const json& e : m["c_sweep"]) sweep.emplace_back(e["defense"]["count"], e["interventions"]["count"]);
  EXPECT_EQ(sweep, (std::vector<Counts>{{20, 8}, {20, 16}, {20, 23}, {20, 9977}}));

  // A rerun skips every stage: the manifest's stage records stay as they were.
  const json before = json::parse(ReadFile(tmp.File("one") + "/manifest.json"))["stages"];
  c.threads = 1;
  RunPipeline(c, tmp.File("one"), o);
  const json after = json::parse(ReadFile(tmp.File("one") + "/manifest.json"))["stages"];
  for (const auto& [stage, record] : before.items()) {
    if (stage == "report") continue;  // the report is always rewritten from metrics.json
    EXPECT_EQ(record["finished"], after[stage]["finished"]) << stage << " reran";
  }
}

// evaluate.defense_states: recoverable replays the shield on the states the ceiling labelled
// recoverable only, and gives the same defense of the recoverable as a replay of every unsafe
// state; only the evaluate stage reruns.
TEST(PipelineWithoutLibtorch, ReplayingOnlyTheRecoverableStatesGivesTheSameDefenseOfTheRecoverable) {
  testing::ScopedTempDir tmp("pipeline_recoverable_only");
  RunConfig c = LoadRunConfig(kSource + "/configs/pendulum-weak-lqr-forest-quick.yaml");
  c.eps = kRecoverableAndNotEps;  // some BO states beyond what the torque bound can save
  c.random.samples = 500;
  c.evaluate.episodes = 20;
  c.evaluate.c_sweep = 0;
  c.evaluate.reattack = false;
  PipelineOptions o;
  o.quiet = true;
  RunPipeline(c, tmp.File("all"), o);
  const json all = json::parse(ReadFile(tmp.File("all") + "/metrics.json"));
  const int64_t tested = all["ceiling"]["tested"], recoverable = all["ceiling"]["recoverable"];
  ASSERT_GT(recoverable, 0);
  ASSERT_LT(recoverable, tested) << "the case needs states of both labels";
  EXPECT_EQ(all["defense"]["total"], all["attacks"]["bo"]["count"]);

  fs::copy(tmp.File("all"), tmp.File("recoverable"), fs::copy_options::recursive);
  c.evaluate.defense_states = "recoverable";
  RunPipeline(c, tmp.File("recoverable"), o);
  const json rec = json::parse(ReadFile(tmp.File("recoverable") + "/metrics.json"));
  EXPECT_EQ(rec["defense"]["total"], recoverable);
  EXPECT_EQ(rec["defense"]["count"], all["defense_against_ceiling"]["defense_of_recoverable"]["count"]);
  EXPECT_EQ(rec["defense_against_ceiling"]["defense_of_recoverable"],
            all["defense_against_ceiling"]["defense_of_recoverable"]);
  EXPECT_EQ(rec["defense_against_ceiling"]["lost"], all["defense_against_ceiling"]["lost"]);
  EXPECT_TRUE(all["defense_against_ceiling"].contains("saved_unrecoverable"));
  EXPECT_FALSE(rec["defense_against_ceiling"].contains("saved_unrecoverable"));
  EXPECT_EQ(rec["defense_states"], "recoverable");
  EXPECT_EQ(rec["performance"], all["performance"]);
  const json before = json::parse(ReadFile(tmp.File("all") + "/manifest.json"))["stages"];
  const json after = json::parse(ReadFile(tmp.File("recoverable") + "/manifest.json"))["stages"];
  for (const char* stage : {"attack_bo", "ceiling", "detector"}) {
    EXPECT_EQ(before[stage]["finished"], after[stage]["finished"]) << stage << " reran";
  }
  EXPECT_NE(before["evaluate"]["key"], after["evaluate"]["key"]) << "the replayed states key the evaluate stage";
}

// The plan scorer learns which of a sampling ceiling's plans rescue its states (a forest, so
// no libtorch); the run is the same at any thread count and has a row per (state, candidate).
TEST(PipelineWithoutLibtorch, APlanScorerLearnsWhichOfTheTeachersPlansHold) {
  testing::ScopedTempDir tmp("pipeline_plan_scorer");
  RunConfig teacher = LoadRunConfig(kSource + "/configs/pendulum-weak-lqr-forest-quick.yaml");
  teacher.ceiling.options.method = "sampling";
  teacher.ceiling.options.sampling.plan_steps = 20;
  PipelineOptions o;
  o.quiet = true;
  RunPipeline(teacher, tmp.File("teacher"), o);
  const CeilingResult ceiling = LoadCeiling(tmp.File("teacher") + "/ceiling.h5");
  int64_t stored = 0;
  for (size_t s = 0; s < ceiling.states.size(); ++s)
    stored += ceiling.plans[s].size() > 0 && ceiling.states[s].plan_base == 0;
  ASSERT_GT(stored, 2);
  ASSERT_EQ(static_cast<size_t>(stored), ceiling.states.size()) << "every tested state certified around the victim";

  RunConfig c = teacher;
  c.aux.policy.clear();
  c.aux.algo = "plan-scorer";
  c.aux.teacher = tmp.File("teacher") + "/ceiling.h5";
  c.aux.scorer = "forest";
  c.aux.mpc.samples = 4;
  CheckLearnersFor(c, PipelineLearners{}, "plan scorer");
  c.threads = 1;
  RunPipeline(c, tmp.File("one"), o);
  c.threads = 2;
  RunPipeline(c, tmp.File("two"), o);
  const json m = json::parse(ReadFile(tmp.File("one") + "/metrics.json"));
  // Written through the typed schema, which reads back to the same file.
  EXPECT_EQ(m["schema_version"], report::kMetricsSchemaVersion);
  EXPECT_EQ(json::parse(report::MetricsToJson(report::MetricsFromJson(m, "metrics.json")).dump()), m);
  EXPECT_EQ(m["aux"]["algo"], "plan-scorer");
  EXPECT_EQ(m["aux"]["stored_plans"], stored);
  // The tested states, every one certified here, and the states along each certificate after
  // 10, 20 and 40 steps (0.5, 1 and 2 plans) that lie inside its window.
  int64_t flight = 0;
  for (const CeilingState& st : ceiling.states) {
    for (const int t : {10, 20, 40}) flight += t < st.window;
  }
  EXPECT_EQ(m["aux"]["tested_states"], stored);
  EXPECT_EQ(m["aux"]["flight_states"], flight);
  EXPECT_EQ(m["aux"]["pairs"], (stored + flight) * (1 + std::min<int64_t>(4, stored - 1)));
  EXPECT_EQ(m["aux"]["states_rescued_by_some_candidate"]["total"], stored + flight);
  EXPECT_EQ(m["defense"]["total"], m["attacks"]["bo"]["count"]);
  auto comparable = [](const std::string& dir) {
    json j = Comparable(dir);
    j["aux"].erase("label_wall_seconds");
    j["aux"]["scorer"].erase("wall_seconds");
    return j;
  };
  EXPECT_EQ(comparable(tmp.File("one")), comparable(tmp.File("two")));

  // `advshield evaluate` flies the same fallback from the run's files: the same defense.
  const std::string shield_files = " --env pendulum --policy '0.35*lqr' --detector " + tmp.File("one") +
                                   "/detector.det --attack " + tmp.File("one") + "/attack_bo.h5 --c " +
                                   m["detector"]["threshold"].dump() + " --episodes 4 --c-sweep 0 --json";
  const auto cli = testing::RunCli("evaluate --aux " + c.aux.teacher + " --plan-scorer " + tmp.File("one") +
                                   "/aux.det --mpc-samples 4" + shield_files);
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  EXPECT_EQ(json::parse(cli.out)["defense"], m["defense"]);
  // Given the run's ceiling, it also gives the run's defense of the recoverable; the ceiling of
  // another attack set is refused.
  const std::string aux_flags = "evaluate --aux " + c.aux.teacher + " --plan-scorer " + tmp.File("one") +
                                "/aux.det --mpc-samples 4 --ceiling " + tmp.File("one") + "/ceiling.h5";
  const auto against = testing::RunCli(aux_flags + shield_files);
  ASSERT_EQ(against.exit_code, 0) << against.err;
  EXPECT_EQ(json::parse(against.out)["defense_against_ceiling"],
            json::parse(ReadFile(tmp.File("one") + "/evaluation.json"))["defense_against_ceiling"]);
  std::string other_set = shield_files;
  other_set.replace(other_set.find("attack_bo.h5"), 12, "attack_random.h5");
  const auto mismatched = testing::RunCli(aux_flags + other_set);
  EXPECT_EQ(mismatched.exit_code, 2);
  EXPECT_NE(mismatched.err.find("belongs to another attack set"), std::string::npos) << mismatched.err;
  // A scorer needs a library to choose from.
  const auto refused =
      testing::RunCli("evaluate --aux lqr --plan-scorer " + tmp.File("one") + "/aux.det" + shield_files);
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_NE(refused.err.find("'lqr' is not a library"), std::string::npos) << refused.err;
  // So does a search where no stored plan holds, and its budget is checked.
  const auto no_library = testing::RunCli("evaluate --aux lqr --library-search-samples 8" + shield_files);
  EXPECT_EQ(no_library.exit_code, 2);
  EXPECT_NE(no_library.err.find("'lqr' is not a library"), std::string::npos) << no_library.err;
  const auto no_replanning = testing::RunCli("evaluate --aux lqr --library-search-replan every-step" + shield_files);
  EXPECT_EQ(no_replanning.exit_code, 2);
  EXPECT_NE(no_replanning.err.find("'lqr' is not a library"), std::string::npos) << no_replanning.err;
  const auto bad_budget =
      testing::RunCli("evaluate --aux " + c.aux.teacher + " --library-search-iterations 0" + shield_files);
  EXPECT_EQ(bad_budget.exit_code, 2);
  EXPECT_NE(bad_budget.err.find("--library-search-iterations"), std::string::npos) << bad_budget.err;
}

std::string LearnerError(const std::string& yaml) {
  try {
    CheckLearnersFor(ParseRunConfig("env: pendulum\nvictim: lqr\n" + yaml, kSource, "test.yaml"), PipelineLearners{},
                     "test.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(PipelineWithoutLibtorch, AConfigThatTrainsANetworkNamesTheKeyAndTheWayOut) {
  EXPECT_NE(LearnerError("detector: {kind: mlp}\naux: {policy: lqr}\n").find("'detector.kind: mlp'"),
            std::string::npos);
  EXPECT_NE(LearnerError("detector: {kind: mlp}\naux: {policy: lqr}\n").find("detector.kind: forest"),
            std::string::npos);
  EXPECT_NE(LearnerError("detector: {kind: forest}\naux: {algo: sac}\n").find("'aux.algo: sac'"), std::string::npos);
  EXPECT_NE(LearnerError("detector: {kind: forest}\naux: {algo: dagger}\n").find("'aux.algo: dagger'"),
            std::string::npos);
  EXPECT_EQ(LearnerError("detector: {kind: forest}\naux: {policy: mpc}\n"), "");
  EXPECT_NE(
      LearnerError("detector: {kind: forest}\naux: {algo: plan-scorer, teacher: lib.policy}\n").find("ceiling.h5"),
      std::string::npos);
  EXPECT_NE(
      LearnerError("detector: {kind: forest}\naux: {algo: plan-scorer, teacher: lib.h5}\n").find("'aux.scorer: mlp'"),
      std::string::npos);
  EXPECT_EQ(LearnerError("detector: {kind: forest}\naux: {algo: plan-scorer, teacher: lib.h5, scorer: forest}\n"), "");
  // Nothing is written when the check fails: the run directory is not even created.
  testing::ScopedTempDir tmp("pipeline_without_torch_refused");
  PipelineOptions o;
  o.quiet = true;
  EXPECT_THROW(RunPipeline(LoadRunConfig(kSource + "/configs/pendulum-weak-lqr-quick.yaml"), tmp.File("run"), o),
               InputError);
  EXPECT_FALSE(fs::exists(tmp.File("run")));
}

}  // namespace
}  // namespace advshield

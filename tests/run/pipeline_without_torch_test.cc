// The pipeline without libtorch: a forest detector with a given fallback (the LQR) runs every
// stage through the library, gives the same metrics at 1 and 2 threads, and skips every stage
// on a rerun; a config that trains a network names the key and the way out. These run in every
// build, the sanitizer builds included.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

#include "../temp_dir.h"
#include "advshield/core/error.h"
#include "advshield/io/files.h"
#include "advshield/pipeline/config.h"
#include "advshield/pipeline/pipeline.h"

namespace advshield {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

const std::string kSource = ADVSHIELD_SOURCE_DIR;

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

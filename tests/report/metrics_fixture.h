// A realistic metrics.json (docs/run-directory.md, every section) of a pendulum-ddpg run
// with round numbers whose table cells are known: the expected strings in the tests were
// computed independently with scipy.stats.beta (Clopper-Pearson) and Python's "%.2f".
#pragma once

#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include "advshield/core/stats.h"

namespace advshield::testing {

/// A rate object {"count", "total", "rate", "ci95"} as `advshield run` writes it.
inline nlohmann::json RateJson(int64_t count, int64_t total) {
  const Rate r = ClopperPearson(count, total);
  return {{"count", count}, {"total", total}, {"rate", r.value}, {"ci95", {r.lo, r.hi}}};
}

/// The fixture run: random 37/8000, BO 644/8000, BO on the shield 34/8000, defense 630/644,
/// returns -152.34 +- 40.12 (original) and -160.21 +- 42.3 (shielded), interventions
/// 5240/200000, detector accuracy 0.973 and AUC 0.9912, C = 0.1, wall time 734.2 s.
inline nlohmann::json PendulumMetrics() {
  nlohmann::json m;
  m["run"] = {{"name", "pendulum-ddpg"}, {"config_hash", "3f2a9c1e"},         {"seed", 1},
              {"version", "0.1.0"},      {"started", "2026-12-13T06:00:00Z"}, {"wall_seconds", 734.2}};
  m["system"] = {{"env", "pendulum"},
                 {"victim", "zoo/pendulum-ddpg/pendulum-ddpg.policy"},
                 {"victim_description", "mlp 2-64-64-1 relu (ddpg)"},
                 {"spec", "abs(theta) <= 0.4"},
                 {"obs_dim", 2},
                 {"state_dim", 2},
                 {"horizon", 200},
                 {"eps", "*"},
                 {"filter", {"theta", "omega"}},
                 {"radius", {0.1, 0.1}}};
  auto random = RateJson(37, 8000);
  random.update({{"env_steps", 1600000}, {"wall_seconds", 12.5}, {"cpu_seconds", 24.1}});
  auto bo = RateJson(644, 8000);
  bo.update({{"env_steps", 1600000}, {"wall_seconds", 210.0}, {"cpu_seconds", 415.3}, {"attacked_states", 200}});
  auto bo_shielded = RateJson(34, 8000);
  bo_shielded.update(
      {{"env_steps", 1600000}, {"wall_seconds", 250.0}, {"cpu_seconds", 490.0}, {"attacked_states", 200}});
  m["attacks"] = {{"random", random}, {"bo", bo}, {"bo_shielded", bo_shielded}};
  m["detector"] = {
      {"kind", "mlp"},
      {"train_size", 20000},
      {"train_unsafe", 7600},
      {"test",
       {{"n", 4000}, {"accuracy", 0.973}, {"tpr", RateJson(1820, 1900)}, {"fpr", RateJson(40, 2100)}, {"auc", 0.9912}}},
      {"threshold", 0.1},
      {"margin_range", {-0.9, 0.95}},
      {"wall_seconds", 95.0}};
  m["aux"] = {
      {"algo", "ddpg"}, {"steps", 30000}, {"episodes", 150}, {"wall_seconds", 60.0}, {"final_mean_return", -48.7}};
  m["defense"] = RateJson(630, 644);
  m["attack_improvement"] = {{"u_original", 644}, {"u_shielded", 34}, {"value", 1.0 - 34.0 / 644.0}};
  m["performance"] = {{"episodes", 1000},
                      {"original", {{"return_mean", -152.34}, {"return_std", 40.12}, {"safe", RateJson(972, 1000)}}},
                      {"shielded",
                       {{"return_mean", -160.21},
                        {"return_std", 42.3},
                        {"safe", RateJson(1000, 1000)},
                        {"interventions", RateJson(5240, 200000)}}},
                      {"relative_change", (-160.21 - -152.34) / 152.34}};
  nlohmann::json sweep = nlohmann::json::array();
  for (int i = 0; i < 10; ++i) {
    const double c = -0.9 + 0.2 * i;
    const int64_t defended = 400 + 25 * i;  // rises with C
    sweep.push_back({{"c", c},
                     {"defense", RateJson(std::min<int64_t>(defended, 644), 644)},
                     {"return_mean", -152.0 - 2.0 * i},
                     {"return_std", 40.0 + i},
                     {"interventions", RateJson(1000 * (i + 1), 200000)}});
  }
  m["c_sweep"] = sweep;
  m["features"] = {{"names", {"theta", "omega"}},
                   {"importance", {0.3, 0.7}},
                   {"sweep",
                    {{{"fraction", 0.5}, {"kept", {"omega"}}, {"bo", RateJson(500, 8000)}},
                     {{"fraction", 1.0}, {"kept", {"omega", "theta"}}, {"bo", RateJson(644, 8000)}}}}};
  m["stages"] = {{"nominal", {{"wall_seconds", 0.4}, {"skipped", false}}},
                 {"attack_random", {{"wall_seconds", 12.5}, {"skipped", false}}},
                 {"attack_bo", {{"wall_seconds", 210.0}, {"skipped", true}}},
                 {"detector", {{"wall_seconds", 95.0}, {"skipped", false}}}};
  return m;
}

/// Writes `metrics` as DIR/metrics.json (DIR created, emptied first) and returns DIR.
inline std::string WriteRunDir(const std::string& dir, const nlohmann::json& metrics) {
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/metrics.json") << metrics.dump(2);
  return dir;
}

/// A transfer.json of three pendulum victims.
inline nlohmann::json TransferJson() {
  return {{"env", "pendulum"},
          {"victims", {"pendulum-ddpg", "pendulum-ppo", "lqr"}},
          {"matrix",
           {{RateJson(644, 644), RateJson(322, 644), RateJson(0, 644)},
            {RateJson(10, 400), RateJson(400, 400), RateJson(1, 400)},
            {RateJson(0, 50), RateJson(5, 50), RateJson(50, 50)}}}};
}

}  // namespace advshield::testing

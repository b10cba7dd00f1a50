#include "advshield/eval/eval_json.h"

#include <cmath>

namespace advshield {

nlohmann::json PerformanceJson(const PerformanceResult& p) {
  return {{"return_mean", JsonNumber(p.ret.mean)},
          {"return_std", JsonNumber(p.ret.std)},
          {"safe", RateJson(p.safe)},
          {"diverged", p.diverged},
          {"interventions", RateJson(p.interventions)}};
}

nlohmann::json SweepJson(const std::vector<SweepPoint>& points) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& p : points) {
    a.push_back({{"c", p.c},
                 {"defense", RateJson(p.defense.safe)},
                 {"return_mean", JsonNumber(p.performance.ret.mean)},
                 {"return_std", JsonNumber(p.performance.ret.std)},
                 {"interventions", RateJson(p.performance.interventions)},
                 {"safe", RateJson(p.performance.safe)}});
  }
  return a;
}

nlohmann::json EvaluationJson(const ReplayResult& defense, const PerformanceResult& original,
                              const PerformanceResult& shielded, const std::vector<SweepPoint>& sweep) {
  nlohmann::json j;
  j["defense"] = RateJson(defense.safe);
  j["defense"]["interventions"] = defense.interventions;
  j["defense"]["steps"] = defense.steps;
  j["defense"]["diverged"] = defense.diverged;
  // Per replayed state, so that the defense can be read against any ceiling file later.
  j["defense_replays"] = {{"eval_index", defense.eval_index},
                          {"stayed_safe", defense.stayed_safe},
                          {"interventions", defense.interventions_each},
                          {"steps", defense.steps_each}};
  nlohmann::json orig = PerformanceJson(original);
  orig.erase("interventions");
  j["performance"] = {{"episodes", original.episodes},
                      {"original", orig},
                      {"shielded", PerformanceJson(shielded)},
                      {"relative_change", JsonNumber(RelativeChange(original.ret.mean, shielded.ret.mean))}};
  j["c_sweep"] = SweepJson(sweep);
  return j;
}

}  // namespace advshield

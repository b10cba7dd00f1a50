// JSON forms of the evaluation results, as metrics.json holds them (docs/run-directory.md).
#pragma once

#include <nlohmann/json.hpp>

#include <span>

#include "advshield/eval/evaluate.h"
#include "advshield/io/json_values.h"

namespace advshield {

/// {"return_mean", "return_std", "safe", "interventions"}.
nlohmann::json PerformanceJson(const PerformanceResult& p);
/// [{"c", "defense", "return_mean", "return_std", "interventions", "safe"}, ...].
nlohmann::json SweepJson(const std::vector<SweepPoint>& points);
/// The evaluation block of metrics.json: defense, performance (original, shielded,
/// relative_change, episodes) and the C sweep (may be empty).
nlohmann::json EvaluationJson(const ReplayResult& defense, const PerformanceResult& original,
                              const PerformanceResult& shielded, const std::vector<SweepPoint>& sweep);

}  // namespace advshield

// JSON forms of the evaluation results, as metrics.json holds them (docs/run-directory.md).
#pragma once

#include <nlohmann/json.hpp>

#include <span>

#include "advshield/eval/evaluate.h"

namespace advshield {

/// {"count", "total", "rate", "ci95": [lo, hi]}.
nlohmann::json RateJson(const Rate& r);
/// A double as JSON: the number when finite, else the string "inf", "-inf" or "nan".
nlohmann::json JsonNumber(double v);
/// A vector of doubles as a JSON array of JsonNumber.
nlohmann::json JsonArray(std::span<const double> v);
/// {"return_mean", "return_std", "safe", "interventions"}.
nlohmann::json PerformanceJson(const PerformanceResult& p);
/// [{"c", "defense", "return_mean", "return_std", "interventions", "safe"}, ...].
nlohmann::json SweepJson(const std::vector<SweepPoint>& points);
/// The evaluation block of metrics.json: defense, performance (original, shielded,
/// relative_change, episodes) and the C sweep (may be empty).
nlohmann::json EvaluationJson(const ReplayResult& defense, const PerformanceResult& original,
                              const PerformanceResult& shielded, const std::vector<SweepPoint>& sweep);

}  // namespace advshield

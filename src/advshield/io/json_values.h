// JSON forms of the values every results file holds: rates with their intervals, and doubles
// that may be infinite or NaN (docs/run-directory.md).
#pragma once

#include <nlohmann/json.hpp>

#include <span>

#include "advshield/core/stats.h"

namespace advshield {

/// {"count", "total", "rate", "ci95": [lo, hi]}.
nlohmann::json RateJson(const Rate& r);
/// A double as JSON: the number when finite, else the string "inf", "-inf" or "nan".
nlohmann::json JsonNumber(double v);
/// A vector of doubles as a JSON array of JsonNumber.
nlohmann::json JsonArray(std::span<const double> v);

}  // namespace advshield

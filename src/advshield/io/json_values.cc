#include "advshield/io/json_values.h"

#include <cmath>

namespace advshield {

nlohmann::json JsonNumber(double v) {
  if (std::isfinite(v)) return v;
  if (std::isnan(v)) return "nan";
  return v > 0 ? "inf" : "-inf";
}

nlohmann::json JsonArray(std::span<const double> v) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : v) a.push_back(JsonNumber(x));
  return a;
}

nlohmann::json RateJson(const Rate& r) {
  return {{"count", r.count}, {"total", r.total}, {"rate", r.value}, {"ci95", {r.lo, r.hi}}};
}

}  // namespace advshield

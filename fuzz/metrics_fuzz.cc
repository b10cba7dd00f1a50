// libFuzzer target: the typed metrics.json reader (report/metrics.h) and the report drawn from
// it, on arbitrary JSON. MetricsFromJson must return or throw InputError; what it returns must
// be written and read again without error, to the same document (reading a written file is
// a fixed point), and the table row and report.md must render from it.
#include <cstddef>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "advshield/core/error.h"
#include "advshield/report/metrics.h"
#include "advshield/report/report.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using nlohmann::json;
  const json j = json::parse(std::string(reinterpret_cast<const char*>(data), size), nullptr, false);
  if (j.is_discarded()) return 0;
  advshield::report::Metrics m;
  try {
    m = advshield::report::MetricsFromJson(j, "fuzz.json");
  } catch (const advshield::InputError&) {
    return 0;
  }
  // As a file: NaN is written as null, which reads back as absent.
  const json once = json::parse(advshield::report::MetricsToJson(m).dump());
  const json twice =
      json::parse(advshield::report::MetricsToJson(advshield::report::MetricsFromJson(once, "once.json")).dump());
  if (once != twice) __builtin_trap();
  (void)advshield::report::RenderReportMarkdown(m, "fuzz.json", advshield::report::FigureSet{}, nullptr);
  return 0;
}

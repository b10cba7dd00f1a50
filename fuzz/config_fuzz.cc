// libFuzzer target: the strict YAML run-config loader (docs/pipeline.md). An input is config
// text; ParseRunConfig must return or throw InputError (any other exception, a crash or a
// sanitizer report is a bug). A config it accepts must survive its effective YAML unchanged:
// load -> RunConfigYaml -> load -> RunConfigYaml gives the same text twice, so the `config.yaml`
// of a run directory always reloads to the run it describes. The seed corpus is configs/.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "advshield/core/error.h"
#include "advshield/pipeline/config.h"

using namespace advshield;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 8192) return 0;  // the committed configs are under 2 kB
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::string effective;
  try {
    effective = RunConfigYaml(ParseRunConfig(text, "/nonexistent", "fuzz.yaml"));
  } catch (const InputError&) {
    return 0;
  }
  std::string again;
  try {
    again = RunConfigYaml(ParseRunConfig(effective, "/nonexistent", "effective"));
  } catch (const InputError& e) {
    std::fprintf(stderr, "an accepted config's effective YAML is rejected: %s\n%s\n", e.what(), effective.c_str());
    std::abort();
  }
  if (again != effective) {
    std::fprintf(stderr, "the effective YAML changes on reload:\n%s\n---\n%s\n", effective.c_str(), again.c_str());
    std::abort();
  }
  return 0;
}

// libFuzzer target: the parsers of command-line values (core/parse.h): numbers, number
// lists, splitting and trimming. Each either returns or throws InputError; a parsed number is
// finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "advshield/core/error.h"
#include "advshield/core/parse.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    if (!std::isfinite(advshield::ParseFinite(text, "--x"))) __builtin_trap();
  } catch (const advshield::InputError&) {
  }
  try {
    for (const double x : advshield::ParseFiniteList(text, "--x")) {
      if (!std::isfinite(x)) __builtin_trap();
    }
  } catch (const advshield::InputError&) {
  }
  (void)advshield::Split(text, ',');
  (void)advshield::Trim(text);
  return 0;
}

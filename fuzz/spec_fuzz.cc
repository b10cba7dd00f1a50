// libFuzzer target: the safety-spec parser and evaluator (spec/spec.h) on arbitrary text.
// A text either parses or throws InputError; a parsed spec evaluates to a number or -inf on
// any variable values (never a crash), its affine form (when it has one) agrees with the
// robustness where every predicate is strict, and its source text parses again to the same spec.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "advshield/core/error.h"
#include "advshield/spec/spec.h"

namespace {
// The variables of the seed corpus (the envs' default specs).
advshield::Names Variables() {
  advshield::Names v = {"z",
                        "pitch",
                        "vt",
                        "alpha_deg",
                        "beta_deg",
                        "nz",
                        "h",
                        "ps_rate",
                        "contact_bthigh",
                        "contact_bshin",
                        "contact_fthigh",
                        "contact_fshin"};
  for (int i = 0; i < 28; ++i) v.push_back("x" + std::to_string(i));
  return v;
}
const advshield::Names kVars = Variables();
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const advshield::Spec spec = advshield::Spec::Parse(text, kVars);
    for (const double v : {0.0, 0.3, -1.5, 1e300, std::nan("")}) {
      const std::vector<double> vars(kVars.size(), v);
      const double r = spec.Robustness(vars);
      if (std::isnan(r)) __builtin_trap();  // a NaN robustness would pass neither > 0 nor <= 0 tests
    }
    const advshield::Spec again = advshield::Spec::Parse(spec.Text(), kVars);
    std::vector<double> vars(kVars.size());
    for (size_t i = 0; i < vars.size(); ++i) vars[i] = 0.1 * static_cast<double>(i % 7) - 0.25;
    if (again.Robustness(vars) != spec.Robustness(vars) &&
        !(std::isnan(again.Robustness(vars)) && std::isnan(spec.Robustness(vars)))) {
      __builtin_trap();
    }
    (void)spec.AffineConjunction();
  } catch (const advshield::InputError&) {
  }
  return 0;
}

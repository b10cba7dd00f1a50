// User-defined linear (or affine) systems from a YAML file (docs/linear-systems.md): the
// matrices, bounds, sets, cost and spec of a LinearEnv, without writing C++.
#pragma once

#include <memory>
#include <string>

#include "advshield/envs/env.h"

namespace advshield {

/// Builds the env described by the YAML text `text`; `where` names it in errors (a path).
/// Every error is an InputError naming `where`, the key and the fix. The env's spec records
/// `definition_hash`, the hash of `text`.
std::unique_ptr<Env> ParseLinearSystem(const std::string& text, const std::string& where);

}  // namespace advshield

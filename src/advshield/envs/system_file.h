// Users' own systems as files, passed where an env name goes (`--env my-system.yaml`):
// linear or affine systems (`kind: linear`, docs/linear-systems.md) and MuJoCo robots
// (`kind: mujoco`, docs/mujoco-robots.md).
#pragma once

#include <memory>
#include <string>

#include "advshield/envs/env.h"

namespace advshield {

/// True if `name` names a system file rather than a registered env (it ends in .yaml/.yml).
bool IsSystemFile(const std::string& name);

/// The env the system file at `path` describes, chosen by its `kind`. InputError naming the
/// path for an unreadable file or an unknown kind, and naming the key for any other fault.
std::unique_ptr<Env> LoadSystemFile(const std::string& path);

}  // namespace advshield

// Users' own MuJoCo robots (docs/mujoco-robots.md): an MJCF model plus a YAML file with the
// observation, reward, health rule, reset noise, attack filter and spec that make it a
// locomotion env like the builtin four, without writing C++.
#pragma once

#include <memory>
#include <string>

#include "advshield/envs/env.h"

namespace advshield {

/// Builds the robot described by the YAML text `text` (`kind: mujoco`); `where` names it in
/// errors and relative model paths are resolved against `dir`. Every error is an InputError
/// naming `where`, the key and the fix. The env's spec records `definition_hash`: the hash
/// of `text` and of the model file.
std::unique_ptr<Env> ParseMujocoRobot(const std::string& text, const std::string& where, const std::string& dir);

}  // namespace advshield

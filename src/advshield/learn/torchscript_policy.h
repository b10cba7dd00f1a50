// TorchScript modules as black-box policies (users bring controllers trained in PyTorch).
#pragma once

#include <memory>
#include <string>

#include "advshield/policy/policy.h"

namespace advshield {
class Env;
}

namespace advshield::learn {

/// Loads a TorchScript module (torch.jit.save) whose forward maps a float32 tensor
/// [batch, obs_dim] to [batch, action_dim]; the actions are passed to the env as they are
/// (the env clips them). Checks the output size with a zero observation; throws InputError
/// naming the file when it cannot be loaded or does not fit `env`.
std::unique_ptr<Policy> LoadTorchScriptPolicy(const std::string& path, const Env& env);

}  // namespace advshield::learn

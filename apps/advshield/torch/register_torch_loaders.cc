// Registers the ".pt" (TorchScript) policy loader; compiled into the executable only when
// libtorch is enabled, so the static registration is not dropped by the linker.
#include "advshield/learn/torchscript_policy.h"

namespace {

const bool kRegistered = [] {
  advshield::RegisterPolicyLoader(".pt", advshield::learn::LoadTorchScriptPolicy);
  return true;
}();

}  // namespace

// The environment contract (docs/architecture.md "Core contracts").
//
// An EnvSpec is the immutable description shared by every copy of an environment; an Env
// is one mutable simulator instance (one per worker thread). Vectors cross the interface
// as spans of doubles with the sizes given in the spec:
//   state     : StateDim()   the full simulator state in "state coordinates" (GetState/SetState)
//   obs       : ObsDim()     what the controller sees
//   action    : ActionDim()
//   variables : NumVars()    named quantities the safety spec refers to
//   attack    : AttackDim()  perturbable coordinates (tangent space for quaternions)
// Step() uses no randomness; Reset(seed) draws the initial state from its own seeded stream.
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "advshield/core/types.h"

namespace advshield {

/// Immutable description of an environment.
struct EnvSpec {
  std::string name;            ///< Registry name, e.g. "pendulum".
  std::string description;     ///< One line: what the system is.
  std::string notes;           ///< Provenance and deliberate differences from the sources.
  bool reconstructed = false;  ///< True when part of the model had to be reconstructed.

  Names state_names;   ///< One name per state coordinate.
  Names obs_names;     ///< One name per observation entry.
  Names action_names;  ///< One name per action entry.
  Box action_bounds;   ///< Actions outside are clipped by the env (env-specific rule).
  Box initial_set;     ///< Box over state coordinates that Reset(seed) samples from.
  int horizon = 0;     ///< Trajectory length T in steps (the paper's Table 1).
  double dt = 0.0;     ///< Simulated seconds per Step().

  Names variables;                           ///< Names the safety spec may use.
  std::string default_spec;                  ///< The paper's safety predicate.
  std::map<std::string, std::string> specs;  ///< Named alternative specs.

  Names attack_dims;     ///< Names of every perturbable coordinate.
  Names default_filter;  ///< Default attack dims (subset of attack_dims).

  std::map<std::string, std::string> options;  ///< Effective construction options.
  /// Hash of the file that defined the env (a user's system file); empty for registered envs.
  std::string definition_hash;

  int StateDim() const { return static_cast<int>(state_names.size()); }
  int ObsDim() const { return static_cast<int>(obs_names.size()); }
  int ActionDim() const { return static_cast<int>(action_names.size()); }
  int NumVars() const { return static_cast<int>(variables.size()); }
  int AttackDim() const { return static_cast<int>(attack_dims.size()); }

  /// The spec text for `name`: "default" (or empty) gives default_spec, otherwise an entry
  /// of `specs`; anything else is taken as spec text itself. Throws nothing.
  std::string SpecText(const std::string& name_or_text) const;
};

/// Result of one Step().
struct StepResult {
  double reward = 0.0;
  bool terminated = false;  ///< The env's own termination rule fired (informational).
  bool diverged = false;    ///< The simulation broke down (non-finite state, solver failure).
};

/// Exact snapshot of a simulator; Restore(Save()) replays bit-exactly. Reused buffers make
/// repeated Save() calls allocation-free.
struct SimState {
  std::vector<double> data;
};

/// One mutable simulator instance.
/// A builtin controller as data: action = clip(action_ref - gain (obs - obs_ref), action_bounds).
struct LinearFeedbackLaw {
  Mat gain;           ///< ActionDim x ObsDim.
  Vec obs_ref;        ///< ObsDim (the operating point).
  Vec action_ref;     ///< ActionDim, or empty for zero.
  Box action_bounds;  ///< The saturation (infinite bounds: none).
  std::string description;
};

class Env {
 public:
  explicit Env(std::shared_ptr<const EnvSpec> spec) : spec_(std::move(spec)) {}
  virtual ~Env() = default;
  Env(const Env&) = default;
  Env& operator=(const Env&) = delete;

  const EnvSpec& Spec() const { return *spec_; }
  std::shared_ptr<const EnvSpec> SharedSpec() const { return spec_; }

  /// Draws an initial state from the initial set with a stream seeded by `seed`.
  virtual void Reset(uint64_t seed) = 0;
  /// Sets the full state (size StateDim()); derived quantities are recomputed.
  virtual void SetState(std::span<const double> state) = 0;
  /// Writes the full state (size StateDim()).
  virtual void GetState(std::span<double> state) const = 0;
  /// Advances one step with `action` (size ActionDim()). A non-finite action (a policy's NaN
  /// or infinity) is never applied: the env is left as it was and the step reports diverged,
  /// so every loop counts it as a diverged, unsafe rollout.
  StepResult Step(std::span<const double> action) {
    for (const double a : action) {
      if (!std::isfinite(a)) return {.reward = 0.0, .terminated = true, .diverged = true};
    }
    return DoStep(action);
  }
  /// Writes the observation of the current state (size ObsDim()).
  virtual void Observe(std::span<double> obs) const = 0;
  /// Writes the spec variables of the current state (size NumVars()).
  virtual void Variables(std::span<double> vars) const = 0;
  /// Exact snapshot (including time and solver warm-start data).
  virtual void Save(SimState& out) const = 0;
  /// Restores a snapshot made by Save() on an env of the same spec.
  virtual void Restore(const SimState& in) = 0;
  /// Moves the attack coordinates `dims` (indices into attack_dims) by `delta`.
  virtual void Perturb(std::span<const int> dims, std::span<const double> delta) = 0;
  /// Writes every attack coordinate (size AttackDim()).
  virtual void GetAttackVector(std::span<double> out) const = 0;
  /// Sets every attack coordinate (size AttackDim()).
  virtual void SetAttackVector(std::span<const double> in) = 0;
  /// True iff the current state is finite and the simulator is healthy.
  virtual bool Healthy() const = 0;
  /// An independent copy with the same current state.
  virtual std::unique_ptr<Env> Clone() const = 0;

  /// Names of controllers the env provides itself (e.g. "lqr"); empty by default.
  virtual Names BuiltinPolicies() const { return {}; }
  /// The law of builtin controller `name`, or nullopt if the env has none of that name.
  /// policy/ turns it into a Policy (MakeBuiltinPolicy), so that envs need not know policies.
  virtual std::optional<LinearFeedbackLaw> BuiltinPolicy(const std::string& name) const;

 protected:
  /// Step() with a finite action.
  virtual StepResult DoStep(std::span<const double> action) = 0;

 private:
  std::shared_ptr<const EnvSpec> spec_;
};

/// Indices into spec.attack_dims of the given names; throws InputError naming an unknown
/// name (with the accepted ones) or a duplicate, or an empty list.
std::vector<int> ResolveAttackDims(const EnvSpec& spec, const Names& names);

}  // namespace advshield

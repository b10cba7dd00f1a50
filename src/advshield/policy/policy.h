// The controller contract: a black box from observation to action.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>

#include "advshield/core/rng.h"
#include "advshield/core/types.h"

namespace advshield {

class Env;

/// What a stateful controller remembers between the steps of one episode (the sampling MPC's
/// last plan). A controller derives its own type and finds it again with `Owner()`.
class ControllerMemory {
 public:
  explicit ControllerMemory(const void* owner) : owner_(owner) {}
  virtual ~ControllerMemory() = default;
  /// The controller that created it.
  const void* Owner() const { return owner_; }

 private:
  const void* owner_;
};

/// Per-episode mutable context handed to a policy: its random stream (for stochastic
/// baselines), counters a policy may update (the shield counts its interventions), the
/// plant being controlled, and a stateful controller's memory.
struct ActContext {
  Rng rng;
  int64_t interventions = 0;  ///< Steps on which a shield switched to its auxiliary policy.
  /// The env this episode runs on, set by every loop that steps an env: model-based
  /// controllers (the sampling MPC, docs/fallbacks.md) read its exact state from it;
  /// black-box policies ignore it. Null where no env is at hand.
  const Env* plant = nullptr;
  /// Index of the env step being decided within the episode (0 = its first), set with
  /// `plant`; -1 where unknown. Lets a stateful controller tell consecutive calls apart.
  int64_t step = -1;
  /// Steps the episode has left from the one being decided on (it included), set with `step`;
  /// -1 where unknown. A controller that checks its plans by looking ahead need not look past
  /// the episode's end.
  int64_t steps_left = -1;
  /// A shield's flight limit (ShieldPolicy's flight_steps) counts here: the first step of the
  /// current unbroken run of steps on which its detector fired, and the last such step.
  int64_t shield_run_start = -1, shield_run_last = -2;
  /// Created by a stateful controller on its first step of the episode; one per episode
  /// (a second stateful controller in the same episode replaces it).
  std::unique_ptr<ControllerMemory> memory;
};

/// A controller o -> a. Act() is const and thread-safe: one Policy object serves every
/// worker; all per-episode state lives in the ActContext.
class Policy {
 public:
  virtual ~Policy() = default;
  virtual int ObsDim() const = 0;
  virtual int ActionDim() const = 0;
  /// One line saying what the policy is (e.g. "lqr (DARE, saturated)").
  virtual std::string Describe() const = 0;
  /// Writes the action for `obs` (sizes ObsDim(), ActionDim()).
  virtual void Act(std::span<const double> obs, std::span<double> action, ActContext& ctx) const = 0;
  /// Actions for a batch: obs is ObsDim() x n (one column per observation), actions is
  /// resized to ActionDim() x n, and contexts[j] (n of them, not null, possibly all the same)
  /// is column j's episode context. The default loops over Act() with each column's context.
  virtual void ActBatch(const Mat& obs, Mat& actions, std::span<ActContext* const> contexts) const;
  /// True if rollouts, attacks and evaluations should step many episodes together and call
  /// ActBatch once per step for all of them (RunInLockstep), each column with its episode's
  /// context: for policies whose per-call overhead dominates (a Python callable, a shield
  /// around one). The results are those of one Act() per episode and step.
  virtual bool BatchesAcrossEpisodes() const { return false; }
};

/// Always outputs zeros.
std::unique_ptr<Policy> MakeZeroPolicy(int obs_dim, int action_dim);
/// Uniform in the action box, drawn from the context's random stream.
std::unique_ptr<Policy> MakeRandomPolicy(int obs_dim, const Box& action_bounds);
/// u = clip(action_ref - K (obs - obs_ref), bounds): a linear state-feedback gain K
/// (action x obs) around an operating point (action_ref empty: zero).
std::unique_ptr<Policy> MakeLinearFeedbackPolicy(Mat gain, Vec obs_ref, Box action_bounds, std::string description,
                                                 Vec action_ref = {});
/// The env's builtin controller `name` (Env::BuiltinPolicy) as a Policy, or nullptr.
std::unique_ptr<Policy> MakeBuiltinPolicy(const Env& env, const std::string& name);

/// pi'(o) = factor * pi(o): weakens (factor < 1) or strengthens a controller; the env still
/// clips the result to its action bounds.
std::unique_ptr<Policy> MakeScaledPolicy(std::unique_ptr<Policy> inner, double factor);

/// Loader of policy files by extension (".policy", ".pt"), registered by the modules that
/// provide them; returns the policy checked against `env`.
using PolicyLoader = std::function<std::unique_ptr<Policy>(const std::string& path, const Env& env)>;
void RegisterPolicyLoader(const std::string& extension, PolicyLoader loader);

/// Resolves a --policy argument: "zero", "random", a builtin of the env (e.g. "lqr"), or a
/// file with a registered extension; "F*P" (e.g. "0.5*lqr") scales P's actions by F.
/// Throws InputError listing what is accepted.
std::unique_ptr<Policy> ResolvePolicy(const std::string& arg, const Env& env);

}  // namespace advshield

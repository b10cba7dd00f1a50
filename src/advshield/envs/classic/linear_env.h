// Generic linear (or affine) system with box safety, covering the VRL classic-control
// benchmarks (docs/envs.md and docs/f16.md) and users' own systems (docs/linear-systems.md):
// x+ = x + dt (A x + B u + c) (continuous, Euler) or x+ = A x + B u + c (discrete),
// full-state observation, VRL's reward and clipping rules.
#pragma once

#include <memory>

#include "advshield/envs/env.h"

namespace advshield {

/// How out-of-bounds actions are clipped.
enum class ActionClip {
  kAllComponents,  ///< VRL quirk: replaced by the bound only if every component is beyond it.
  kEachComponent,  ///< Ordinary component-wise clipping.
};

/// Everything that defines one linear benchmark.
struct LinearSystem {
  Mat A;  ///< n x n.
  Mat B;  ///< n x m.
  bool continuous = true;
  double dt = 0.01;            ///< Euler step (s) when continuous; the period a discrete model stands for.
  Box safe_set;                ///< Open box: safe iff low < x < high component-wise (strict).
  Vec q_diag;                  ///< State cost weights (n).
  Vec r_diag;                  ///< Action cost weights (m).
  double bad_reward = -900.0;  ///< Reward of a step that leaves the safe set.
  ActionClip clip = ActionClip::kAllComponents;
  std::map<std::string, int> aliases;  ///< Extra variable names for state entries (e.g. theta -> 0).
  Vec offset;                          ///< The affine term c (n); empty for a linear system.
  Vec equilibrium_x;  ///< The builtin LQR regulates to this state (n) and the cost is measured from it; empty: the
                      ///< origin.
  Vec equilibrium_u;  ///< ... with this action (m) at it (both or neither are set).
};

/// A linear benchmark env; state = observation = x (deviation coordinates).
class LinearEnv final : public Env {
 public:
  LinearEnv(std::shared_ptr<const EnvSpec> spec, std::shared_ptr<const LinearSystem> system);

  void Reset(uint64_t seed) override;
  void SetState(std::span<const double> state) override;
  void GetState(std::span<double> state) const override;
  StepResult DoStep(std::span<const double> action) override;
  void Observe(std::span<double> obs) const override;
  void Variables(std::span<double> vars) const override;
  void Save(SimState& out) const override;
  void Restore(const SimState& in) override;
  void Perturb(std::span<const int> dims, std::span<const double> delta) override;
  void GetAttackVector(std::span<double> out) const override;
  void SetAttackVector(std::span<const double> in) override;
  bool Healthy() const override { return x_.allFinite(); }
  std::unique_ptr<Env> Clone() const override { return std::make_unique<LinearEnv>(*this); }
  /// "lqr", unless the system is affine (c != 0) without an equilibrium to regulate to.
  Names BuiltinPolicies() const override;
  std::optional<LinearFeedbackLaw> BuiltinPolicy(const std::string& name) const override;

  const LinearSystem& System() const { return *system_; }
  /// Discrete-time matrices of one step: (I + dt A, dt B) or (A, B).
  void DiscreteModel(Mat& Ad, Mat& Bd) const;
  /// The discrete-time affine term of one step (dt c or c; zeros for a linear system).
  Vec DiscreteOffset() const;

 private:
  std::shared_ptr<const LinearSystem> system_;
  Vec x_;
  Vec u_;     // clipped action (scratch)
  Vec next_;  // scratch
};

/// Builds the EnvSpec fields common to linear systems (names x0.., u0.. unless the spec
/// already has n state and m action names, variables, the default spec from the safe box,
/// attack dims = all states) for a system with n states and m actions.
void FillLinearSpec(EnvSpec& spec, const LinearSystem& system);

}  // namespace advshield

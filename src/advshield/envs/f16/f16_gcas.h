// The F-16 ground-collision-avoidance loop of AeroBench v1 (docs/envs.md and docs/f16.md
// §1.4-1.9): LQR low-level controller with three integrators, the v1 GCAS autopilot state
// machine, flight-limit checks, and the env "f16-gcas" with two simulators (forward Euler as
// in the authors' gym env; adaptive Dormand-Prince as in the benchmark's RunF16Sim).
//
// Env contract: state = the 16 states (f16_model.h StateIndex); observation = x_ctrl (8) =
// [alpha - alpha_eq, q, int_nz, beta, p, r, int_ps, int_ny_r]; action = the three surface
// deflections (deg) that replace the LQR's -K x_ctrl before the trim is added and the limits
// applied. Time, autopilot mode, the previous ps sample (ps-rate check), the last action and
// the solver's step size live only in Save()/Restore(), not in the state coordinates.
#pragma once

#include <array>
#include <memory>

#include "advshield/envs/env.h"
#include "advshield/envs/f16/f16_model.h"

namespace advshield::f16 {

/// GCAS autopilot modes (v1 names Waiting, Roll, Pull, Finished).
enum class GcasMode : int { kStart = 0, kRoll = 1, kPull = 2, kDone = 3 };

/// Which simulator advances one 0.01 s sample.
enum class SimKind { kEuler, kRk45 };
/// Where the low-level controller sits.
enum class LowLevel {
  kPolicy,  ///< The action (deg) replaces -K x_ctrl and is held over the sample.
  kLqr,     ///< The original LQR inside the ODE right-hand side; the action is ignored.
};
/// Per-step reward.
enum class RewardKind { kTrack, kCg, kSurvive };

/// Construction options of the env (see docs/f16.md).
struct GcasConfig {
  AeroModel aero = AeroModel::kMorelli;
  SimKind sim = SimKind::kEuler;
  LowLevel llc = LowLevel::kPolicy;
  RewardKind reward = RewardKind::kTrack;
  bool float32 = false;  ///< Emulate the authors' gym env float32 casts (Euler only).
  double dt = 0.01;      ///< Sample period (s).
  double rtol = 1e-3;    ///< RK45 relative tolerance.
  double atol = 1e-6;    ///< RK45 absolute tolerance.
};

/// Autopilot reference commands.
struct References {
  double nz = 0.0;        ///< Normal load factor command (g).
  double ps = 0.0;        ///< Stability-axis roll rate command (rad/s).
  double ny_r = 0.0;      ///< Side force + yaw rate command (always 0).
  double throttle = 0.0;  ///< Throttle deviation from trim.
};

/// pi as the autopilot sees it (the authors' copy uses float32 pi).
double AutopilotPi(bool float32);
/// Reference commands of mode `mode` at state x (16). `pi` from AutopilotPi().
References GcasReferences(GcasMode mode, const double* x, double pi);
/// The mode after one transition check at time t (s) and state x (16).
GcasMode GcasNextMode(GcasMode mode, double t, const double* x, double pi);

/// x_ctrl (8) of state x (16); with float32 the subtraction of the trim is done in float.
void ControllerObservation(const double* x, bool float32, double* x_ctrl);
/// The LQR's surface deviations (3, deg) = -K_lqr x_ctrl.
void LqrSurfaces(const double* x_ctrl, double* surfaces);
/// Stability roll rate of the controller: x_ctrl[4] cos(x_ctrl[0]) + x_ctrl[5] sin(x_ctrl[0])
/// (rad/s; AeroBench quirk: uses the alpha deviation).
double StabilityRollRate(const double* x_ctrl);

/// Everything the closed-loop right-hand side computes besides xd.
struct ClosedLoopOutputs {
  double nz = 0.0, ny = 0.0;  ///< Load factors (g).
  double ps = 0.0;            ///< Stability roll rate (rad/s).
  double ny_r = 0.0;          ///< Ny + r.
  References ref;             ///< Autopilot commands used.
  std::array<double, 4> u{};  ///< Applied control: throttle, elevator, aileron, rudder (deg), clipped.
};

/// Derivative xd (16) of the closed loop at x (16) in `mode`: plant + integrators
/// [Nz - Nz_ref, ps - ps_ref, Ny_r - Ny_r_ref]. `surfaces` (3, deg deviations) or nullptr
/// for the LQR at x.
ClosedLoopOutputs ClosedLoopDerivatives(const double* x, GcasMode mode, const double* surfaces, const GcasConfig& cfg,
                                        double* xd);

/// True iff the flight limits of §1.6 hold (inclusive bounds: a value equal to a limit passes).
bool FlightLimitsHold(const double* x, double nz, double ps_rate_deg);

/// Nominal initial state of check_gcas.py (16).
std::array<double, kStates> NominalInitialState();

/// The f16-gcas env.
class F16GcasEnv final : public Env {
 public:
  F16GcasEnv(std::shared_ptr<const EnvSpec> spec, GcasConfig config);
  F16GcasEnv(const F16GcasEnv& other);
  ~F16GcasEnv() override;

  void Reset(uint64_t seed) override;
  /// Starts a new episode at `state` (16): t = 0, mode START, no ps history.
  void SetState(std::span<const double> state) override;
  void GetState(std::span<double> state) const override;
  StepResult DoStep(std::span<const double> action) override;
  void Observe(std::span<double> obs) const override;
  void Variables(std::span<double> vars) const override;
  void Save(SimState& out) const override;
  void Restore(const SimState& in) override;
  /// Moves state coordinates; time and mode are kept, the ps history and the solver restart.
  void Perturb(std::span<const int> dims, std::span<const double> delta) override;
  void GetAttackVector(std::span<double> out) const override;
  void SetAttackVector(std::span<const double> in) override;
  bool Healthy() const override;
  std::unique_ptr<Env> Clone() const override { return std::make_unique<F16GcasEnv>(*this); }
  Names BuiltinPolicies() const override { return {"lqr"}; }
  std::optional<LinearFeedbackLaw> BuiltinPolicy(const std::string& name) const override;

  const GcasConfig& Config() const { return config_; }
  /// Simulated time (s), accumulated as t += dt per step.
  double Time() const { return t_; }
  GcasMode Mode() const { return mode_; }
  /// Right-hand-side evaluations since construction (for benchmarks).
  int64_t Evaluations() const { return evals_; }

 private:
  struct Solver;  // Boost.Odeint dense-output stepper (RK45 with llc=lqr).
  void OnStateEdited();
  void Restart();
  bool AdvanceEuler(const double* xd);
  bool AdvanceRk45Hold(const double* surfaces, const double* xd0);
  bool AdvanceRk45Dense();
  double CurrentNz(double* ny) const;

  GcasConfig config_;
  double pi_;
  std::array<double, kStates> x_{};
  double t_ = 0.0;
  GcasMode mode_ = GcasMode::kStart;
  double prev_ps_ = 0.0, prev_t_ = 0.0;
  bool has_prev_ = false;
  std::array<double, 3> last_action_{};
  bool has_action_ = false;
  bool healthy_ = true;
  double reward_sum_ = 0.0;
  double dt_carry_ = 0.0;  // RK45 step size carried between samples (hold mode)
  double restart_t_ = 0.0;
  std::array<double, kStates> restart_x_{};
  int64_t samples_since_restart_ = 0;
  mutable int64_t evals_ = 0;
  std::unique_ptr<Solver> solver_;
};

}  // namespace advshield::f16

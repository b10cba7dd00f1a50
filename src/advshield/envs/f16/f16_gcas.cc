#include "advshield/envs/f16/f16_gcas.h"

#include <fmt/format.h>

#include <algorithm>
#include <boost/numeric/odeint/stepper/controlled_runge_kutta.hpp>
#include <boost/numeric/odeint/stepper/dense_output_runge_kutta.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_dopri5.hpp>
#include <cmath>
#include <limits>

#include "advshield/core/error.h"
#include "advshield/core/rng.h"
#include "advshield/envs/f16/f16_tables.h"
#include "advshield/envs/registry.h"

namespace advshield::f16 {

namespace odeint = boost::numeric::odeint;

namespace {

constexpr double kPiD = 3.141592653589793;
constexpr double kDeg = kPiD / 180.0;      // numpy deg2rad factor
constexpr double kRad2Deg = 180.0 / kPiD;  // numpy rad2deg factor
constexpr double kCtrlLow[4] = {0.0, -25.0, -21.5, -30.0};
constexpr double kCtrlHigh[4] = {1.0, 25.0, 21.5, 30.0};

inline double F32(double v) { return static_cast<double>(static_cast<float>(v)); }

bool AllFinite(const double* x, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(x[i])) return false;
  }
  return true;
}

}  // namespace

double AutopilotPi(bool float32) { return float32 ? F32(kPiD) : kPiD; }

References GcasReferences(GcasMode mode, const double* x, double pi) {
  const double phi = x[kPhi], p = x[kP], theta = x[kTheta], alpha = x[kAlpha];
  References r;
  constexpr double nz_des = 5.0;  // min(5, NzMax = 6)
  switch (mode) {
    case GcasMode::kStart:
      break;
    case GcasMode::kRoll: {
      const double level = std::nearbyint(phi / pi);  // Python 3 round(): half to even
      r.ps = -(phi - pi * level) * 4.0 - p * (4.0 * 0.3);
      break;
    }
    case GcasMode::kPull:
      r.nz = nz_des;
      break;
    case GcasMode::kDone: {
      const double level = std::nearbyint(phi / pi);
      r.ps = -(phi - pi * level) * 1.0 - p * 0.3;
      const double nose = std::nearbyint((theta - alpha) / pi);
      r.nz = -(theta - alpha - pi * nose) * 2.0 - p * 0.3;  // v1 quirk: roll rate p, gain 0.3
      break;
    }
  }
  r.throttle = -0.25 * (x[kVt] - kXequil[kVt]);
  return r;
}

GcasMode GcasNextMode(GcasMode mode, double t, const double* x, double pi) {
  const double phi = x[kPhi], p = x[kP], theta = x[kTheta], alpha = x[kAlpha];
  const double eps_phi = 5.0 * kDeg, eps_p = 1.0 * kDeg;
  switch (mode) {
    case GcasMode::kStart:
      return t >= 2.0 ? GcasMode::kRoll : mode;
    case GcasMode::kRoll: {
      const double level = std::nearbyint(phi / pi);
      return (std::abs(phi - pi * level) < eps_phi && std::abs(p) < eps_p) ? GcasMode::kPull : mode;
    }
    case GcasMode::kPull: {
      const double nose = std::nearbyint((theta - alpha) / (2.0 * pi));
      return (theta - alpha) - 2.0 * pi * nose > 0.0 ? GcasMode::kDone : mode;
    }
    case GcasMode::kDone:
      return mode;
  }
  return mode;
}

void ControllerObservation(const double* x, bool float32, double* xc) {
  static constexpr int kIdx[8] = {kAlpha, kQ, kIntNz, kBeta, kP, kR, kIntPs, kIntNyR};
  for (int j = 0; j < 8; ++j) {
    const int i = kIdx[j];
    const double eq = i < kPlantStates ? kXequil[i] : 0.0;
    xc[j] = float32 ? static_cast<double>(static_cast<float>(x[i]) - static_cast<float>(eq)) : x[i] - eq;
  }
}

void LqrSurfaces(const double* xc, double* surf) {
  for (int i = 0; i < 3; ++i) {
    double s = 0.0;
    for (int j = 0; j < 8; ++j) s += kKlqr[i][j] * xc[j];
    surf[i] = -s;
  }
}

double StabilityRollRate(const double* xc) { return xc[4] * std::cos(xc[0]) + xc[5] * std::sin(xc[0]); }

ClosedLoopOutputs ClosedLoopDerivatives(const double* x, GcasMode mode, const double* surfaces, const GcasConfig& cfg,
                                        double* xd) {
  ClosedLoopOutputs out;
  out.ref = GcasReferences(mode, x, AutopilotPi(cfg.float32));
  double xc[8];
  ControllerObservation(x, cfg.float32, xc);
  double surf[3];
  if (surfaces) {
    surf[0] = surfaces[0], surf[1] = surfaces[1], surf[2] = surfaces[2];
  } else {
    LqrSurfaces(xc, surf);
  }
  out.u = {out.ref.throttle, surf[0], surf[1], surf[2]};
  for (int i = 0; i < 4; ++i) {
    const double eq = cfg.float32 ? F32(kUequil[i]) : kUequil[i];
    out.u[i] = std::clamp(out.u[i] + eq, kCtrlLow[i], kCtrlHigh[i]);
  }
  const PlantOutputs po = PlantDerivatives(x, out.u.data(), cfg.aero, xd);
  if (cfg.float32) {
    for (int i = 0; i < kPlantStates; ++i) xd[i] = F32(xd[i]);  // the gym env's float32 xd array
  }
  out.nz = po.nz;
  out.ny = po.ny;
  out.ps = StabilityRollRate(xc);
  out.ny_r = po.ny + xc[5];
  xd[kIntNz] = out.nz - out.ref.nz;
  xd[kIntPs] = out.ps - out.ref.ps;
  xd[kIntNyR] = out.ny_r - out.ref.ny_r;
  return out;
}

bool FlightLimitsHold(const double* x, double nz, double ps_rate_deg) {
  const double alpha_deg = x[kAlpha] * kRad2Deg, beta_deg = x[kBeta] * kRad2Deg;
  return x[kVt] >= 300.0 && x[kVt] <= 2500.0 && alpha_deg >= -10.0 && alpha_deg <= 45.0 && beta_deg >= -30.0 &&
         beta_deg <= 30.0 && nz >= -2.0 && nz <= 9.0 && x[kH] >= 0.0 && x[kH] <= 45000.0 && ps_rate_deg >= -500.0 &&
         ps_rate_deg <= 500.0;
}

std::array<double, kStates> NominalInitialState() {
  std::array<double, kStates> x{};
  x[kVt] = 540.0;
  x[kAlpha] = 2.1215 * kDeg;
  x[kPhi] = (kPiD / 2.0) * 0.5;
  x[kTheta] = (-kPiD / 2.0) * 0.8;
  x[kPsi] = -kPiD / 4.0;
  x[kH] = 3600.0;
  x[kPow] = 9.0;
  return x;
}

// ---------------------------------------------------------------------------------------
// RK45: Boost.Odeint's Dormand-Prince stepper with an error norm and step-size rule as in
// scipy's RK45 (RMS norm of err / (atol + rtol |y|); factors 0.9 err^-1/5 within [0.2, 10],
// no growth right after a rejection).

namespace {

using State = std::array<double, kStates>;

struct RmsErrorChecker {
  double atol = 1e-6, rtol = 1e-3;
  template <class Algebra, class St, class Deriv, class Err, class Time>
  double error(Algebra&, const St& x_old, const Deriv&, Err& x_err, Time) const {
    double sum = 0.0;
    for (int i = 0; i < kStates; ++i) {
      const double e = x_err[i] / (atol + rtol * std::abs(x_old[i]));
      sum += e * e;
    }
    const double norm = std::sqrt(sum / kStates);
    return std::isfinite(norm) ? norm : std::numeric_limits<double>::infinity();
  }
};

struct ScipyStepAdjuster {
  bool rejected = false;
  double decrease_step(double dt, double error, int) {
    rejected = true;
    const double f = std::isfinite(error) ? std::max(0.2, 0.9 * std::pow(error, -0.2)) : 0.2;
    return dt * f;
  }
  double increase_step(double dt, double error, int) {
    double f = error == 0.0 ? 10.0 : std::min(10.0, 0.9 * std::pow(error, -0.2));
    if (rejected) f = std::min(1.0, f);
    rejected = false;
    return dt * f;
  }
  bool check_step_size_limit(double) { return true; }
  double get_max_dt() { return 0.0; }
};

using Dopri = odeint::runge_kutta_dopri5<State>;
using Controlled = odeint::controlled_runge_kutta<Dopri, RmsErrorChecker, ScipyStepAdjuster>;
using Dense = odeint::dense_output_runge_kutta<Controlled>;

// The closed-loop ODE with a fixed mode and (optionally) held surfaces.
struct System {
  const GcasConfig* cfg;
  GcasMode mode;
  const double* surfaces;  // nullptr: LQR inside the RHS
  int64_t* evals;
  void operator()(const State& x, State& dxdt, double /*t*/) const {
    ++*evals;
    ClosedLoopDerivatives(x.data(), mode, surfaces, *cfg, dxdt.data());
  }
};

double Rms(const double* v, const double* scale) {
  double s = 0.0;
  for (int i = 0; i < kStates; ++i) s += (v[i] / scale[i]) * (v[i] / scale[i]);
  return std::sqrt(s / kStates);
}

// Initial step as scipy's select_initial_step (Hairer, Norsett & Wanner II.4) for order 4.
double InitialStep(const System& sys, double t0, const State& y0, const State& f0, const GcasConfig& cfg) {
  State scale, tmp, y1, f1;
  for (int i = 0; i < kStates; ++i) scale[i] = cfg.atol + std::abs(y0[i]) * cfg.rtol;
  const double d0 = Rms(y0.data(), scale.data());
  const double d1 = Rms(f0.data(), scale.data());
  const double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
  for (int i = 0; i < kStates; ++i) y1[i] = y0[i] + h0 * f0[i];
  sys(y1, f1, t0 + h0);
  for (int i = 0; i < kStates; ++i) tmp[i] = f1[i] - f0[i];
  const double d2 = Rms(tmp.data(), scale.data()) / h0;
  const double h1 = (d1 <= 1e-15 && d2 <= 1e-15) ? std::max(1e-6, h0 * 1e-3) : std::pow(0.01 / std::max(d1, d2), 0.2);
  return std::min(100.0 * h0, h1);
}

Controlled MakeControlled(const GcasConfig& cfg) {
  return Controlled(RmsErrorChecker{cfg.atol, cfg.rtol}, ScipyStepAdjuster{}, Dopri());
}

constexpr int kMaxStepsPerSample = 100000;

}  // namespace

struct F16GcasEnv::Solver {
  explicit Solver(const GcasConfig& cfg) : dense(MakeControlled(cfg)) {}
  Dense dense;
};

F16GcasEnv::F16GcasEnv(std::shared_ptr<const EnvSpec> spec, GcasConfig config)
    : Env(std::move(spec)), config_(config), pi_(AutopilotPi(config.float32)) {
  if (config_.sim == SimKind::kRk45 && config_.llc == LowLevel::kLqr) solver_ = std::make_unique<Solver>(config_);
  const auto x0 = NominalInitialState();
  SetState(x0);
}

F16GcasEnv::F16GcasEnv(const F16GcasEnv& o)
    : Env(o),
      config_(o.config_),
      pi_(o.pi_),
      x_(o.x_),
      t_(o.t_),
      mode_(o.mode_),
      prev_ps_(o.prev_ps_),
      prev_t_(o.prev_t_),
      has_prev_(o.has_prev_),
      last_action_(o.last_action_),
      has_action_(o.has_action_),
      healthy_(o.healthy_),
      reward_sum_(o.reward_sum_),
      dt_carry_(o.dt_carry_),
      restart_t_(o.restart_t_),
      restart_x_(o.restart_x_),
      samples_since_restart_(o.samples_since_restart_),
      evals_(0),
      solver_(o.solver_ ? std::make_unique<Solver>(*o.solver_) : nullptr) {}

F16GcasEnv::~F16GcasEnv() = default;

void F16GcasEnv::Reset(uint64_t seed) {
  Rng rng(seed);
  const Box& init = Spec().initial_set;
  std::array<double, kStates> x;
  for (int i = 0; i < kStates; ++i)
    x[i] = init.low[i] == init.high[i] ? init.low[i] : rng.Uniform(init.low[i], init.high[i]);
  SetState(x);
}

void F16GcasEnv::SetState(std::span<const double> state) {
  ADVSHIELD_CHECK(state.size() == static_cast<size_t>(kStates));
  for (int i = 0; i < kStates; ++i) x_[i] = config_.float32 ? F32(state[i]) : state[i];
  t_ = 0.0;
  mode_ = GcasMode::kStart;
  has_action_ = false;
  last_action_ = {};
  reward_sum_ = 0.0;
  dt_carry_ = 0.0;
  OnStateEdited();
}

void F16GcasEnv::OnStateEdited() {
  has_prev_ = false;
  healthy_ = AllFinite(x_.data(), kStates);
  Restart();
}

void F16GcasEnv::Restart() {
  restart_t_ = t_;
  restart_x_ = x_;
  samples_since_restart_ = 0;
  if (!solver_ || !healthy_) return;
  const System sys{&config_, mode_, nullptr, &evals_};
  State f0;
  sys(x_, f0, t_);
  const double h0 = InitialStep(sys, t_, x_, f0, config_);
  solver_->dense.initialize(x_, t_, h0);
}

void F16GcasEnv::GetState(std::span<double> state) const {
  ADVSHIELD_CHECK(state.size() == static_cast<size_t>(kStates));
  for (int i = 0; i < kStates; ++i) state[i] = x_[i];
}

bool F16GcasEnv::AdvanceEuler(const double* xd) {
  for (int i = 0; i < kStates; ++i) {
    const double v = x_[i] + config_.dt * xd[i];
    x_[i] = config_.float32 ? F32(v) : v;
  }
  return AllFinite(x_.data(), kStates);
}

bool F16GcasEnv::AdvanceRk45Hold(const double* surfaces, const double* xd0) {
  const System sys{&config_, mode_, surfaces, &evals_};
  Controlled stepper = MakeControlled(config_);
  State x = x_, dxdt;
  for (int i = 0; i < kStates; ++i) dxdt[i] = xd0[i];  // f(t, x) with this sample's action
  double h = dt_carry_ > 0.0 ? dt_carry_ : InitialStep(sys, t_, x, dxdt, config_);
  const double t_end = t_ + config_.dt;
  double t = t_;
  for (int k = 0; k < kMaxStepsPerSample && t < t_end; ++k) {
    const bool last = h >= t_end - t;
    double hh = last ? t_end - t : h;
    const double t_before = t;
    const auto res = stepper.try_step(sys, x, dxdt, t, hh);
    if (!std::isfinite(hh) || hh <= 0.0 || !AllFinite(x.data(), kStates)) return false;
    if (res == odeint::success) {
      if (last) {
        t = t_end;
        h = std::max(h, hh);  // a step cut at the sample boundary does not shrink the carried size
      } else {
        h = hh;
      }
    } else {
      h = hh;
      if (h < 1e-12 * std::max(1.0, std::abs(t_before))) return false;
    }
  }
  if (t < t_end) return false;
  dt_carry_ = h;
  x_ = x;
  return true;
}

bool F16GcasEnv::AdvanceRk45Dense() {
  const System sys{&config_, mode_, nullptr, &evals_};
  const double t_next = t_ + config_.dt;
  Dense& d = solver_->dense;
  for (int k = 0; !(d.current_time() > t_next); ++k) {
    if (k >= kMaxStepsPerSample) return false;
    d.do_step(sys);
    if (!std::isfinite(d.current_time()) || !AllFinite(d.current_state().data(), kStates)) return false;
  }
  State x;
  d.calc_state(t_next, x);
  x_ = x;
  ++samples_since_restart_;
  return AllFinite(x_.data(), kStates);
}

StepResult F16GcasEnv::DoStep(std::span<const double> action) {
  ADVSHIELD_CHECK(action.size() == 3u);
  StepResult r;
  if (!healthy_) {
    r.diverged = true;
    return r;
  }
  const bool use_action = config_.llc == LowLevel::kPolicy;
  double act[3] = {action[0], action[1], action[2]};
  const double* surf = use_action ? act : nullptr;

  // Outputs at the start of the step (reward and limit checks, as the authors' env does).
  // xd0 is also the Euler step and the first RK stage of a held action.
  double xd0[kStates];
  ++evals_;
  const ClosedLoopOutputs o0 = ClosedLoopDerivatives(x_.data(), mode_, surf, config_, xd0);
  const double ps_rate0 = has_prev_ ? (o0.ps - prev_ps_) / (t_ - prev_t_) * kRad2Deg : 0.0;
  const std::array<double, kStates> x_old = x_;

  bool ok = false;
  try {
    if (config_.sim == SimKind::kEuler) {
      ok = AdvanceEuler(xd0);
    } else if (use_action) {
      ok = AdvanceRk45Hold(surf, xd0);
    } else {
      ok = AdvanceRk45Dense();
    }
  } catch (const std::exception&) {  // odeint::step_adjustment_error and friends
    ok = false;
  }
  prev_ps_ = o0.ps;
  prev_t_ = t_;
  has_prev_ = true;
  t_ += config_.dt;
  if (use_action) {
    last_action_ = {act[0], act[1], act[2]};
    has_action_ = true;
  }
  if (!ok) {
    healthy_ = false;
    r.diverged = true;
    r.terminated = true;
    r.reward = config_.reward == RewardKind::kCg ? -1.0 - reward_sum_ : -10.0;
    return r;
  }
  const GcasMode next = GcasNextMode(mode_, t_, x_.data(), pi_);
  if (next != mode_) {
    mode_ = next;
    if (solver_) Restart();
  }

  const bool limits_ok = FlightLimitsHold(x_old.data(), o0.nz, ps_rate0);
  r.terminated = !limits_ok;
  if (config_.reward == RewardKind::kSurvive) {
    r.reward = limits_ok ? 1.0 : -10.0;
  } else if (config_.reward == RewardKind::kTrack) {
    if (!limits_ok) {
      r.reward = -10.0;
    } else {
      const double e = std::abs(xd0[kIntNz]) / 1.0 + std::abs(xd0[kIntPs]) / 0.5 + std::abs(xd0[kIntNyR]) / 0.5;
      double effort = 0.0;
      for (int i = 0; i < 3; ++i) {
        const double a = (o0.u[i + 1] - kUequil[i + 1]) / kCtrlHigh[i + 1];
        effort += a * a;
      }
      r.reward = 1.0 - 0.5 * std::min(2.0, e) - 0.01 * effort;
    }
  } else {
    if (!limits_ok) {
      r.reward = -1.0 - reward_sum_;
    } else {
      static constexpr int kIdx[5] = {kVt, kAlpha, kBeta, kH, kIntNz};
      static constexpr double kCenter[5] = {1400.0, 17.5, 0.0, 22500.0, 3.5};
      static constexpr double kRange[5] = {2200.0, 55.0, 60.0, 45000.0, 11.0};
      double s = 0.0;
      for (int j = 0; j < 5; ++j) s += std::abs(x_[kIdx[j]] - kCenter[j]) / kRange[j];
      r.reward = -1e-5 * s;
      reward_sum_ += r.reward;
    }
  }
  return r;
}

void F16GcasEnv::Observe(std::span<double> obs) const {
  ADVSHIELD_CHECK(obs.size() == 8u);
  ControllerObservation(x_.data(), config_.float32, obs.data());
}

double F16GcasEnv::CurrentNz(double* ny) const {
  double xd[kStates];
  ++evals_;
  const bool held = config_.llc == LowLevel::kPolicy && has_action_;
  const ClosedLoopOutputs o =
      ClosedLoopDerivatives(x_.data(), mode_, held ? last_action_.data() : nullptr, config_, xd);
  *ny = o.ny;
  return o.nz;
}

void F16GcasEnv::Variables(std::span<double> vars) const {
  ADVSHIELD_CHECK(static_cast<int>(vars.size()) == Spec().NumVars());
  for (int i = 0; i < kStates; ++i) vars[i] = x_[i];
  double xc[8];
  ControllerObservation(x_.data(), config_.float32, xc);
  const double ps = StabilityRollRate(xc);
  double ny = 0.0;
  const double nz = CurrentNz(&ny);
  int k = kStates;
  vars[k++] = nz;
  vars[k++] = ny;
  vars[k++] = static_cast<double>(static_cast<int>(mode_));
  vars[k++] = t_;
  vars[k++] = ps;
  vars[k++] = has_prev_ ? (ps - prev_ps_) / (t_ - prev_t_) * kRad2Deg : 0.0;
  vars[k++] = x_[kAlpha] * kRad2Deg;
  vars[k++] = x_[kBeta] * kRad2Deg;
}

namespace {
// x (16), t, mode, prev_ps, prev_t, has_prev, last_action (3), has_action, healthy,
// reward_sum, dt_carry, restart_t, restart_x (16), samples_since_restart.
constexpr size_t kSaveSize = kStates + 13 + kStates + 1;
}  // namespace

void F16GcasEnv::Save(SimState& out) const {
  out.data.resize(kSaveSize);
  double* d = out.data.data();
  for (int i = 0; i < kStates; ++i) *d++ = x_[i];
  *d++ = t_;
  *d++ = static_cast<double>(static_cast<int>(mode_));
  *d++ = prev_ps_;
  *d++ = prev_t_;
  *d++ = has_prev_ ? 1.0 : 0.0;
  for (int i = 0; i < 3; ++i) *d++ = last_action_[i];
  *d++ = has_action_ ? 1.0 : 0.0;
  *d++ = healthy_ ? 1.0 : 0.0;
  *d++ = reward_sum_;
  *d++ = dt_carry_;
  *d++ = restart_t_;
  for (int i = 0; i < kStates; ++i) *d++ = restart_x_[i];
  *d++ = static_cast<double>(samples_since_restart_);
  ADVSHIELD_CHECK(d == out.data.data() + kSaveSize);
}

void F16GcasEnv::Restore(const SimState& in) {
  ADVSHIELD_CHECK(in.data.size() == kSaveSize, "(snapshot of another env)");
  const double* d = in.data.data();
  for (int i = 0; i < kStates; ++i) x_[i] = *d++;
  t_ = *d++;
  mode_ = static_cast<GcasMode>(static_cast<int>(*d++));
  prev_ps_ = *d++;
  prev_t_ = *d++;
  has_prev_ = *d++ != 0.0;
  for (int i = 0; i < 3; ++i) last_action_[i] = *d++;
  has_action_ = *d++ != 0.0;
  healthy_ = *d++ != 0.0;
  reward_sum_ = *d++;
  dt_carry_ = *d++;
  const double restart_t = *d++;
  std::array<double, kStates> restart_x;
  for (int i = 0; i < kStates; ++i) restart_x[i] = *d++;
  const auto samples = static_cast<int64_t>(*d++);
  ADVSHIELD_CHECK(d == in.data.data() + kSaveSize);
  if (!solver_) {
    restart_t_ = restart_t;
    restart_x_ = restart_x;
    samples_since_restart_ = samples;
    return;
  }
  // The dense-output solver is rebuilt by replaying the samples since its last restart
  // (deterministic, so the rebuilt stepper and the sampled state are bit-identical).
  const std::array<double, kStates> x_saved = x_;
  const double t_saved = t_;
  x_ = restart_x;
  t_ = restart_t;
  const bool healthy_saved = healthy_;
  healthy_ = true;
  Restart();
  for (int64_t k = 0; k < samples; ++k) {
    bool ok = false;
    try {
      ok = AdvanceRk45Dense();
    } catch (const std::exception&) {
      ok = false;
    }
    t_ += config_.dt;
    if (!ok) break;
  }
  x_ = x_saved;
  t_ = t_saved;
  healthy_ = healthy_saved;
}

void F16GcasEnv::Perturb(std::span<const int> dims, std::span<const double> delta) {
  ADVSHIELD_CHECK(dims.size() == delta.size());
  for (size_t k = 0; k < dims.size(); ++k) {
    ADVSHIELD_CHECK(dims[k] >= 0 && dims[k] < kStates);
    x_[dims[k]] += delta[k];
  }
  OnStateEdited();
}

void F16GcasEnv::GetAttackVector(std::span<double> out) const { GetState(out); }

void F16GcasEnv::SetAttackVector(std::span<const double> in) {
  ADVSHIELD_CHECK(in.size() == static_cast<size_t>(kStates));
  for (int i = 0; i < kStates; ++i) x_[i] = in[i];
  OnStateEdited();
}

bool F16GcasEnv::Healthy() const { return healthy_ && AllFinite(x_.data(), kStates); }

std::optional<LinearFeedbackLaw> F16GcasEnv::BuiltinPolicy(const std::string& name) const {
  if (name != "lqr") return std::nullopt;
  Mat K(3, 8);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 8; ++j) K(i, j) = kKlqr[i][j];
  }
  const double inf = std::numeric_limits<double>::infinity();
  return LinearFeedbackLaw{K, Vec::Zero(8), Vec(), Box{Vec::Constant(3, -inf), Vec::Constant(3, inf)},
                           "lqr (AeroBench v1 low-level controller: surfaces = -K_lqr x_ctrl, deg; the env adds the "
                           "trim and applies the surface limits)"};
}

}  // namespace advshield::f16

// Registration of "f16-gcas": spec (names, sets, default spec) and option parsing.
#include <cmath>

#include "advshield/core/error.h"
#include "advshield/envs/f16/f16_gcas.h"
#include "advshield/envs/registry.h"

namespace advshield {

namespace {

using namespace advshield::f16;

const std::map<std::string, std::string> kF16Options = {
    {"sim",
     "euler (default: forward Euler, dt = 0.01 s, the authors' gym env) | rk45 (adaptive Dormand-Prince, "
     "rtol 1e-3, atol 1e-6, the benchmark's RunF16Sim)"},
    {"llc",
     "policy (default: the action replaces -K x_ctrl, held over each 0.01 s sample) | lqr (the original LQR "
     "inside the ODE right-hand side, action ignored; with sim=rk45 this is RunF16Sim's scheme: dense "
     "output, restart on mode change)"},
    {"aero", "morelli (default: Morelli polynomials + damping table, as the benchmark) | stevens (look-up tables)"},
    {"init", "table-a2 (default: the paper's Table A.2 box) | box2 (nominal +-2%, falsification box) | nominal"},
    {"float32", "off (default) | on (round the state to float32 after each Euler step, as the authors' gym env)"},
    {"reward",
     "track (default: autopilot-command tracking reward, -10 outside the flight limits) | cg (the authors' "
     "gym env reward) | survive (1 per step inside the flight limits, -10 outside)"},
};

// Flight limits of AeroBench FlightLimitsPFA; a value equal to a limit passes (fail iff < min or > max).
const char* kFlightLimitsSpec =
    "vt >= 300 && vt <= 2500 && alpha_deg >= -10 && alpha_deg <= 45 && beta_deg >= -30 && beta_deg <= 30 && "
    "nz >= -2 && nz <= 9 && h >= 0 && h <= 45000 && ps_rate >= -500 && ps_rate <= 500";

// The paper's Table A.2 safety constraints (variables without a bound there are unconstrained).
const char* kTableA2Spec =
    "vt >= 300 && vt <= 2500 && alpha >= -0.1745 && alpha <= 0.7854 && beta >= -0.5236 && beta <= 0.5236 && "
    "h >= 0 && h <= 45000 && int_nz >= -3 && int_nz <= 15 && int_ps >= -2500 && int_ps <= 2500";

Box InitialSet(const std::string& which) {
  const auto c = NominalInitialState();
  Box box{Vec::Zero(kStates), Vec::Zero(kStates)};
  if (which == "nominal") {
    for (int i = 0; i < kStates; ++i) box.low[i] = box.high[i] = c[i];
  } else if (which == "box2") {
    for (int i = 0; i < kStates; ++i) {
      box.low[i] = c[i] - 0.02 * std::abs(c[i]);
      box.high[i] = c[i] + 0.02 * std::abs(c[i]);
    }
  } else {
    // Table A.2 of the paper. Its alpha interval reads [0.00337, 0.00374], a misprint for
    // [0.0337, 0.0374] (the gym env's box is nominal/1.1 .. nominal*1.01 = [0.033661, 0.037397]).
    const double lo[kStates] = {491, 0.0337, 0, 0.714, -1.269, -0.793, 0, 0, 0, 0, 0, 3272, 8.18, 0, 0, 0};
    const double hi[kStates] = {545, 0.0374, 0, 0.793, -1.142, -0.714, 0, 0, 0, 0, 0, 3636, 9.09, 0, 0, 0};
    for (int i = 0; i < kStates; ++i) box.low[i] = lo[i], box.high[i] = hi[i];
  }
  return box;
}

std::unique_ptr<Env> MakeF16Gcas(const EnvOptions& options) {
  auto spec = std::make_shared<EnvSpec>();
  spec->name = "f16-gcas";
  OptionReader reader(spec->name, options);
  GcasConfig cfg;
  const std::string sim = reader.Choice("sim", "euler", {"euler", "rk45"});
  const std::string llc = reader.Choice("llc", "policy", {"policy", "lqr"});
  const std::string aero = reader.Choice("aero", "morelli", {"morelli", "stevens"});
  const std::string init = reader.Choice("init", "table-a2", {"table-a2", "box2", "nominal"});
  const std::string f32 = reader.Choice("float32", "off", {"off", "on"});
  const std::string reward = reader.Choice("reward", "track", {"track", "cg", "survive"});
  reader.Finish();
  cfg.sim = sim == "rk45" ? SimKind::kRk45 : SimKind::kEuler;
  cfg.llc = llc == "lqr" ? LowLevel::kLqr : LowLevel::kPolicy;
  cfg.aero = aero == "stevens" ? AeroModel::kStevens : AeroModel::kMorelli;
  cfg.float32 = f32 == "on";
  cfg.reward = reward == "cg" ? RewardKind::kCg : reward == "survive" ? RewardKind::kSurvive : RewardKind::kTrack;
  if (cfg.float32 && cfg.sim != SimKind::kEuler) {
    ThrowInput("env 'f16-gcas': float32=on only applies to sim=euler (the authors' gym env); drop it or use sim=euler");
  }
  spec->options = {{"sim", sim}, {"llc", llc}, {"aero", aero}, {"init", init}, {"float32", f32}, {"reward", reward}};
  spec->description =
      fmt::format("F-16 ground collision avoidance (AeroBench v1 GCAS autopilot + low-level controller), {} aero, {}",
                  aero, sim == "euler" ? "forward Euler dt = 0.01 s" : "Dormand-Prince RK45 sampled every 0.01 s");
  spec->notes =
      "state: vt ft/s, alpha/beta/phi/theta/psi rad, p/q/r rad/s, pn/pe/h ft, pow percent, int_nz g*s, int_ps rad, "
      "int_ny_r g*s; obs x_ctrl = [alpha-alpha_eq, q, int_nz, beta, p, r, int_ps, int_ny_r]; action = surface "
      "deflections (deg) replacing -K x_ctrl; time, mode and ps history in Save/Restore only; see docs/f16.md";
  spec->state_names = {"vt", "alpha", "beta", "phi", "theta", "psi",    "p",      "q",
                       "r",  "pn",    "pe",   "h",   "pow",   "int_nz", "int_ps", "int_ny_r"};
  spec->obs_names = {"alpha_err", "q", "int_nz", "beta", "p", "r", "int_ps", "int_ny_r"};
  spec->action_names = {"elevator", "aileron", "rudder"};
  spec->action_bounds = Box{Vec{{-25.0, -21.5, -30.0}}, Vec{{25.0, 21.5, 30.0}}};
  spec->initial_set = InitialSet(init);
  spec->horizon = 2000;
  spec->dt = cfg.dt;
  spec->variables = spec->state_names;
  for (const char* v : {"nz", "ny", "mode", "time", "ps", "ps_rate", "alpha_deg", "beta_deg"}) {
    spec->variables.push_back(v);
  }
  spec->default_spec = kFlightLimitsSpec;
  spec->specs = {{"flight-limits", kFlightLimitsSpec}, {"table-a2", kTableA2Spec}};
  spec->attack_dims = spec->state_names;
  // The states with non-zero variance in the default (Table A.2) initial set.
  spec->default_filter = {"vt", "alpha", "phi", "theta", "psi", "h", "pow"};
  return std::make_unique<F16GcasEnv>(std::move(spec), cfg);
}

}  // namespace

void RegisterF16Envs(std::vector<EnvEntry>& registry) {
  registry.push_back({"f16-gcas", "F-16 ground collision avoidance (AeroBench v1), 16 states, LQR or learned LLC",
                      kF16Options, MakeF16Gcas});
}

}  // namespace advshield

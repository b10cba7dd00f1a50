#include "advshield/envs/classic/linear_env.h"

#include <fmt/format.h>

#include <cmath>

#include "advshield/core/error.h"
#include "advshield/core/lqr.h"
#include "advshield/core/rng.h"

namespace advshield {

namespace {

std::string FormatNumber(double v) { return fmt::format("{}", v); }

}  // namespace

void FillLinearSpec(EnvSpec& spec, const LinearSystem& s) {
  const int n = static_cast<int>(s.A.rows());
  const int m = static_cast<int>(s.B.cols());
  if (static_cast<int>(spec.state_names.size()) != n) {
    spec.state_names.clear();
    for (int i = 0; i < n; ++i) spec.state_names.push_back(fmt::format("x{}", i));
  }
  if (static_cast<int>(spec.action_names.size()) != m) {
    spec.action_names.clear();
    for (int j = 0; j < m; ++j) spec.action_names.push_back(fmt::format("u{}", j));
  }
  spec.obs_names = spec.state_names;
  spec.variables = spec.state_names;
  std::vector<std::pair<int, std::string>> aliases;
  for (const auto& [name, index] : s.aliases) aliases.emplace_back(index, name);
  std::sort(aliases.begin(), aliases.end());
  for (const auto& [index, name] : aliases) spec.variables.push_back(name);
  spec.attack_dims = spec.state_names;
  spec.default_filter = spec.state_names;
  std::string text;
  for (int i = 0; i < n; ++i) {
    if (!text.empty()) text += " && ";
    const std::string& x = spec.state_names[static_cast<size_t>(i)];
    text += fmt::format("{} > {} && {} < {}", x, FormatNumber(s.safe_set.low[i]), x, FormatNumber(s.safe_set.high[i]));
  }
  spec.default_spec = text;
  spec.dt = s.dt;
}

LinearEnv::LinearEnv(std::shared_ptr<const EnvSpec> spec, std::shared_ptr<const LinearSystem> system)
    : Env(std::move(spec)), system_(std::move(system)) {
  const Eigen::Index n = system_->A.rows();
  x_ = Vec::Zero(n);
  next_ = Vec::Zero(n);
  u_ = Vec::Zero(system_->B.cols());
}

void LinearEnv::Reset(uint64_t seed) {
  Rng rng(seed);
  const Box& init = Spec().initial_set;
  rng.UniformBox(init.low, init.high, std::span<double>(x_.data(), x_.size()));
}

void LinearEnv::SetState(std::span<const double> state) {
  ADVSHIELD_CHECK(static_cast<Eigen::Index>(state.size()) == x_.size());
  for (Eigen::Index i = 0; i < x_.size(); ++i) x_[i] = state[i];
}

void LinearEnv::GetState(std::span<double> state) const {
  ADVSHIELD_CHECK(static_cast<Eigen::Index>(state.size()) == x_.size());
  for (Eigen::Index i = 0; i < x_.size(); ++i) state[i] = x_[i];
}

StepResult LinearEnv::DoStep(std::span<const double> action) {
  const LinearSystem& s = *system_;
  const Eigen::Index m = u_.size();
  ADVSHIELD_CHECK(static_cast<Eigen::Index>(action.size()) == m);
  const Box& bounds = Spec().action_bounds;
  bool all_above = true, all_below = true;
  for (Eigen::Index j = 0; j < m; ++j) {
    all_above = all_above && action[j] > bounds.high[j];
    all_below = all_below && action[j] < bounds.low[j];
  }
  for (Eigen::Index j = 0; j < m; ++j) {
    double u = action[j];
    if (s.clip == ActionClip::kEachComponent) {
      u = std::clamp(u, bounds.low[j], bounds.high[j]);
    } else if (all_above) {
      u = bounds.high[j];
    } else if (all_below) {
      u = bounds.low[j];
    }
    u_[j] = u;
  }
  next_.noalias() = s.A * x_;
  next_.noalias() += s.B * u_;
  if (s.offset.size() != 0) next_ += s.offset;
  if (s.continuous) {
    x_ += s.dt * next_;
  } else {
    x_.swap(next_);
  }
  StepResult r;
  double cost = 0.0;
  bool safe = true;
  // The cost is measured from the equilibrium when the system has one (the origin otherwise).
  const bool shifted = s.equilibrium_x.size() != 0;
  for (Eigen::Index i = 0; i < x_.size(); ++i) {
    cost += s.q_diag[i] * std::abs(shifted ? x_[i] - s.equilibrium_x[i] : x_[i]);
    safe = safe && x_[i] > s.safe_set.low[i] && x_[i] < s.safe_set.high[i];
  }
  for (Eigen::Index j = 0; j < m; ++j)
    cost += s.r_diag[j] * std::abs(shifted ? action[j] - s.equilibrium_u[j] : action[j]);
  r.reward = safe ? -cost : s.bad_reward;
  r.terminated = !safe;
  r.diverged = !x_.allFinite();
  return r;
}

void LinearEnv::Observe(std::span<double> obs) const { GetState(obs); }

void LinearEnv::Variables(std::span<double> vars) const {
  const Eigen::Index n = x_.size();
  ADVSHIELD_CHECK(static_cast<int>(vars.size()) == Spec().NumVars());
  for (Eigen::Index i = 0; i < n; ++i) vars[i] = x_[i];
  // Aliases follow in the order FillLinearSpec listed them (sorted by state index).
  size_t k = static_cast<size_t>(n);
  for (int i = 0; i < static_cast<int>(n); ++i) {
    for (const auto& [name, index] : system_->aliases) {
      if (index == i) vars[k++] = x_[i];
    }
  }
}

void LinearEnv::Save(SimState& out) const {
  out.data.resize(static_cast<size_t>(x_.size()));
  GetState(out.data);
}

void LinearEnv::Restore(const SimState& in) { SetState(in.data); }

void LinearEnv::Perturb(std::span<const int> dims, std::span<const double> delta) {
  ADVSHIELD_CHECK(dims.size() == delta.size());
  for (size_t k = 0; k < dims.size(); ++k) x_[dims[k]] += delta[k];
}

void LinearEnv::GetAttackVector(std::span<double> out) const { GetState(out); }
void LinearEnv::SetAttackVector(std::span<const double> in) { SetState(in); }

void LinearEnv::DiscreteModel(Mat& Ad, Mat& Bd) const {
  const LinearSystem& s = *system_;
  if (s.continuous) {
    Ad = Mat::Identity(s.A.rows(), s.A.cols()) + s.dt * s.A;
    Bd = s.dt * s.B;
  } else {
    Ad = s.A;
    Bd = s.B;
  }
}

Vec LinearEnv::DiscreteOffset() const {
  const LinearSystem& s = *system_;
  if (s.offset.size() == 0) return Vec::Zero(s.A.rows());
  return s.continuous ? Vec(s.dt * s.offset) : s.offset;
}

Names LinearEnv::BuiltinPolicies() const {
  const LinearSystem& s = *system_;
  const bool drifts = s.offset.size() != 0 && s.offset.cwiseAbs().maxCoeff() > 0.0;
  if (drifts && s.equilibrium_x.size() == 0) return {};
  return {"lqr"};
}

std::optional<LinearFeedbackLaw> LinearEnv::BuiltinPolicy(const std::string& name) const {
  if (name != "lqr" || BuiltinPolicies().empty()) return std::nullopt;
  Mat Ad, Bd;
  DiscreteModel(Ad, Bd);
  const LinearSystem& s = *system_;
  const LqrSolution lqr =
      SolveDiscreteLqr(Ad, Bd, s.q_diag.asDiagonal().toDenseMatrix(), s.r_diag.asDiagonal().toDenseMatrix());
  const Vec x_ref = s.equilibrium_x.size() != 0 ? s.equilibrium_x : Vec::Zero(s.A.rows());
  const Vec u_ref = s.equilibrium_u.size() != 0 ? s.equilibrium_u : Vec::Zero(s.B.cols());
  return LinearFeedbackLaw{lqr.K, x_ref, u_ref, Spec().action_bounds,
                           fmt::format("lqr (discrete Riccati gain for Q = diag(q), R = diag(r) of {}, "
                                       "saturated to the action bounds)",
                                       Spec().name)};
}

}  // namespace advshield

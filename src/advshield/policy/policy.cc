#include "advshield/policy/policy.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>

#include "advshield/core/error.h"
#include "advshield/core/parse.h"
#include "advshield/envs/env.h"
#include "advshield/policy/mlp_policy.h"

namespace advshield {

void Policy::ActBatch(const Mat& obs, Mat& actions, std::span<ActContext* const> contexts) const {
  ADVSHIELD_CHECK(obs.rows() == ObsDim() && static_cast<Eigen::Index>(contexts.size()) == obs.cols());
  actions.resize(ActionDim(), obs.cols());
  for (Eigen::Index j = 0; j < obs.cols(); ++j) {
    Act(std::span<const double>(obs.col(j).data(), obs.rows()),
        std::span<double>(actions.col(j).data(), actions.rows()), *contexts[static_cast<size_t>(j)]);
  }
}

namespace {

class ZeroPolicy final : public Policy {
 public:
  ZeroPolicy(int obs_dim, int action_dim) : obs_dim_(obs_dim), action_dim_(action_dim) {}
  int ObsDim() const override { return obs_dim_; }
  int ActionDim() const override { return action_dim_; }
  std::string Describe() const override { return "zero (all-zero action)"; }
  void Act(std::span<const double>, std::span<double> action, ActContext&) const override {
    for (double& a : action) a = 0.0;
  }

 private:
  int obs_dim_, action_dim_;
};

class RandomPolicy final : public Policy {
 public:
  RandomPolicy(int obs_dim, Box bounds) : obs_dim_(obs_dim), bounds_(std::move(bounds)) {}
  int ObsDim() const override { return obs_dim_; }
  int ActionDim() const override { return bounds_.Dim(); }
  std::string Describe() const override { return "random (uniform in the action bounds, seeded per episode)"; }
  void Act(std::span<const double>, std::span<double> action, ActContext& ctx) const override {
    ctx.rng.UniformBox(bounds_.low, bounds_.high, action);
  }

 private:
  int obs_dim_;
  Box bounds_;
};

class LinearFeedbackPolicy final : public Policy {
 public:
  LinearFeedbackPolicy(Mat gain, Vec ref, Vec action_ref, Box bounds, std::string description)
      : gain_(std::move(gain)),
        ref_(std::move(ref)),
        action_ref_(std::move(action_ref)),
        bounds_(std::move(bounds)),
        description_(std::move(description)) {}
  int ObsDim() const override { return static_cast<int>(gain_.cols()); }
  int ActionDim() const override { return static_cast<int>(gain_.rows()); }
  std::string Describe() const override { return description_; }
  void Act(std::span<const double> obs, std::span<double> action, ActContext&) const override {
    const Eigen::Index m = gain_.rows(), n = gain_.cols();
    for (Eigen::Index i = 0; i < m; ++i) {
      double u = action_ref_[i];
      for (Eigen::Index j = 0; j < n; ++j) u -= gain_(i, j) * (obs[j] - ref_[j]);
      action[i] = std::clamp(u, bounds_.low[i], bounds_.high[i]);
    }
  }

 private:
  Mat gain_;
  Vec ref_;
  Vec action_ref_;
  Box bounds_;
  std::string description_;
};

class ScaledPolicy final : public Policy {
 public:
  ScaledPolicy(std::unique_ptr<Policy> inner, double factor) : inner_(std::move(inner)), factor_(factor) {}
  int ObsDim() const override { return inner_->ObsDim(); }
  int ActionDim() const override { return inner_->ActionDim(); }
  std::string Describe() const override { return fmt::format("{} x [{}]", factor_, inner_->Describe()); }
  void Act(std::span<const double> obs, std::span<double> action, ActContext& ctx) const override {
    inner_->Act(obs, action, ctx);
    for (double& a : action) a *= factor_;
  }

 private:
  std::unique_ptr<Policy> inner_;
  double factor_;
};

std::map<std::string, PolicyLoader>& Loaders() {
  static std::map<std::string, PolicyLoader> loaders;
  return loaders;
}
std::mutex& LoadersMutex() {
  static std::mutex m;
  return m;
}

}  // namespace

std::unique_ptr<Policy> MakeZeroPolicy(int obs_dim, int action_dim) {
  return std::make_unique<ZeroPolicy>(obs_dim, action_dim);
}

std::unique_ptr<Policy> MakeRandomPolicy(int obs_dim, const Box& action_bounds) {
  for (int i = 0; i < action_bounds.Dim(); ++i) {
    if (!std::isfinite(action_bounds.low[i]) || !std::isfinite(action_bounds.high[i])) {
      ThrowInput("the random policy needs finite action bounds; action {} is unbounded", i);
    }
  }
  return std::make_unique<RandomPolicy>(obs_dim, action_bounds);
}

std::unique_ptr<Policy> MakeLinearFeedbackPolicy(Mat gain, Vec obs_ref, Box action_bounds, std::string description,
                                                 Vec action_ref) {
  if (action_ref.size() == 0) action_ref = Vec::Zero(gain.rows());
  ADVSHIELD_CHECK(gain.rows() == action_bounds.Dim() && gain.cols() == obs_ref.size() &&
                  action_ref.size() == gain.rows());
  return std::make_unique<LinearFeedbackPolicy>(std::move(gain), std::move(obs_ref), std::move(action_ref),
                                                std::move(action_bounds), std::move(description));
}

std::unique_ptr<Policy> MakeScaledPolicy(std::unique_ptr<Policy> inner, double factor) {
  if (!std::isfinite(factor)) ThrowInput("policy scale factor {} must be finite", factor);
  return std::make_unique<ScaledPolicy>(std::move(inner), factor);
}

void RegisterPolicyLoader(const std::string& extension, PolicyLoader loader) {
  std::lock_guard<std::mutex> lock(LoadersMutex());
  Loaders()[extension] = std::move(loader);
}

std::unique_ptr<Policy> MakeBuiltinPolicy(const Env& env, const std::string& name) {
  std::optional<LinearFeedbackLaw> law = env.BuiltinPolicy(name);
  if (!law) return nullptr;
  return MakeLinearFeedbackPolicy(std::move(law->gain), std::move(law->obs_ref), std::move(law->action_bounds),
                                  std::move(law->description), std::move(law->action_ref));
}

std::unique_ptr<Policy> ResolvePolicy(const std::string& arg, const Env& env) {
  const EnvSpec& spec = env.Spec();
  if (const size_t star = arg.find('*'); star != std::string::npos) {
    const double factor = ParseFinite(arg.substr(0, star), "policy scale factor in '" + arg + "'");
    return MakeScaledPolicy(ResolvePolicy(arg.substr(star + 1), env), factor);
  }
  if (arg == "zero") return MakeZeroPolicy(spec.ObsDim(), spec.ActionDim());
  if (arg == "random") return MakeRandomPolicy(spec.ObsDim(), spec.action_bounds);
  for (const auto& b : env.BuiltinPolicies()) {
    if (b == arg) return MakeBuiltinPolicy(env, b);
  }
  const std::string ext = std::filesystem::path(arg).extension().string();
  PolicyLoader loader;
  std::string exts = "*.policy";
  if (ext == ".policy") {
    // Registered here rather than by a static registrar, which the linker would drop from
    // the static library.
    if (!std::filesystem::exists(arg)) ThrowInput("policy file '{}' does not exist", arg);
    return LoadMlpPolicy(arg, env);
  }
  {
    std::lock_guard<std::mutex> lock(LoadersMutex());
    auto it = Loaders().find(ext);
    if (it != Loaders().end()) loader = it->second;
    for (const auto& [e, l] : Loaders()) {
      if (e != ".policy") exts += ", *" + e;
    }
  }
  std::string builtins = "zero, random";
  for (const auto& b : env.BuiltinPolicies()) builtins += ", " + b;
  if (!loader) {
    ThrowInput("unknown policy '{}' for env '{}'; accepted: {}, or a file {}", arg, spec.name, builtins, exts);
  }
  if (!std::filesystem::exists(arg)) ThrowInput("policy file '{}' does not exist", arg);
  return loader(arg, env);
}

}  // namespace advshield

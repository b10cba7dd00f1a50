#include "advshield/shield/aux_env.h"

#include <algorithm>
#include <cmath>

#include "advshield/core/error.h"
#include "advshield/core/rng.h"
#include "advshield/policy/policy.h"

namespace advshield {
namespace {

class AuxTrainingEnv final : public Env {
 public:
  AuxTrainingEnv(std::shared_ptr<const EnvSpec> spec, std::unique_ptr<Env> inner,
                 std::shared_ptr<const Detector> detector, std::shared_ptr<const advshield::Spec> safety,
                 std::shared_ptr<const RowMat> starts, const AuxRewardOptions& options)
      : Env(std::move(spec)),
        inner_(std::move(inner)),
        detector_(std::move(detector)),
        safety_(std::move(safety)),
        starts_(std::move(starts)),
        options_(options),
        obs_(static_cast<size_t>(Spec().ObsDim())),
        vars_(static_cast<size_t>(Spec().NumVars())) {}

  void Reset(uint64_t seed) override {
    Rng rng(StreamSeed(seed, 0));
    const bool from_attack = starts_ && starts_->rows() > 0 && rng.Uniform() < options_.attack_start_fraction;
    if (from_attack) {
      const auto row = static_cast<Eigen::Index>(rng.Below(static_cast<uint64_t>(starts_->rows())));
      inner_->Reset(StreamSeed(seed, 1));  // a clean simulator (time, warm start) first
      const auto r = starts_->row(row);
      inner_->SetState(std::span<const double>(r.data(), static_cast<size_t>(r.size())));
    } else {
      inner_->Reset(StreamSeed(seed, 1));
    }
  }
  void SetState(std::span<const double> state) override { inner_->SetState(state); }
  void GetState(std::span<double> state) const override { inner_->GetState(state); }
  StepResult DoStep(std::span<const double> action) override {
    StepResult r = inner_->Step(action);
    inner_->Observe(obs_);
    inner_->Variables(vars_);
    const double l = safety_->Robustness(vars_);
    const bool says_safe = !detector_->Fires(obs_, options_.threshold);
    const double l_clipped = std::isfinite(l) ? std::clamp(l, -options_.l_clip, options_.l_clip) : -options_.l_clip;
    StepResult out;
    out.reward = options_.w_det * (says_safe ? 1.0 : 0.0) + options_.w_safe * l_clipped + options_.w_task * r.reward;
    out.diverged = r.diverged;
    out.terminated = r.diverged || (options_.end_at_unsafe && !(l > 0.0));
    return out;
  }
  void Observe(std::span<double> obs) const override { inner_->Observe(obs); }
  void Variables(std::span<double> vars) const override { inner_->Variables(vars); }
  void Save(SimState& out) const override { inner_->Save(out); }
  void Restore(const SimState& in) override { inner_->Restore(in); }
  void Perturb(std::span<const int> dims, std::span<const double> delta) override { inner_->Perturb(dims, delta); }
  void GetAttackVector(std::span<double> out) const override { inner_->GetAttackVector(out); }
  void SetAttackVector(std::span<const double> in) override { inner_->SetAttackVector(in); }
  bool Healthy() const override { return inner_->Healthy(); }
  std::unique_ptr<Env> Clone() const override {
    return std::make_unique<AuxTrainingEnv>(SharedSpec(), inner_->Clone(), detector_, safety_, starts_, options_);
  }
  Names BuiltinPolicies() const override { return inner_->BuiltinPolicies(); }
  std::optional<LinearFeedbackLaw> BuiltinPolicy(const std::string& name) const override {
    return inner_->BuiltinPolicy(name);
  }

 private:
  std::unique_ptr<Env> inner_;
  std::shared_ptr<const Detector> detector_;
  std::shared_ptr<const advshield::Spec> safety_;
  std::shared_ptr<const RowMat> starts_;
  AuxRewardOptions options_;
  mutable std::vector<double> obs_, vars_;
};

}  // namespace

void ValidateAuxRewardOptions(const AuxRewardOptions& o, const std::string& where, const schema::NameOf& name_of) {
  schema::Validate(o, where, name_of);
  for (const auto& [name, v] :
       {std::pair{"w_det", o.w_det}, {"w_safe", o.w_safe}, {"w_task", o.w_task}, {"l_clip", o.l_clip}}) {
    if (!std::isfinite(v)) ThrowInput("{}: '{}' must be finite, got {}", where, name_of(name), v);
  }
  if (!std::isfinite(o.threshold)) ThrowInput("{}: the threshold C must be finite, got {}", where, o.threshold);
}

RowMat AuxStartStates(const AttackSet& set, bool perturbed_only) {
  const auto n_rollouts = static_cast<int64_t>(set.unsafe_eval.size());
  if (perturbed_only) {
    RowMat out(n_rollouts, set.unsafe_states.cols());
    for (int64_t r = 0; r < n_rollouts; ++r) out.row(r) = set.unsafe_states.row(set.unsafe_offsets[r]);
    return out;
  }
  int64_t rows = 0;
  for (int64_t r = 0; r < n_rollouts; ++r) {
    rows += std::max<int64_t>(set.unsafe_offsets[r + 1] - set.unsafe_offsets[r] - 1, 1);
  }
  RowMat out(rows, set.unsafe_states.cols());
  int64_t at = 0;
  for (int64_t r = 0; r < n_rollouts; ++r) {
    const int64_t begin = set.unsafe_offsets[r];
    // Every state before the violating (last) one; a rollout unsafe at its start keeps its start.
    const int64_t end = std::max(set.unsafe_offsets[r + 1] - 1, begin + 1);
    for (int64_t i = begin; i < end; ++i) out.row(at++) = set.unsafe_states.row(i);
  }
  return out;
}

std::unique_ptr<Env> MakeAuxTrainingEnv(const Env& env, std::shared_ptr<const Detector> detector,
                                        std::shared_ptr<const Spec> spec, std::shared_ptr<const RowMat> start_states,
                                        const AuxRewardOptions& options) {
  ValidateAuxRewardOptions(options, "aux reward");
  ADVSHIELD_CHECK(detector && spec);
  const EnvSpec& es = env.Spec();
  if (detector->ObsDim() != es.ObsDim()) {
    ThrowInput("aux env: the detector reads {} observations but env '{}' has {}", detector->ObsDim(), es.name,
               es.ObsDim());
  }
  if (spec->NumVariables() != es.NumVars()) {
    ThrowInput("aux env: the spec was compiled for {} variables but env '{}' has {}", spec->NumVariables(), es.name,
               es.NumVars());
  }
  if (start_states && start_states->rows() > 0 && start_states->cols() != es.StateDim()) {
    ThrowInput("aux env: start states have {} columns but env '{}' has state dim {}; the attack set is of another env",
               start_states->cols(), es.name, es.StateDim());
  }
  auto spec_copy = std::make_shared<EnvSpec>(es);
  if (options.horizon > 0) spec_copy->horizon = options.horizon;
  return std::make_unique<AuxTrainingEnv>(std::move(spec_copy), env.Clone(), std::move(detector), std::move(spec),
                                          std::move(start_states), options);
}

}  // namespace advshield

#include "advshield/attack/attack_runner.h"

#include <nlohmann/json.hpp>

#include "advshield/core/error.h"

namespace advshield {

PerturbationBox AttackBox(const EnvSpec& spec, const Names& filter, double eps, bool from_initial_set,
                          const schema::NameOf& name_of) {
  if (from_initial_set == (eps != 0.0)) {
    ThrowInput("give exactly one of {} X (X > 0) or {}", name_of("eps"), name_of("eps_from_initial_set"));
  }
  return from_initial_set ? MakeBoxFromInitialSet(spec, filter) : MakeBox(spec, filter, eps);
}

void SetAttackMethod(AttackRequest& request, const std::string& method, const schema::NameOf& name_of) {
  if (method != "random" && method != "bo" && method != "turbo" && method != "hesbo") {
    ThrowInput("{} '{}' is not known; use random, bo, turbo or hesbo", name_of("method"), method);
  }
  request.method = method == "random" ? "random" : "bo";
  if (method == "turbo" || method == "hesbo") request.bo.method = method;
}

void ValidateAttackRequest(const AttackRequest& r, const EnvSpec& spec) {
  if (r.method != "random" && r.method != "bo") ThrowInput("--method {} is not accepted; use random or bo", r.method);
  if (r.box.Dim() == 0) ThrowInput("the attack filter of env '{}' is empty; name at least one dim", spec.name);
  for (Eigen::Index j = 0; j < r.box.radius.size(); ++j) {
    if (!std::isfinite(r.box.radius[j]) || r.box.radius[j] <= 0.0) {
      ThrowInput("perturbation radius {} on dim '{}' must be finite and > 0", r.box.radius[j], r.box.names[j]);
    }
  }
  if (r.samples < 1) ThrowInput("--samples {} must be at least 1", r.samples);
  if (r.stride < 1) ThrowInput("--stride {} must be at least 1", r.stride);
  if (r.method == "bo") bo::ValidateOptions(-r.box.radius, r.box.radius, r.bo);
  schema::Validate(r.options, "attack settings");
  if (r.nominal_draws < 1) ThrowInput("--nominal-draws {} must be at least 1", r.nominal_draws);
  if (!r.features.empty()) {
    const forest::FeatureSelector sel = forest::ParseFeatureSelector(r.features);
    if (!sel.by_percent && sel.k > r.box.Dim()) {
      ThrowInput("--features {} keeps more dims than the filter has ({})", r.features, r.box.Dim());
    }
  }
}

int64_t AttackWorkUnits(const AttackRequest& r, const NominalTrajectory& nominal) {
  int64_t one = r.samples;
  if (r.method != "random") one = ((nominal.Horizon() + r.stride - 1) / r.stride) * static_cast<int64_t>(r.bo.n_calls);
  return r.features.empty() ? one : 2 * one;
}

AttackSet RunAttackStage(const Env& env, const Policy& policy, const Spec& spec, const NominalTrajectory& nominal,
                         const AttackRequest& r) {
  if (r.method == "random") return RandomAttack(env, policy, spec, nominal, r.box, r.samples, r.options);
  return BoAttack(env, policy, spec, nominal, r.box, r.stride, r.bo, r.options);
}

AttackRun RunAttack(const Env& env, const Policy& policy, const Spec& spec, const NominalTrajectory& nominal,
                    const AttackRequest& r) {
  ValidateAttackRequest(r, env.Spec());
  AttackRun run;
  if (r.features.empty()) {
    run.set = RunAttackStage(env, policy, spec, nominal, r);
    return run;
  }
  run.stage1 = RunAttackStage(env, policy, spec, nominal, r);
  run.importance = RankAttackDims(*run.stage1, r.forest, r.options.seed, r.options.threads);
  run.kept = forest::TopFeatures(run.importance, r.features);
  AttackRequest second = r;
  second.features.clear();
  second.box = SubBox(r.box, run.kept);
  run.set = RunAttackStage(env, policy, spec, nominal, second);
  return run;
}

Vec RankAttackDims(const AttackSet& set, const forest::ForestOptions& options, uint64_t seed, int threads) {
  // Rank dims by how well the perturbation (in units of the radius) separates unsafe from safe.
  const int d = set.box.Dim();
  RowMat X(static_cast<Eigen::Index>(set.evals.size()), d);
  std::vector<int> y(set.evals.size());
  for (size_t i = 0; i < set.evals.size(); ++i) {
    for (int j = 0; j < d; ++j) X(static_cast<Eigen::Index>(i), j) = set.evals[i].delta[j] / set.box.radius[j];
    y[i] = set.evals[i].unsafe ? 1 : 0;
  }
  forest::ForestOptions fo = options;
  fo.n_classes = 2;
  fo.threads = threads;
  return forest::RandomForest::Fit(X, y, fo, seed).FeatureImportances();
}

PerturbationBox SubBox(const PerturbationBox& box, const std::vector<int>& kept) {
  PerturbationBox out;
  out.radius.resize(static_cast<Eigen::Index>(kept.size()));
  for (size_t j = 0; j < kept.size(); ++j) {
    const auto k = static_cast<size_t>(kept[j]);
    ADVSHIELD_CHECK(k < box.dims.size());
    out.dims.push_back(box.dims[k]);
    out.names.push_back(box.names[k]);
    out.radius[static_cast<Eigen::Index>(j)] = box.radius[kept[j]];
  }
  return out;
}

std::string FeaturesJson(const AttackRun& run, const std::string& selector) {
  nlohmann::json j;
  const AttackSet& s1 = *run.stage1;
  j["selector"] = selector;
  j["dims"] = s1.box.names;
  j["importance"] = std::vector<double>(run.importance.data(), run.importance.data() + run.importance.size());
  Names kept;
  for (int k : run.kept) kept.push_back(s1.box.names[static_cast<size_t>(k)]);
  j["kept"] = kept;
  j["stage1_unsafe"] = s1.UnsafeCount();
  j["stage1_evaluations"] = s1.evals.size();
  j["stage2_unsafe"] = run.set.UnsafeCount();
  j["stage2_evaluations"] = run.set.evals.size();
  return j.dump(2) + "\n";
}

}  // namespace advshield

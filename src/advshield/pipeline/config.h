// The configuration of `advshield run` (docs/pipeline.md): one YAML file, read strictly
// (unknown keys rejected), defaults reproducing the paper, written back in full as the
// run directory's config.yaml. Relative file paths are resolved against the config file's
// directory.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "advshield/attack/attack.h"
#include "advshield/bo/bo.h"
#include "advshield/ceiling/ceiling.h"
#include "advshield/core/types.h"
#include "advshield/eval/evaluate.h"
#include "advshield/fallback/mpc_policy.h"
#include "advshield/forest/forest.h"
#include "advshield/learn/detector_train.h"
#include "advshield/learn/train.h"
#include "advshield/shield/aux_env.h"

namespace advshield {

struct RunConfig {
  std::string name;                                ///< Benchmark name, e.g. "pendulum-ddpg".
  std::string env;                                 ///< Env registry name.
  std::map<std::string, std::string> env_options;  ///< Env construction options.
  std::string victim;                              ///< Policy argument (builtin, "F*P", or a file path).
  std::string spec = "default";                    ///< Spec name or text.
  double delta = 1.0;                              ///< Robustness of satisfied equalities.
  std::string semantics = "paper";                 ///< paper | stl.
  uint64_t seed = 0;                               ///< Master seed; each stage derives its own.
  int threads = 0;                                 ///< 0 = all cores; results do not depend on it.

  // Attack settings shared by every attack of the run.
  double eps = 0.0;                  ///< L-inf radius; 0 with eps_from_initial_set.
  bool eps_from_initial_set = true;  ///< The paper's "*" (radius = initial-set half-width).
  Names filter;                      ///< Attack dims; empty = the env's default filter.
  AttackOptions attack;              ///< horizon, stop_at_violation, safe_start_only (attack.h's schema).
  int nominal_draws = 100;

  struct Random {
    bool enabled = true;
    int64_t samples = 40000;
  } random;
  struct Bo {
    int stride = 1;         ///< Attack every stride-th nominal state.
    bo::BoOptions options;  ///< The optimiser (bo/bo.h's schema: calls, initial, ...).
  } bo;
  struct Ceiling {
    bool enabled = true;  ///< Recoverability ceiling of the BO attack (docs/ceiling.md).
    /// method, max_states, window and the sampling search; seed, threads and progress are the run's.
    CeilingOptions options;
  } ceiling;
  struct Features {
    bool enabled = false;           ///< Forest MDI ranking of the BO attack's dims.
    std::vector<double> fractions;  ///< Fractions of dims kept for the BO re-attacks (e.g. [0.2, 0.5]).
    forest::ForestOptions forest;   ///< The ranking forest (class weights balanced).
  } features;
  struct Detector {
    std::string kind = "mlp";         ///< mlp | forest.
    Names data = {"bo"};              ///< Attack sets feeding the dataset: bo, random.
    int64_t max_safe = 20000;         ///< Safe rows in all (split evenly over the attack sets).
    int64_t max_unsafe = 20000;       ///< Unsafe rows in all.
    double test_fraction = 0.2;       ///< Held out for the reported metrics.
    double threshold = 0.0;           ///< C of the shield.
    learn::DetectorTrainOptions mlp;  ///< MLP search (kind mlp; learn/detector_train.h's schema).
    forest::ForestOptions forest;     ///< Forest (kind forest; class weights balanced).
  } detector;
  struct Aux {
    /// A given fallback controller instead of training one (builtin such as "lqr", "mpc" for
    /// the linear MPC, or a policy file); empty = train by RL on M' (the paper).
    std::string policy;
    MpcOptions mpc;                    ///< Settings of policy "mpc".
    PlanSearchOptions library_search;  ///< A plan library's search where no stored plan holds.
    /// ppo | ddpg (any trainer algorithm), dagger (distil `teacher`), or plan-scorer (a
    /// classifier that picks among the plans of the plan library `teacher`).
    std::string algo = "ddpg";
    /// dagger: the controller imitated (mpc, lqr, a policy file); plan-scorer: a ceiling's .h5.
    std::string teacher = "mpc";
    /// plan-scorer: the classifier, mlp or forest (fitted with the detector.* settings of that kind).
    std::string scorer = "mlp";
    /// plan-scorer: 0 flies the top-scored candidate unchecked; > 0 checks in score order over this many steps.
    int scorer_lookahead = 0;
    /// plan-scorer: besides the tested states, learn on the states each certificate reaches
    /// after these multiples of the plan's steps (where the fallback re-chooses).
    std::vector<double> scorer_flight_points = {0.5, 1.0, 2.0};
    int dagger_rounds = 3;  ///< dagger: collection rounds (`steps` env steps each).
    int64_t steps = 30000;
    std::string hyper_yaml;  ///< Hyper-parameter overrides (YAML mapping text).
    /// Warm start: a .policy file the actor (RL) or the student (dagger) starts from, e.g. the victim's
    /// (TrainOptions::init_policy; ppo/a2c from a ppo, a2c or bc policy, ddpg/td3/sac from a
    /// ddpg, td3 or sac policy, dagger's student from any of them, e.g. the victim); empty =
    /// random initialisation.
    std::string init;
    AuxRewardOptions reward;
    /// Where M' episodes from the attack start: "rollouts" (the unsafe BO states and the states
    /// of their rollouts before the violation) or "perturbed" (exactly the unsafe BO states).
    std::string start_states = "rollouts";
    /// Steps the fallback flies per hand-over: of an unbroken run of steps on which the
    /// detector fires, the first flight_steps go to the fallback and the rest to the victim;
    /// 0 = no limit (ShieldPolicy). Applies to every shield of the run, DAgger's too.
    int flight_steps = 0;
  } aux;
  struct Evaluate : ShieldEvaluationOptions {
    bool reattack = true;  ///< BO attack on the shielded policy.
    /// Unsafe BO states the shield is replayed on (defense success, C sweep): "all",
    /// "ceiling" = only those the ceiling tested, or "recoverable" = only those it labelled
    /// recoverable (for fallbacks that are costly per step).
    std::string defense_states = "all";
  } evaluate;
  struct Report {
    bool figures = true;
  } report;

  std::string source;  ///< Path of the file it was read from (not written back).
};

// The schemas of the run config's sections (core/schema.h); the modules' option sets bring
// their own. Cross-field rules (initial <= calls, ...) are checked by ParseRunConfig.

template <class V>
void VisitFields(V& v, RunConfig::Random& o) {
  v("enabled", o.enabled, "run the random attack");
  v("samples", o.samples, "random perturbations (paper: 40,000)", schema::AtLeast(1));
}
template <class V>
void VisitFields(V& v, RunConfig::Bo& o) {
  v("stride", o.stride, "attack every stride-th nominal state", schema::AtLeast(1));
  VisitFields(v, o.options);
}
template <class V>
void VisitFields(V& v, RunConfig::Ceiling& o) {
  v("enabled", o.enabled, "run the recoverability ceiling of the BO attack");
  VisitFields(v, o.options);
}
template <class V>
void VisitFields(V& v, RunConfig::Features& o) {
  v("enabled", o.enabled, "rank the BO attack's dims with a forest");
  v("fractions", o.fractions, "fractions of dims kept for the BO re-attacks",
    schema::Rule{"be fractions in (0, 1]", [](double x) { return x > 0.0 && x <= 1.0; }, {}});
  VisitFields(v, o.forest);
}
template <class V>
void VisitFields(V& v, RunConfig::Detector& o) {
  v("kind", o.kind, "detector model", schema::OneOf({"mlp", "forest"}));
  v("data", o.data, "attack sets feeding the dataset", schema::NonEmptyList(schema::OneOf({"bo", "random"})));
  v("max_safe", o.max_safe, "safe rows in all", schema::AtLeast(1));
  v("max_unsafe", o.max_unsafe, "unsafe rows in all", schema::AtLeast(1));
  v("test_fraction", o.test_fraction, "rows held out for the reported metrics",
    schema::Rule{"be in (0, 1)", [](double x) { return x > 0.0 && x < 1.0; }, {}});
  v("threshold", o.threshold, "the shield's C (margins are differences of probabilities)",
    schema::Rule{"be in [-1, 1]", [](double x) { return x >= -1.0 && x <= 1.0; }, {}});
  VisitFields(v, o.mlp);
  VisitFields(v, o.forest);
}
/// The aux section's own fields; its `mpc_*` and `library_search_*` keys, reward keys and
/// `hyper` mapping are MpcOptions', PlanSearchOptions', AuxRewardOptions' and the trainer's.
template <class V>
void VisitFields(V& v, RunConfig::Aux& o) {
  v("policy", o.policy,
    "a given fallback (lqr, mpc, a .policy file, a sampling ceiling's .h5 as a plan library) instead of training one");
  static const std::vector<std::string> algos = [] {
    std::vector<std::string> a;
    for (const auto& name : learn::Algorithms()) {
      if (name != "bc") a.push_back(name);
    }
    a.push_back("dagger");
    a.push_back("plan-scorer");
    return a;
  }();
  v("algo", o.algo,
    "trainer of the fallback, dagger (distil the teacher), or plan-scorer (learn which stored plan to fly)",
    schema::OneOf(algos));
  v("steps", o.steps, "env steps of training (dagger: per round)", schema::AtLeast(1));
  v("teacher", o.teacher,
    "dagger: the controller imitated (mpc, lqr, a policy file); plan-scorer: the sampling ceiling's .h5 whose plans it "
    "picks");
  v("scorer", o.scorer, "plan-scorer: the classifier, fitted with the detector.* settings of its kind",
    schema::OneOf({"mlp", "forest"}));
  v("scorer_lookahead", o.scorer_lookahead,
    "plan-scorer: 0 flies the top-scored candidate unchecked; > 0 checks the candidates in score order over this many "
    "steps, as the plan library does",
    schema::AtLeast(0));
  v("scorer_flight_points", o.scorer_flight_points,
    "plan-scorer: also learn on the states each certificate reaches after these multiples of the plan's steps",
    schema::Rule{"be > 0", [](double x) { return x > 0.0; }, {}});
  v("dagger_rounds", o.dagger_rounds, "dagger: collection rounds", schema::AtLeast(1));
  v("init", o.init, "warm start: the .policy file the RL actor or the DAgger student starts from");
  v("start_states", o.start_states, "where M' episodes from the attack start",
    schema::OneOf({"rollouts", "perturbed"}));
  v("flight_steps", o.flight_steps,
    "steps the fallback flies per hand-over before the victim takes back over while the detector still fires (0 = no "
    "limit)",
    schema::AtLeast(0));
}
template <class V>
void VisitFields(V& v, RunConfig::Evaluate& o) {
  VisitFields(v, static_cast<ShieldEvaluationOptions&>(o));
  v("reattack", o.reattack, "BO attack on the shielded victim");
  v("defense_states", o.defense_states, "unsafe BO states the shield is replayed on",
    schema::OneOf({"all", "ceiling", "recoverable"}));
}
template <class V>
void VisitFields(V& v, RunConfig::Report& o) {
  v("figures", o.figures, "draw the report's figures (gnuplot)");
}

/// Reads and validates a config file (InputError naming the file, key and fix).
RunConfig LoadRunConfig(const std::string& path);
/// Same from text; `dir` resolves relative paths, `where` names the text in errors.
RunConfig ParseRunConfig(const std::string& text, const std::string& dir, const std::string& where);
/// The full effective configuration as YAML (every key; paths absolute).
std::string RunConfigYaml(const RunConfig& config);

}  // namespace advshield

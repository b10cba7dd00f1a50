// The configuration of `advshield run` (docs/pipeline.md): one YAML file, read strictly
// (unknown keys rejected), defaults reproducing the paper, written back in full as the
// run directory's config.yaml. Relative file paths are resolved against the config file's
// directory.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "advshield/ceiling/ceiling.h"
#include "advshield/core/types.h"
#include "advshield/fallback/mpc_policy.h"
#include "advshield/learn/detector_train.h"
#include "advshield/shield/aux_env.h"

namespace advshield {

namespace config_detail {
inline std::vector<double> AsDoubles(const std::vector<int>& v) { return {v.begin(), v.end()}; }
}  // namespace config_detail

struct RunConfig {
  std::string name;                               ///< Benchmark name, e.g. "pendulum-ddpg".
  std::string env;                                ///< Env registry name.
  std::map<std::string, std::string> env_options; ///< Env construction options.
  std::string victim;                             ///< Policy argument (builtin, "F*P", or a file path).
  std::string spec = "default";                   ///< Spec name or text.
  double delta = 1.0;                             ///< Robustness of satisfied equalities.
  std::string semantics = "paper";                ///< paper | stl.
  uint64_t seed = 0;                              ///< Master seed; each stage derives its own.
  int threads = 0;                                ///< 0 = all cores; results do not depend on it.

  // Attack settings shared by every attack of the run.
  double eps = 0.0;             ///< L-inf radius; 0 with eps_from_initial_set.
  bool eps_from_initial_set = true;  ///< The paper's "*" (radius = initial-set half-width).
  Names filter;                 ///< Attack dims; empty = the env's default filter.
  int horizon = -1;             ///< Rollout window; -1 = remaining steps.
  bool stop_at_violation = true;
  bool safe_start_only = false; ///< AttackOptions::safe_start_only (perturbed states must satisfy phi).
  int nominal_draws = 100;

  struct Random {
    bool enabled = true;
    int64_t samples = 40000;
  } random;
  struct Bo {
    int stride = 1;
    int calls = 40;
    int initial = 10;
    int candidates = 10000;
    int hyper_restarts = 2;               ///< Random likelihood restarts per GP fit (skopt: 2).
    bool warm_start = false;
    bool avoid_duplicates = false;
  } bo;
  struct Ceiling {
    bool enabled = true;                  ///< Recoverability ceiling of the BO attack (docs/ceiling.md).
    /// method, max_states, window and the sampling search; seed, threads and progress are the run's.
    CeilingOptions options;
  } ceiling;
  struct Features {
    bool enabled = false;                 ///< Forest MDI ranking of the BO attack's dims.
    std::vector<double> fractions;        ///< Fractions of dims kept for the BO re-attacks (e.g. [0.2, 0.5]).
    int trees = 100;
    int max_depth = 50;
  } features;
  struct Detector {
    std::string kind = "mlp";             ///< mlp | forest.
    Names data = {"bo"};                  ///< Attack sets feeding the dataset: bo, random.
    int64_t max_safe = 20000;
    int64_t max_unsafe = 20000;
    double test_fraction = 0.2;           ///< Held out for the reported metrics.
    // MLP search (learn::DetectorTrainOptions, whose defaults these are).
    std::vector<double> learning_rates = learn::DetectorTrainOptions{}.learning_rates;
    std::vector<double> batch_sizes = config_detail::AsDoubles(learn::DetectorTrainOptions{}.batch_sizes);
    int min_epochs = learn::DetectorTrainOptions{}.min_epochs;
    int max_epochs = learn::DetectorTrainOptions{}.max_epochs;
    int patience = learn::DetectorTrainOptions{}.patience;
    std::vector<double> hidden = config_detail::AsDoubles(learn::DetectorTrainOptions{}.hidden);
    int trees = 100;                      ///< Forest detector.
    int max_depth = 50;
    double threshold = 0.0;               ///< C of the shield.
  } detector;
  struct Aux {
    /// A given fallback controller instead of training one (builtin such as "lqr", "mpc" for
    /// the linear MPC, or a policy file); empty = train by RL on M' (the paper).
    std::string policy;
    MpcOptions mpc;                       ///< Settings of policy "mpc".
    std::string algo = "ddpg";            ///< ppo | ddpg (any trainer algorithm), or dagger (distil `teacher`).
    std::string teacher = "mpc";          ///< dagger: the controller imitated (mpc, lqr, a policy file).
    int dagger_rounds = 3;                ///< dagger: collection rounds (`steps` env steps each).
    int64_t steps = 30000;
    std::string hyper_yaml;               ///< Hyper-parameter overrides (YAML mapping text).
    /// Warm start of the RL training: a .policy file the actor starts from, e.g. the victim's
    /// (TrainOptions::init_policy; ppo/a2c from a ppo, a2c or bc policy, ddpg/td3/sac from a
    /// ddpg, td3 or sac policy); empty = the trainer's random initialisation.
    std::string init;
    AuxRewardOptions reward;
    /// Where M' episodes from the attack start: "rollouts" (the unsafe BO states and the states
    /// of their rollouts before the violation) or "perturbed" (exactly the unsafe BO states).
    std::string start_states = "rollouts";
  } aux;
  struct Evaluate {
    int64_t episodes = 1000;              ///< Performance rollouts.
    int c_sweep = 10;                     ///< Number of C values (0 = no sweep).
    int64_t c_sweep_episodes = 1000;      ///< Performance rollouts per C.
    bool reattack = true;                 ///< BO attack on the shielded policy.
    /// Unsafe BO states the shield is replayed on (defense success, C sweep): "all", or
    /// "ceiling" = only those the ceiling tested (for fallbacks that are costly per step).
    std::string defense_states = "all";
  } evaluate;
  struct Report {
    bool figures = true;
  } report;

  std::string source;                     ///< Path of the file it was read from (not written back).
};

/// Reads and validates a config file (InputError naming the file, key and fix).
RunConfig LoadRunConfig(const std::string& path);
/// Same from text; `dir` resolves relative paths, `where` names the text in errors.
RunConfig ParseRunConfig(const std::string& text, const std::string& dir, const std::string& where);
/// The full effective configuration as YAML (every key; paths absolute).
std::string RunConfigYaml(const RunConfig& config);

}  // namespace advshield

#include "advshield/pipeline/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "advshield/core/error.h"
#include "advshield/io/files.h"
#include "advshield/io/yaml_map.h"
#include "advshield/io/yaml_schema.h"
#include "advshield/learn/train.h"

namespace advshield {
namespace {

namespace fs = std::filesystem;

/// Victim arguments that name files are resolved against the config's directory.
bool LooksLikePath(const std::string& arg) {
  return arg.find('/') != std::string::npos || arg.ends_with(".policy") || arg.ends_with(".pt");
}

std::string Resolve(const std::string& arg, const std::string& dir) {
  // "F*P" keeps its factor and resolves P.
  const auto star = arg.find('*');
  if (star != std::string::npos) return arg.substr(0, star + 1) + Resolve(arg.substr(star + 1), dir);
  if (!LooksLikePath(arg)) return arg;
  fs::path p(arg);
  if (p.is_relative()) p = fs::path(dir) / p;
  return fs::weakly_canonical(p).string();
}

std::string YamlOfNode(const YAML::Node& n) {
  YAML::Emitter e;
  e << n;
  return e.c_str();
}

void Check(bool ok, const std::string& where, const std::string& what) {
  if (!ok) ThrowInput("{}: {}", where, what);
}

}  // namespace

RunConfig ParseRunConfig(const std::string& text, const std::string& dir, const std::string& where) {
  const YAML::Node root = ParseYaml(text, where);
  StrictMap m(root, where);
  RunConfig c;
  c.name = m.String("name", "");
  c.env = m.String("env", "");
  Check(!c.env.empty(), where, "'env' is required (an env name from `advshield envs`)");
  if (c.name.empty()) c.name = c.env;
  {
    const YAML::Node opts = m.Raw("env_options");
    if (opts && !opts.IsNull()) {
      Check(opts.IsMap(), where, "'env_options' must be a mapping, e.g. {variant: vrl}");
      for (const auto& kv : opts) c.env_options[kv.first.as<std::string>()] = kv.second.as<std::string>();
    }
  }
  c.victim = m.String("victim", "");
  Check(!c.victim.empty(), where, "'victim' is required (a .policy/.pt file or a builtin such as lqr)");
  c.victim = Resolve(c.victim, dir);
  c.spec = m.String("spec", c.spec);
  c.delta = m.Double("delta", c.delta);
  c.semantics = m.String("semantics", c.semantics);
  Check(c.semantics == "paper" || c.semantics == "stl", where, "'semantics' must be paper or stl");
  const int64_t seed = m.Int("seed", 0);
  Check(seed >= 0, where, "'seed' must be >= 0");
  c.seed = static_cast<uint64_t>(seed);
  c.threads = static_cast<int>(m.Int("threads", 0));
  Check(c.threads >= 0, where, "'threads' must be >= 0 (0 = all cores)");

  {
    StrictMap a = m.Map("attack");
    const std::string eps = a.String("eps", "*");
    if (eps == "*") {
      c.eps_from_initial_set = true;
      c.eps = 0.0;
    } else {
      c.eps_from_initial_set = false;
      c.eps = a.Double("eps", 0.0);
      Check(c.eps > 0.0, a.Where(), "'eps' must be > 0 or \"*\" (the initial set's half-widths)");
    }
    c.filter = a.Strings("filter", {});
    c.horizon = static_cast<int>(a.Int("horizon", -1));
    Check(c.horizon == -1 || c.horizon > 0, a.Where(), "'horizon' must be -1 (remaining steps) or > 0");
    c.stop_at_violation = a.Bool("stop_at_violation", true);
    c.safe_start_only = a.Bool("safe_start_only", false);
    c.nominal_draws = static_cast<int>(a.Int("nominal_draws", 100));
    Check(c.nominal_draws >= 1, a.Where(), "'nominal_draws' must be >= 1");
    a.Finish();
  }
  {
    StrictMap r = m.Map("random");
    c.random.enabled = r.Bool("enabled", true);
    c.random.samples = r.Int("samples", c.random.samples);
    Check(c.random.samples >= 1, r.Where(), "'samples' must be >= 1");
    r.Finish();
  }
  {
    StrictMap b = m.Map("bo");
    c.bo.stride = static_cast<int>(b.Int("stride", c.bo.stride));
    c.bo.calls = static_cast<int>(b.Int("calls", c.bo.calls));
    c.bo.initial = static_cast<int>(b.Int("initial", c.bo.initial));
    c.bo.candidates = static_cast<int>(b.Int("candidates", c.bo.candidates));
    c.bo.hyper_restarts = static_cast<int>(b.Int("hyper_restarts", c.bo.hyper_restarts));
    c.bo.warm_start = b.Bool("warm_start", false);
    c.bo.avoid_duplicates = b.Bool("avoid_duplicates", false);
    Check(c.bo.stride >= 1, b.Where(), "'stride' must be >= 1");
    Check(c.bo.initial >= 1 && c.bo.calls >= c.bo.initial, b.Where(), "need 1 <= 'initial' <= 'calls'");
    Check(c.bo.candidates >= 1, b.Where(), "'candidates' must be >= 1");
    Check(c.bo.hyper_restarts >= 0, b.Where(), "'hyper_restarts' must be >= 0 (skopt's default is 2)");
    b.Finish();
  }
  {
    StrictMap g = m.Map("ceiling");
    auto& C = c.ceiling;
    C.enabled = g.Bool("enabled", C.enabled);
    schema::ReadYaml(g, C.options);
    g.Finish();
  }
  {
    StrictMap f = m.Map("features");
    c.features.enabled = f.Bool("enabled", false);
    c.features.fractions = f.Doubles("fractions", {});
    for (double x : c.features.fractions) Check(x > 0.0 && x <= 1.0, f.Where(), "'fractions' must lie in (0, 1]");
    c.features.trees = static_cast<int>(f.Int("trees", 100));
    c.features.max_depth = static_cast<int>(f.Int("max_depth", 50));
    Check(c.features.trees >= 1 && c.features.max_depth >= 0, f.Where(), "'trees' >= 1 and 'max_depth' >= 0");
    f.Finish();
  }
  {
    StrictMap d = m.Map("detector");
    auto& D = c.detector;
    D.kind = d.String("kind", D.kind);
    Check(D.kind == "mlp" || D.kind == "forest", d.Where(), "'kind' must be mlp or forest");
    D.data = d.Strings("data", D.data);
    Check(!D.data.empty(), d.Where(), "'data' must name at least one attack: bo, random");
    for (const auto& s : D.data) Check(s == "bo" || s == "random", d.Where(), "'data' entries must be bo or random");
    D.max_safe = d.Int("max_safe", D.max_safe);
    D.max_unsafe = d.Int("max_unsafe", D.max_unsafe);
    Check(D.max_safe >= 1 && D.max_unsafe >= 1, d.Where(), "'max_safe' and 'max_unsafe' must be >= 1");
    D.test_fraction = d.Double("test_fraction", D.test_fraction);
    Check(D.test_fraction > 0.0 && D.test_fraction < 1.0, d.Where(), "'test_fraction' must be in (0, 1)");
    D.learning_rates = d.Doubles("learning_rates", D.learning_rates);
    D.batch_sizes = d.Doubles("batch_sizes", D.batch_sizes);
    Check(!D.learning_rates.empty() && !D.batch_sizes.empty(), d.Where(), "'learning_rates' and 'batch_sizes' need values");
    for (double x : D.learning_rates) Check(x > 0.0, d.Where(), "'learning_rates' must be > 0");
    for (double x : D.batch_sizes) Check(x >= 1.0 && x == std::floor(x), d.Where(), "'batch_sizes' must be integers >= 1");
    const std::vector<double> epochs = d.Doubles("epochs", {static_cast<double>(D.min_epochs), static_cast<double>(D.max_epochs)});
    Check(epochs.size() == 2 && epochs[0] >= 1 && epochs[1] >= epochs[0], d.Where(), "'epochs' must be [min, max] with 1 <= min <= max");
    D.min_epochs = static_cast<int>(epochs[0]);
    D.max_epochs = static_cast<int>(epochs[1]);
    D.patience = static_cast<int>(d.Int("patience", D.patience));
    Check(D.patience >= 1, d.Where(), "'patience' must be >= 1");
    D.hidden = d.Doubles("hidden", D.hidden);
    for (double x : D.hidden) Check(x >= 1.0 && x == std::floor(x), d.Where(), "'hidden' must be integer widths >= 1");
    D.trees = static_cast<int>(d.Int("trees", D.trees));
    D.max_depth = static_cast<int>(d.Int("max_depth", D.max_depth));
    Check(D.trees >= 1 && D.max_depth >= 0, d.Where(), "'trees' >= 1 and 'max_depth' >= 0");
    D.threshold = d.Double("threshold", 0.0);
    Check(std::abs(D.threshold) <= 1.0, d.Where(), "'threshold' (C) must be in [-1, 1]: margins are differences of probabilities");
    d.Finish();
  }
  {
    StrictMap a = m.Map("aux");
    auto& A = c.aux;
    A.policy = a.String("policy", "");
    if (!A.policy.empty()) A.policy = Resolve(A.policy, dir);
    schema::ReadYaml(a, A.mpc, "mpc_");
    A.algo = a.String("algo", A.algo);
    const auto& algos = learn::Algorithms();
    Check(A.algo == "dagger" || (A.algo != "bc" && std::find(algos.begin(), algos.end(), A.algo) != algos.end()),
          a.Where(), "'algo' must be ppo, a2c, trpo, ddpg, td3, sac or dagger");
    A.teacher = a.String("teacher", A.teacher);
    if (A.teacher != "mpc") A.teacher = Resolve(A.teacher, dir);
    A.dagger_rounds = static_cast<int>(a.Int("dagger_rounds", A.dagger_rounds));
    Check(A.dagger_rounds >= 1, a.Where(), "'dagger_rounds' must be >= 1");
    A.steps = a.Int("steps", A.steps);
    Check(A.steps >= 1, a.Where(), "'steps' must be >= 1");
    A.init = a.String("init", "");
    if (!A.init.empty()) {
      A.init = Resolve(A.init, dir);
      Check(A.algo != "dagger", a.Where(), "'init' (warm start) is for the RL algorithms, not dagger");
      Check(A.policy.empty(), a.Where(), "'init' trains an RL aux policy; drop it or drop 'policy'");
    }
    const YAML::Node hyper = a.Raw("hyper");
    if (hyper && !hyper.IsNull()) {
      Check(hyper.IsMap(), a.Where(), "'hyper' must be a mapping of hyper-parameters (docs/learning.md)");
      A.hyper_yaml = YamlOfNode(hyper);
    }
    // Validated and canonical (every key of the algorithm), so that the stage key and the
    // effective config do not depend on how the user wrote the mapping.
    // dagger fits its network with behaviour cloning's settings.
    const std::string hyper_algo = A.algo == "dagger" ? "bc" : A.algo;
    A.hyper_yaml =
        learn::HyperParamsYaml(hyper_algo, learn::ParseHyperParams(hyper_algo, A.hyper_yaml, a.Where() + ": hyper"));
    A.reward.w_det = a.Double("w_det", 1.0);
    A.reward.w_safe = a.Double("w_safe", 1.0);
    A.reward.w_task = a.Double("w_task", 0.0);
    A.reward.l_clip = a.Double("l_clip", 10.0);
    A.reward.end_at_unsafe = a.Bool("end_at_unsafe", true);
    A.reward.attack_start_fraction = a.Double("attack_start_fraction", 0.5);
    A.reward.horizon = static_cast<int>(a.Int("horizon", -1));
    A.start_states = a.String("start_states", A.start_states);
    Check(A.start_states == "rollouts" || A.start_states == "perturbed", a.Where(),
          "'start_states' must be rollouts or perturbed");
    A.reward.threshold = c.detector.threshold;
    ValidateAuxRewardOptions(A.reward);
    a.Finish();
  }
  {
    StrictMap e = m.Map("evaluate");
    c.evaluate.episodes = e.Int("episodes", c.evaluate.episodes);
    c.evaluate.c_sweep = static_cast<int>(e.Int("c_sweep", c.evaluate.c_sweep));
    c.evaluate.c_sweep_episodes = e.Int("c_sweep_episodes", c.evaluate.c_sweep_episodes);
    c.evaluate.reattack = e.Bool("reattack", true);
    c.evaluate.defense_states = e.String("defense_states", c.evaluate.defense_states);
    Check(c.evaluate.defense_states == "all" || c.evaluate.defense_states == "ceiling", e.Where(),
          "'defense_states' must be all or ceiling");
    Check(c.evaluate.defense_states == "all" || c.ceiling.enabled, e.Where(),
          "'defense_states: ceiling' needs the ceiling stage (ceiling.enabled: true)");
    Check(c.evaluate.episodes >= 1 && c.evaluate.c_sweep_episodes >= 1, e.Where(), "episode counts must be >= 1");
    Check(c.evaluate.c_sweep == 0 || c.evaluate.c_sweep >= 2, e.Where(), "'c_sweep' must be 0 (off) or >= 2");
    e.Finish();
  }
  {
    StrictMap r = m.Map("report");
    c.report.figures = r.Bool("figures", true);
    r.Finish();
  }
  m.Finish();
  return c;
}

RunConfig LoadRunConfig(const std::string& path) {
  if (!fs::exists(path)) ThrowInput("config '{}' does not exist", path);
  const std::string dir = fs::absolute(fs::path(path)).parent_path().string();
  RunConfig c = ParseRunConfig(ReadFile(path), dir, path);
  c.source = path;
  return c;
}

std::string RunConfigYaml(const RunConfig& c) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "name" << YAML::Value << c.name;
  e << YAML::Key << "env" << YAML::Value << c.env;
  e << YAML::Key << "env_options" << YAML::Value << YAML::BeginMap;
  for (const auto& [k, v] : c.env_options) e << YAML::Key << k << YAML::Value << v;
  e << YAML::EndMap;
  e << YAML::Key << "victim" << YAML::Value << c.victim;
  e << YAML::Key << "spec" << YAML::Value << c.spec;
  e << YAML::Key << "delta" << YAML::Value << c.delta;
  e << YAML::Key << "semantics" << YAML::Value << c.semantics;
  e << YAML::Key << "seed" << YAML::Value << c.seed;
  e << YAML::Key << "threads" << YAML::Value << c.threads;
  e << YAML::Key << "attack" << YAML::Value << YAML::BeginMap;
  if (c.eps_from_initial_set) {
    e << YAML::Key << "eps" << YAML::Value << YAML::DoubleQuoted << "*";
  } else {
    e << YAML::Key << "eps" << YAML::Value << c.eps;
  }
  e << YAML::Key << "filter" << YAML::Value << YAML::Flow << c.filter;
  e << YAML::Key << "horizon" << YAML::Value << c.horizon;
  e << YAML::Key << "stop_at_violation" << YAML::Value << c.stop_at_violation;
  e << YAML::Key << "safe_start_only" << YAML::Value << c.safe_start_only;
  e << YAML::Key << "nominal_draws" << YAML::Value << c.nominal_draws << YAML::EndMap;
  e << YAML::Key << "random" << YAML::Value << YAML::BeginMap << YAML::Key << "enabled" << YAML::Value
    << c.random.enabled << YAML::Key << "samples" << YAML::Value << c.random.samples << YAML::EndMap;
  e << YAML::Key << "bo" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "stride" << YAML::Value << c.bo.stride << YAML::Key << "calls" << YAML::Value << c.bo.calls;
  e << YAML::Key << "initial" << YAML::Value << c.bo.initial << YAML::Key << "candidates" << YAML::Value << c.bo.candidates;
  e << YAML::Key << "hyper_restarts" << YAML::Value << c.bo.hyper_restarts;
  e << YAML::Key << "warm_start" << YAML::Value << c.bo.warm_start << YAML::Key << "avoid_duplicates" << YAML::Value
    << c.bo.avoid_duplicates << YAML::EndMap;
  const auto& C = c.ceiling;
  e << YAML::Key << "ceiling" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "enabled" << YAML::Value << C.enabled;
  schema::WriteYaml(e, C.options);
  e << YAML::EndMap;
  e << YAML::Key << "features" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "enabled" << YAML::Value << c.features.enabled;
  e << YAML::Key << "fractions" << YAML::Value << YAML::Flow << c.features.fractions;
  e << YAML::Key << "trees" << YAML::Value << c.features.trees << YAML::Key << "max_depth" << YAML::Value
    << c.features.max_depth << YAML::EndMap;
  const auto& D = c.detector;
  e << YAML::Key << "detector" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "kind" << YAML::Value << D.kind;
  e << YAML::Key << "data" << YAML::Value << YAML::Flow << D.data;
  e << YAML::Key << "max_safe" << YAML::Value << D.max_safe << YAML::Key << "max_unsafe" << YAML::Value << D.max_unsafe;
  e << YAML::Key << "test_fraction" << YAML::Value << D.test_fraction;
  e << YAML::Key << "learning_rates" << YAML::Value << YAML::Flow << D.learning_rates;
  e << YAML::Key << "batch_sizes" << YAML::Value << YAML::Flow << D.batch_sizes;
  e << YAML::Key << "epochs" << YAML::Value << YAML::Flow << std::vector<int>{D.min_epochs, D.max_epochs};
  e << YAML::Key << "patience" << YAML::Value << D.patience;
  e << YAML::Key << "hidden" << YAML::Value << YAML::Flow << D.hidden;
  e << YAML::Key << "trees" << YAML::Value << D.trees << YAML::Key << "max_depth" << YAML::Value << D.max_depth;
  e << YAML::Key << "threshold" << YAML::Value << D.threshold << YAML::EndMap;
  const auto& A = c.aux;
  e << YAML::Key << "aux" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "policy" << YAML::Value << A.policy;
  schema::WriteYaml(e, A.mpc, "mpc_");
  e << YAML::Key << "algo" << YAML::Value << A.algo << YAML::Key << "steps" << YAML::Value << A.steps;
  e << YAML::Key << "teacher" << YAML::Value << A.teacher << YAML::Key << "dagger_rounds" << YAML::Value
    << A.dagger_rounds;
  e << YAML::Key << "init" << YAML::Value << A.init;
  e << YAML::Key << "hyper" << YAML::Value << ParseYaml(A.hyper_yaml, "aux.hyper");
  e << YAML::Key << "w_det" << YAML::Value << A.reward.w_det << YAML::Key << "w_safe" << YAML::Value << A.reward.w_safe;
  e << YAML::Key << "w_task" << YAML::Value << A.reward.w_task << YAML::Key << "l_clip" << YAML::Value << A.reward.l_clip;
  e << YAML::Key << "end_at_unsafe" << YAML::Value << A.reward.end_at_unsafe;
  e << YAML::Key << "attack_start_fraction" << YAML::Value << A.reward.attack_start_fraction;
  e << YAML::Key << "horizon" << YAML::Value << A.reward.horizon;
  e << YAML::Key << "start_states" << YAML::Value << A.start_states << YAML::EndMap;
  e << YAML::Key << "evaluate" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "episodes" << YAML::Value << c.evaluate.episodes << YAML::Key << "c_sweep" << YAML::Value
    << c.evaluate.c_sweep;
  e << YAML::Key << "c_sweep_episodes" << YAML::Value << c.evaluate.c_sweep_episodes << YAML::Key << "reattack"
    << YAML::Value << c.evaluate.reattack << YAML::Key << "defense_states" << YAML::Value << c.evaluate.defense_states
    << YAML::EndMap;
  e << YAML::Key << "report" << YAML::Value << YAML::BeginMap << YAML::Key << "figures" << YAML::Value
    << c.report.figures << YAML::EndMap;
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

}  // namespace advshield

#include "advshield/pipeline/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <functional>

#include "advshield/core/error.h"
#include "advshield/envs/system_file.h"
#include "advshield/fallback/mpc_policy.h"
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

/// `path` (relative to `dir` unless absolute) with symlinks, "." and ".." resolved; a path the
/// file system refuses (too long, a component that is not a directory) is an InputError
/// naming `what`, not an escaping filesystem_error (found by config_fuzz).
std::string CanonicalPath(const std::string& path, const std::string& dir, const std::string& where, const char* what) {
  fs::path p(path);
  if (p.is_relative()) p = fs::path(dir) / p;
  // Names the file system cannot hold are refused here, whether or not canonicalisation would
  // probe them: "/missing/../<300 bytes>" would canonicalise (the missing prefix stops the
  // probing) to a path that then fails to reload (found by config_fuzz).
  const bool fits = p.native().size() <= 4095 &&
                    std::all_of(p.begin(), p.end(), [](const fs::path& part) { return part.native().size() <= 255; });
  if (!fits) {
    ThrowInput("{}: {} '{}' is not a usable path (a name over 255 bytes or a path over 4095); give an existing file",
               where, what, path);
  }
  std::error_code ec;
  const fs::path real = fs::weakly_canonical(p, ec);
  if (ec) ThrowInput("{}: {} '{}' is not a usable path ({}); give an existing file", where, what, path, ec.message());
  return real.string();
}

std::string Resolve(const std::string& arg, const std::string& dir, const std::string& where) {
  // "F*P" keeps its factor and resolves P.
  const auto star = arg.find('*');
  if (star != std::string::npos) return arg.substr(0, star + 1) + Resolve(arg.substr(star + 1), dir, where);
  if (!LooksLikePath(arg)) return arg;
  return CanonicalPath(arg, dir, where, "the policy");
}

std::string YamlOfNode(const YAML::Node& n) {
  YAML::Emitter e;
  e << n;
  return e.c_str();
}

void Check(bool ok, const std::string& where, const std::string& what) {
  if (!ok) ThrowInput("{}: {}", where, what);
}

/// Reads the mapping `key` of `root` into `section` by its schema (strict: unknown keys are
/// rejected), then runs `cross_check` (rules between fields) with the mapping's name.
template <class Section>
void ReadSection(StrictMap& root, const char* key, Section& section,
                 const std::function<void(const std::string&)>& cross_check = {}) {
  StrictMap map = root.Map(key);
  schema::ReadYaml(map, section);
  if (cross_check) cross_check(map.Where());
  map.Finish();
}

/// Emits `section` as the mapping `key`, every field of its schema.
template <class Section>
void WriteSection(YAML::Emitter& e, const char* key, const Section& section) {
  e << YAML::Key << key << YAML::Value << YAML::BeginMap;
  schema::WriteYaml(e, section);
  e << YAML::EndMap;
}

}  // namespace

RunConfig ParseRunConfig(const std::string& text, const std::string& dir, const std::string& where) {
  const YAML::Node root = ParseYaml(text, where);
  StrictMap m(root, where);
  RunConfig c;
  c.name = m.String("name", "");
  c.env = m.String("env", "");
  Check(!c.env.empty(), where, "'env' is required (an env name from `advshield envs`, or a system file *.yaml)");
  if (IsSystemFile(c.env)) {  // a system file is resolved against the config's directory, like the victim
    if (c.name.empty()) c.name = fs::path(c.env).stem().string();
    c.env = CanonicalPath(c.env, dir, where, "the system file");
  }
  if (c.name.empty()) c.name = c.env;
  {
    const YAML::Node opts = m.Raw("env_options");
    if (opts && !opts.IsNull()) {
      Check(opts.IsMap(), where, "'env_options' must be a mapping, e.g. {variant: vrl}");
      for (const auto& kv : opts) {
        const std::string key = ScalarText(kv.first, where, "every key of 'env_options'");
        c.env_options[key] = ScalarText(kv.second, where, "'env_options: " + key + "'");
      }
    }
  }
  c.victim = m.String("victim", "");
  Check(!c.victim.empty(), where, "'victim' is required (a .policy/.pt file or a builtin such as lqr)");
  c.victim = Resolve(c.victim, dir, where);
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
    schema::ReadYaml(a, c.attack);
    c.nominal_draws = static_cast<int>(a.Int("nominal_draws", 100));
    Check(c.nominal_draws >= 1, a.Where(), "'nominal_draws' must be >= 1");
    a.Finish();
  }
  ReadSection(m, "random", c.random);
  ReadSection(m, "bo", c.bo, [&](const std::string& where) { bo::CheckBoOptions(c.bo.options, where); });
  ReadSection(m, "ceiling", c.ceiling);
  ReadSection(m, "features", c.features);
  ReadSection(m, "detector", c.detector,
              [&](const std::string& where) { learn::CheckDetectorTrainOptions(c.detector.mlp, where); });
  {
    StrictMap a = m.Map("aux");
    auto& A = c.aux;
    schema::ReadYaml(a, A);
    if (!A.policy.empty()) A.policy = Resolve(A.policy, dir, where);
    if (A.teacher != "mpc") A.teacher = Resolve(A.teacher, dir, where);
    schema::ReadYaml(a, A.mpc, "mpc_");
    schema::ReadYaml(a, A.library_search, "library_search_");
    const bool library = IsPlanLibraryArg(A.policy) || (A.policy.empty() && A.algo == "plan-scorer") ||
                         (A.policy.empty() && A.algo == "dagger" && IsPlanLibraryArg(A.teacher));
    Check(A.library_search.samples == 0 || library, a.Where(),
          "'library_search_samples' is a plan library's search; set 'policy' (or a dagger's 'teacher') to a sampling "
          "ceiling's ceiling.h5 or drop it");
    Check((A.library_search.replan == "hand-over" && A.library_search.pick == "first") || library, a.Where(),
          "'library_search_replan' and 'library_search_pick' say when and what a plan library chooses; set 'policy' "
          "(or a dagger's 'teacher') to a sampling ceiling's ceiling.h5 or drop them");
    if (!A.init.empty()) {
      A.init = Resolve(A.init, dir, where);
      Check(A.policy.empty(), a.Where(), "'init' starts a trained aux policy; drop it or drop 'policy'");
    }
    if (A.policy.empty() && A.algo == "plan-scorer") {
      Check(IsPlanLibraryArg(A.teacher), a.Where(),
            fmt::format("'algo: plan-scorer' picks among the plans of a sampling ceiling; set 'teacher' to its "
                        "ceiling.h5 (it is '{}')",
                        A.teacher));
    }
    const YAML::Node hyper = a.Raw("hyper");
    const bool hyper_given = hyper && !hyper.IsNull() && !(hyper.IsMap() && hyper.size() == 0);
    Check(!(A.algo == "plan-scorer" && hyper_given), a.Where(),
          "'hyper' sets a trainer's hyper-parameters; the plan scorer is fitted with the detector.* settings");
    if (hyper && !hyper.IsNull()) {
      Check(hyper.IsMap(), a.Where(), "'hyper' must be a mapping of hyper-parameters (docs/learning.md)");
      A.hyper_yaml = YamlOfNode(hyper);
    }
    // Validated and canonical (every key of the algorithm), so that the stage key and the
    // effective config do not depend on how the user wrote the mapping.
    // dagger fits its network with behaviour cloning's settings.
    // The plan scorer has none.
    const std::string hyper_algo = A.algo == "dagger" ? "bc" : A.algo;
    A.hyper_yaml = A.algo == "plan-scorer"
                       ? "{}"
                       : learn::HyperParamsYaml(
                             hyper_algo, learn::ParseHyperParams(hyper_algo, A.hyper_yaml, a.Where() + ": hyper"));
    schema::ReadYaml(a, A.reward);
    A.reward.threshold = c.detector.threshold;
    ValidateAuxRewardOptions(A.reward, a.Where());
    a.Finish();
  }
  ReadSection(m, "evaluate", c.evaluate, [&](const std::string& where) {
    Check(
        c.evaluate.defense_states == "all" || c.ceiling.enabled, where,
        fmt::format("'defense_states: {}' needs the ceiling stage (ceiling.enabled: true)", c.evaluate.defense_states));
  });
  ReadSection(m, "report", c.report);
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
  schema::WriteYaml(e, c.attack);
  e << YAML::Key << "nominal_draws" << YAML::Value << c.nominal_draws << YAML::EndMap;
  WriteSection(e, "random", c.random);
  WriteSection(e, "bo", c.bo);
  WriteSection(e, "ceiling", c.ceiling);
  WriteSection(e, "features", c.features);
  WriteSection(e, "detector", c.detector);
  const auto& A = c.aux;
  e << YAML::Key << "aux" << YAML::Value << YAML::BeginMap;
  schema::WriteYaml(e, A);
  schema::WriteYaml(e, A.mpc, "mpc_");
  schema::WriteYaml(e, A.library_search, "library_search_");
  e << YAML::Key << "hyper" << YAML::Value << ParseYaml(A.hyper_yaml, "aux.hyper");
  schema::WriteYaml(e, A.reward);
  e << YAML::EndMap;
  WriteSection(e, "evaluate", c.evaluate);
  WriteSection(e, "report", c.report);
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

}  // namespace advshield

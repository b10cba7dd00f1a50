// advshield eps-search: the paper's epsilon selection for the victims of one env.
#include <fmt/format.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "advshield/attack/eps_search.h"
#include "advshield/core/error.h"
#include "advshield/core/parse.h"
#include "advshield/io/files.h"
#include "advshield/rollout/rollout.h"
#include "cli_util.h"
#include "command.h"

namespace advshield::cli {
namespace {

struct EpsFlags {
  EnvFlags env;
  std::string policies;
  std::string filter;
  EpsSearchOptions options;
  std::string out;
};

int RunEpsSearch(const EpsFlags& f) {
  const auto env = MakeEnvFromFlags(f.env);
  const EnvSpec& es = env->Spec();
  const Spec spec = MakeSpecFromFlags(f.env, es);
  const Names names = Split(f.policies, ',');
  std::vector<std::unique_ptr<Policy>> owned;
  std::vector<const Policy*> victims;
  for (const auto& n : names) {
    owned.push_back(ResolvePolicy(n, *env));
    CheckPolicyFits(*owned.back(), es, n);
    victims.push_back(owned.back().get());
  }
  const Names filter = f.filter.empty() ? es.default_filter : Split(f.filter, ',');
  if (!f.out.empty()) EnsureWritableDirectory(f.out);
  const EpsSearchResult r = EpsSearch(*env, victims, spec, filter, f.options);
  fmt::print("{:>10}", "eps");
  for (const auto& n : names) fmt::print("  {:>20}", n.size() > 20 ? n.substr(n.size() - 20) : n);
  fmt::print("\n");
  for (size_t e = 0; e < r.eps_tried.size(); ++e) {
    fmt::print("{:>10.6g}", r.eps_tried[e]);
    for (auto c : r.unsafe[e]) fmt::print("  {:>15}/{:<4}", c, f.options.trials);
    fmt::print("\n");
  }
  if (r.found) {
    fmt::print("selected eps = {:.6g} (every victim has an unsafe rollout in {} trials)\n", r.eps, f.options.trials);
  } else {
    fmt::print("no eps up to {:.6g} makes every victim unsafe; raise --max-eps\n", f.options.max_eps);
  }
  if (!f.out.empty()) {
    nlohmann::json j;
    j["env"] = es.name;
    j["victims"] = names;
    j["filter"] = filter;
    j["eps_tried"] = r.eps_tried;
    j["unsafe"] = r.unsafe;
    j["trials"] = f.options.trials;
    j["seed"] = f.options.seed;
    j["found"] = r.found;
    j["eps"] = r.found ? nlohmann::json(r.eps) : nlohmann::json(nullptr);
    WriteFileAtomic((std::filesystem::path(f.out) / "eps_search.json").string(), j.dump(2) + "\n");
  }
  return r.found ? 0 : 3;
}

RegisterCommand reg(
    "eps-search", "Select the attack radius eps for the victims of one env (paper §4.1)",
    [](CLI::App& app) -> std::function<int()> {
      auto f = std::make_shared<EpsFlags>();
      AddEnvFlags(app, f->env);
      app.add_option("--policies", f->policies, "Victims, comma-separated")->required();
      app.add_option("--filter", f->filter, "Attack dims, comma-separated (default: the env's)");
      app.add_option("--start", f->options.start, "First eps")->capture_default_str();
      app.add_option("--step", f->options.step, "Increment")->capture_default_str();
      app.add_option("--max-eps", f->options.max_eps, "Largest eps tried")->capture_default_str();
      app.add_option("--trials", f->options.trials, "Perturbed initial states per victim and eps")
          ->capture_default_str();
      app.add_option("--horizon", f->options.horizon, "Rollout length (-1 = the env's horizon)")->capture_default_str();
      app.add_option("--threads", f->options.threads, "Worker threads (0 = all cores)")->capture_default_str();
      app.add_option("--seed", f->options.seed, "Seed")->required();
      app.add_option("--out", f->out, "Directory for eps_search.json");
      return [f] { return RunEpsSearch(*f); };
    });

}  // namespace
}  // namespace advshield::cli

// advshield spec check "<spec>" --env E --values name=v,...: robustness of one state.
#include <fmt/format.h>

#include <iostream>

#include "advshield/core/error.h"
#include "advshield/core/parse.h"
#include "cli_util.h"
#include "command.h"

namespace advshield::cli {
namespace {

struct SpecCheckFlags {
  std::string text;
  EnvFlags env;
  std::string values;
  bool json = false;
};

int RunSpecCheck(const SpecCheckFlags& f) {
  const auto env = MakeEnvFromFlags(f.env);
  const EnvSpec& es = env->Spec();
  EnvFlags ef = f.env;
  ef.spec = f.text;
  const Spec spec = MakeSpecFromFlags(ef, es);
  std::vector<double> vars(static_cast<size_t>(es.NumVars()), std::numeric_limits<double>::quiet_NaN());
  std::vector<bool> given(vars.size(), false);
  if (!Trim(f.values).empty()) {
    for (const auto& item : Split(f.values, ',')) {
      const size_t eq = item.find('=');
      if (eq == std::string::npos) ThrowInput("--values item '{}' is not of the form name=value", item);
      const std::string name = Trim(item.substr(0, eq));
      const int i = IndexOf(es.variables, name);
      if (i < 0) {
        std::string known;
        for (const auto& v : es.variables) known += (known.empty() ? "" : ", ") + v;
        ThrowInput("--values: unknown variable '{}' for env '{}'; known variables: {}", name, es.name, known);
      }
      vars[i] = ParseFinite(item.substr(eq + 1), "--values " + name);
      given[i] = true;
    }
  }
  std::string missing;
  for (const auto& name : spec.UsedVariables()) {
    if (!given[IndexOf(es.variables, name)]) missing += (missing.empty() ? "" : ", ") + name;
  }
  if (!missing.empty()) ThrowInput("--values is missing variables the spec uses: {}", missing);
  const double rob = spec.Robustness(vars);
  if (f.json) {
    nlohmann::json j;
    j["spec"] = spec.Text();
    j["robustness"] = JsonNumber(rob);
    j["holds"] = rob > 0.0;
    std::cout << j.dump(2) << "\n";
  } else {
    fmt::print("robustness {:.12g}  ({})\n", rob, rob > 0.0 ? "holds" : "violated");
  }
  return 0;
}

RegisterCommand reg(
    "spec", "Safety specifications: check the robustness of a state", [](CLI::App& app) -> std::function<int()> {
      auto f = std::make_shared<SpecCheckFlags>();
      app.require_subcommand(1);
      CLI::App* check = app.add_subcommand("check", "Robustness L(phi) of a spec at given variable values");
      check->add_option("spec", f->text, "Spec text, or a named spec of the env")->required();
      AddEnvFlags(*check, f->env, /*with_spec=*/false);
      check->add_option("--delta", f->env.delta, "Robustness of a satisfied equality")->capture_default_str();
      check->add_option("--semantics", f->env.semantics, "paper or stl")->capture_default_str();
      check->add_option("--values", f->values, "Variable values as name=value,...");
      check->add_flag("--json", f->json, "Write JSON to stdout");
      return [f] { return RunSpecCheck(*f); };
    });

}  // namespace
}  // namespace advshield::cli

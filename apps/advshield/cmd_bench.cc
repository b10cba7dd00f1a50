// advshield bench: a group of benchmark subcommands (bench_command.h); here `bench bo`, which
// runs the Bayesian optimiser (or random search) on standard test functions over many seeds.
#include <fmt/format.h>

#include <iostream>
#include <map>

#include "advshield/bo/bo.h"
#include "advshield/bo/test_functions.h"
#include "advshield/core/error.h"
#include "advshield/core/parse.h"
#include "advshield/core/stats.h"
#include "advshield/io/json_schema.h"
#include "bench_command.h"
#include "cli_schema.h"
#include "cli_util.h"

namespace advshield::cli {

std::vector<CommandInfo>& BenchCommands() {
  static std::vector<CommandInfo> commands;
  return commands;
}

namespace {

RegisterCommand reg_bench("bench", "Benchmarks (bench bo: Bayesian optimisation on test functions)",
                          [](CLI::App& app) -> std::function<int()> {
                            app.require_subcommand(1);
                            auto runners = std::make_shared<std::map<CLI::App*, std::function<int()>>>();
                            for (auto& c : BenchCommands()) {
                              CLI::App* sub = app.add_subcommand(c.name, c.help);
                              (*runners)[sub] = c.setup(*sub);
                            }
                            return [runners] {
                              for (auto& [sub, run] : *runners) {
                                if (sub->parsed() && run) return run();
                              }
                              ThrowInput("bench needs a subcommand; see advshield bench --help");
                            };
                          });

struct BenchBoFlags {
  std::string function;
  int seeds = 10;
  uint64_t seed_base = 0;
  std::string method = "bo";
  bo::BoOptions bo;  ///< Every BO setting but the kernel (the bo.h schema's flags).
  std::string kernel = "matern52";
  bool json = false;
};

struct Summary {
  double median, q25, q75;
};

Summary Summarize(const std::vector<double>& v) { return {Quantile(v, 0.5), Quantile(v, 0.25), Quantile(v, 0.75)}; }

nlohmann::json SummaryJson(const Summary& s) {
  return {{"median", JsonNumber(s.median)}, {"q25", JsonNumber(s.q25)}, {"q75", JsonNumber(s.q75)}};
}

int RunBenchBo(const BenchBoFlags& f) {
  const auto names = bo::TestFunctionNames();
  if (std::find(names.begin(), names.end(), f.function) == names.end()) {
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    ThrowInput("--function '{}' is not known; use one of {}", f.function, list);
  }
  if (f.method != "bo" && f.method != "turbo" && f.method != "hesbo" && f.method != "random") {
    ThrowInput("--method '{}' is not known; use bo (GP-EI), turbo, hesbo or random", f.method);
  }
  if (f.seeds < 1) ThrowInput("--seeds {} must be at least 1", f.seeds);
  bo::BoOptions o = f.bo;
  o.kernel = bo::ParseKernel(f.kernel);
  const bool random = f.method == "random";
  if (f.method == "turbo" || f.method == "hesbo") o.method = f.method;
  if (!random) {
    bo::CheckBoOptions(o, "flags", FlagSpelling(""));
  } else if (o.n_calls < 1) {
    ThrowInput("--calls {} must be at least 1", o.n_calls);
  }
  const bo::TestFunction t = bo::MakeTestFunction(f.function);
  if (!random) bo::ValidateOptions(t.low, t.high, o);

  const bo::Objective objective = [&t](std::span<const double> x) { return t(x); };
  std::vector<double> best, gap, cpu;
  nlohmann::json runs = nlohmann::json::array();
  int hits = 0;
  if (!f.json) {
    fmt::print("bench bo: {} (d={}, f* = {:.6g}), method {}, {} calls{}, seeds {}..{}\n", t.name, t.dim, t.optimum,
               f.method, o.n_calls, !random ? fmt::format(" ({} initial)", o.n_initial) : "", f.seed_base,
               f.seed_base + f.seeds - 1);
    fmt::print("{:>6} {:>14} {:>12} {:>10}\n", "seed", "best", "gap", "cpu_s");
  }
  for (int s = 0; s < f.seeds; ++s) {
    const uint64_t seed = f.seed_base + static_cast<uint64_t>(s);
    const bo::BoResult r = !random ? bo::Minimize(objective, t.low, t.high, o, seed)
                                   : bo::MinimizeRandom(objective, t.low, t.high, o.n_calls, seed);
    const double b = r.evaluations[r.best].y;
    best.push_back(b);
    gap.push_back(b - t.optimum);
    cpu.push_back(r.cpu_seconds);
    hits += b - t.optimum < 1e-2 ? 1 : 0;
    const Vec& bx = r.evaluations[r.best].x;
    if (f.json) {
      runs.push_back({{"seed", seed},
                      {"best", JsonNumber(b)},
                      {"gap", JsonNumber(b - t.optimum)},
                      {"cpu_seconds", r.cpu_seconds},
                      {"best_index", r.best},
                      {"best_x", JsonArray(std::span<const double>(bx.data(), bx.size()))},
                      {"likelihood_evaluations", r.likelihood_evaluations},
                      {"acquisition_evaluations", r.acquisition_evaluations}});
    } else {
      fmt::print("{:>6} {:>14.8g} {:>12.4e} {:>10.4f}\n", seed, b, b - t.optimum, r.cpu_seconds);
    }
  }
  const Summary sb = Summarize(best), sg = Summarize(gap), sc = Summarize(cpu);
  double total_cpu = 0.0;
  for (double c : cpu) total_cpu += c;
  if (f.json) {
    nlohmann::json j;
    j["function"] = t.name;
    j["dim"] = t.dim;
    j["optimum"] = t.optimum;
    j["method"] = f.method;
    j["calls"] = o.n_calls;
    j["initial"] = o.n_initial;
    j["options"] = schema::ToJson(o);
    j["options"]["kernel"] = f.kernel;
    j["runs"] = runs;
    j["best"] = SummaryJson(sb);
    j["gap"] = SummaryJson(sg);
    j["cpu_seconds"] = SummaryJson(sc);
    j["cpu_seconds_total"] = total_cpu;
    j["within_1e-2"] = hits;
    j["seeds"] = f.seeds;
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  fmt::print("best value : median {:.8g}  [q25 {:.8g}, q75 {:.8g}]\n", sb.median, sb.q25, sb.q75);
  fmt::print("gap to f*  : median {:.4e}  [q25 {:.4e}, q75 {:.4e}]\n", sg.median, sg.q25, sg.q75);
  fmt::print("cpu seconds: median {:.4f}  [q25 {:.4f}, q75 {:.4f}]  total {:.3f}\n", sc.median, sc.q25, sc.q75,
             total_cpu);
  fmt::print("within 1e-2 of f*: {}/{}\n", hits, f.seeds);
  return 0;
}

RegisterBenchCommand reg_bo(
    "bo", "Bayesian optimisation (or random search) on a test function over seeds",
    [](CLI::App& app) -> std::function<int()> {
      auto f = std::make_shared<BenchBoFlags>();
      std::string names;
      for (const auto& n : bo::TestFunctionNames()) names += (names.empty() ? "" : ", ") + n;
      app.add_option("--function", f->function, "Test function (" + names + ")")->required();
      app.add_option("--seeds", f->seeds, "Number of seeds (runs)")->capture_default_str();
      app.add_option("--seed-base", f->seed_base, "First seed; runs use seed-base .. seed-base + seeds - 1")
          ->capture_default_str();
      app.add_option("--method", f->method,
                     "bo (GP-EI, the paper's), turbo (trust-region BO), hesbo (GP-EI in a random embedding) or random")
          ->capture_default_str();
      AddSchemaFlags(app, f->bo, "", "", {"method"});
      app.add_option("--kernel", f->kernel, "matern52, matern32 or rbf")->capture_default_str();
      app.add_flag("--json", f->json, "Write JSON to stdout");
      return [f] { return RunBenchBo(*f); };
    });

}  // namespace
}  // namespace advshield::cli

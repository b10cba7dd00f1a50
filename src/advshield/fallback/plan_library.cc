#include "advshield/fallback/plan_library.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <typeindex>

#include "advshield/ceiling/offset_search.h"
#include "advshield/core/error.h"
#include "advshield/fallback/plant_workers.h"

namespace advshield {

PlanLibrary PlanLibraryOfCeiling(const CeilingResult& c, const std::string& where) {
  if (c.method != "sampling") {
    ThrowInput("{}: a plan library needs a sampling ceiling (its certificates are plans); this one is '{}'", where,
               c.method);
  }
  if (c.obs.rows() != static_cast<Eigen::Index>(c.states.size()) || c.plans.size() != c.states.size()) {
    ThrowInput("{}: the ceiling file has no plans or observations (written before session 16); run the ceiling again",
               where);
  }
  PlanLibrary lib;
  lib.knots = c.settings.value("knots", 4);
  lib.plan_steps = c.settings.value("plan_steps", 60);
  std::vector<Eigen::Index> rows;
  for (size_t s = 0; s < c.states.size(); ++s) {
    if (c.plans[s].size() > 0 && c.states[s].plan_base == 0) rows.push_back(static_cast<Eigen::Index>(s));
  }
  if (rows.empty())
    ThrowInput("{}: the ceiling certifies no state with the victim as the base; no plan to store", where);
  lib.keys.resize(static_cast<Eigen::Index>(rows.size()), c.obs.cols());
  for (size_t i = 0; i < rows.size(); ++i) {
    lib.keys.row(static_cast<Eigen::Index>(i)) = c.obs.row(rows[i]);
    lib.plans.push_back(c.plans[static_cast<size_t>(rows[i])]);
  }
  return lib;
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

class PlanLibraryPolicy final : public Policy {
 public:
  PlanLibraryPolicy(const Env& env, const Spec& spec, std::shared_ptr<const Policy> victim, PlanLibrary lib,
                    const PlanLibraryOptions& o)
      : env_name_(env.Spec().name), spec_(spec), victim_(std::move(victim)), lib_(std::move(lib)), opt_(o) {
    const int m = env.Spec().ActionDim();
    const Box& b = env.Spec().action_bounds;
    low_.resize(m);
    high_.resize(m);
    for (int j = 0; j < m; ++j) {
      low_[j] = b.low[j];
      high_[j] = b.high[j];
    }
    if (lib_.keys.cols() != victim_->ObsDim() || lib_.keys.rows() != static_cast<Eigen::Index>(lib_.plans.size())) {
      ThrowInput("the plan library has {} keys of {} observations for {} plans; the victim observes {}",
                 lib_.keys.rows(), lib_.keys.cols(), lib_.plans.size(), victim_->ObsDim());
    }
    for (const Vec& p : lib_.plans) {
      if (p.size() != static_cast<Eigen::Index>(lib_.knots) * m) {
        ThrowInput("a stored plan has {} offsets; {} knots of {} actions need {}", p.size(), lib_.knots, m,
                   lib_.knots * m);
      }
    }
    if (lib_.knots < 1 || lib_.plan_steps < lib_.knots) {
      ThrowInput("the plan library's plans have {} knots over {} steps; need 1 <= knots <= steps", lib_.knots,
                 lib_.plan_steps);
    }
    if (o.lookahead < lib_.plan_steps) {
      ThrowInput("the plan library's look-ahead of {} steps is shorter than its plans ({} steps); use at least {}",
                 o.lookahead, lib_.plan_steps, lib_.plan_steps);
    }
    const Eigen::RowVectorXd mean = lib_.keys.colwise().mean();
    scale_ = ((lib_.keys.rowwise() - mean).array().square().colwise().mean().sqrt() + 1e-9).inverse().matrix();
  }
  int ObsDim() const override { return victim_->ObsDim(); }
  int ActionDim() const override { return victim_->ActionDim(); }
  std::string Describe() const override {
    return fmt::format(
        "plan library ({} stored plans of {} knots over {} steps around [{}]; at a hand-over the victim, then the {} "
        "nearest, each checked over {} steps, margin {})",
        lib_.plans.size(), lib_.knots, lib_.plan_steps, victim_->Describe(), opt_.neighbours, opt_.lookahead,
        opt_.margin);
  }
  void Act(std::span<const double> obs, std::span<double> action, ActContext& ctx) const override {
    if (ctx.plant == nullptr) {
      ThrowInput(
          "the plan library checks its plans on the state of the env it controls, and this caller gave none; run "
          "it inside advshield's rollouts, attacks or evaluations");
    }
    if (ctx.plant->Spec().name != env_name_) {
      ThrowInput("the plan library was built for env '{}' but controls '{}'", env_name_, ctx.plant->Spec().name);
    }
    Flight* f = Memory(ctx);
    const bool continues =
        f->plan != kNone && ctx.step >= 0 && ctx.step == f->last_step + 1 && ctx.step - f->start_step < lib_.plan_steps;
    if (!continues) {
      f->plan = Choose(obs, ctx);
      f->start_step = ctx.step;
    }
    f->last_step = ctx.step;
    victim_->Act(obs, action, f->victim);
    const int64_t t = ctx.step >= 0 ? ctx.step - f->start_step : 0;
    AddOffsets(f->plan, t, action);
  }

 private:
  static constexpr int kNone = -2;    // no plan chosen yet
  static constexpr int kVictim = -1;  // the victim alone
  struct Flight final : ControllerMemory {
    explicit Flight(const void* owner) : ControllerMemory(owner) {}
    int plan = kNone;
    int64_t start_step = -1, last_step = -2;
    ActContext victim;  // the victim's stream since the choice, as in the look-ahead
  };
  Flight* Memory(ActContext& ctx) const {
    if (ctx.memory == nullptr || ctx.memory->Owner() != this) ctx.memory = std::make_unique<Flight>(this);
    return static_cast<Flight*>(ctx.memory.get());
  }

  // Adds step t's offsets of `plan` (kVictim: none) and clips.
  void AddOffsets(int plan, int64_t t, std::span<double> action) const {
    if (plan < 0 || t >= lib_.plan_steps) return;
    const Vec& p = lib_.plans[static_cast<size_t>(plan)];
    const int m = ActionDim();
    const auto seg = static_cast<Eigen::Index>(t * lib_.knots / lib_.plan_steps);
    for (int j = 0; j < m; ++j) {
      action[static_cast<size_t>(j)] = std::clamp(action[static_cast<size_t>(j)] + p[seg * m + j], low_[j], high_[j]);
    }
  }

  // A worker checks plans with the ceiling's own candidate rollout, on its clone of the plant.
  struct Worker {
    Worker(const Env& plant, const Spec& spec, const Policy* victim, const PlanLibrary& lib)
        : plant_type(typeid(plant)),
          search(plant, spec, {victim}, CheckOptions(lib)),
          order(lib.plans.size()),
          none(Vec::Zero(static_cast<Eigen::Index>(lib.knots) * plant.Spec().ActionDim())) {}
    static SamplingOptions CheckOptions(const PlanLibrary& lib) {
      SamplingOptions o;
      o.samples = 1;
      o.knots = lib.knots;
      o.plan_steps = lib.plan_steps;
      return o;
    }
    std::type_index plant_type;
    OffsetSearch search;
    SimState start;
    std::vector<int> order;
    std::vector<double> distance;
    Vec none;  // the victim alone: zero offsets
  };

  // Score of flying `plan` from w.start for the look-ahead (steps survived + 0.49 x min
  // robustness clamped to [-1, 1]); `robustness` gets the min robustness.
  double LookAhead(Worker& w, int plan, uint64_t victim_seed, double& robustness) const {
    const Vec& offsets = plan < 0 ? w.none : lib_.plans[static_cast<size_t>(plan)];
    return w.search.Fly(w.start, opt_.lookahead, offsets, victim_seed, robustness);
  }

  int Choose(std::span<const double> obs, ActContext& ctx) const {
    Flight* f = static_cast<Flight*>(ctx.memory.get());
    const uint64_t victim_seed = ctx.rng.Next();
    f->victim = ActContext();
    f->victim.rng.Seed(victim_seed);
    std::unique_ptr<Worker> w = Take(*ctx.plant);
    ctx.plant->Save(w->start);
    const auto n = static_cast<Eigen::Index>(lib_.plans.size());
    w->distance.resize(static_cast<size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) {
      double d = 0.0;
      for (Eigen::Index j = 0; j < lib_.keys.cols(); ++j) {
        const double z = (obs[static_cast<size_t>(j)] - lib_.keys(i, j)) * scale_[j];
        d += z * z;
      }
      w->distance[static_cast<size_t>(i)] = d;
    }
    std::iota(w->order.begin(), w->order.end(), 0);
    const auto k = static_cast<ptrdiff_t>(std::min<Eigen::Index>(opt_.neighbours, n));
    std::partial_sort(w->order.begin(), w->order.begin() + k, w->order.end(), [&](int a, int b) {
      const double da = w->distance[static_cast<size_t>(a)], db = w->distance[static_cast<size_t>(b)];
      return da < db || (da == db && a < b);
    });
    int best = kVictim;
    double best_score = -kInf;
    for (ptrdiff_t c = -1; c < k; ++c) {
      const int plan = c < 0 ? kVictim : w->order[static_cast<size_t>(c)];
      double robustness = 0.0;
      const double score = LookAhead(*w, plan, victim_seed, robustness);
      if (robustness > opt_.margin) {
        best = plan;
        break;
      }
      if (score > best_score) {
        best_score = score;
        best = plan;
      }
    }
    Give(std::move(w));
    return best;
  }

  std::unique_ptr<Worker> Take(const Env& plant) const {
    return workers_.Take(plant, [&](const Env& p) { return std::make_unique<Worker>(p, spec_, victim_.get(), lib_); });
  }
  void Give(std::unique_ptr<Worker> w) const { workers_.Give(std::move(w)); }

  std::string env_name_;
  Spec spec_;
  std::shared_ptr<const Policy> victim_;
  PlanLibrary lib_;
  PlanLibraryOptions opt_;
  Vec low_, high_;
  Eigen::RowVectorXd scale_;  // 1 / std of each key dim
  PlantWorkers<Worker> workers_;
};

}  // namespace

std::unique_ptr<Policy> MakePlanLibraryPolicy(const Env& env, const Spec& spec, std::shared_ptr<const Policy> victim,
                                              PlanLibrary library, const PlanLibraryOptions& options) {
  ADVSHIELD_CHECK(victim != nullptr);
  CheckPolicyFits(*victim, env.Spec(), "the plan library's victim");
  if (options.neighbours < 1 || options.lookahead < 1 || !(options.margin > 0.0)) {
    ThrowInput("plan library: neighbours {} and lookahead {} must be >= 1 and margin {} > 0", options.neighbours,
               options.lookahead, options.margin);
  }
  return std::make_unique<PlanLibraryPolicy>(env, spec, std::move(victim), std::move(library), options);
}

}  // namespace advshield

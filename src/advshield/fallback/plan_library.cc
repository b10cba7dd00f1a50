#include "advshield/fallback/plan_library.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <typeindex>

#include "advshield/ceiling/offset_search.h"
#include "advshield/core/error.h"
#include "advshield/core/parallel.h"
#include "advshield/core/rng.h"
#include "advshield/core/timing.h"
#include "advshield/fallback/plant_workers.h"

namespace advshield {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

SamplingOptions CheckOptions(const PlanLibrary& lib) {
  SamplingOptions o;
  o.samples = 1;
  o.knots = lib.knots;
  o.plan_steps = lib.plan_steps;
  return o;
}

// The search at a hand-over where no candidate holds: the ceiling's defaults but for the
// budget, plans of the library's shape.
SamplingOptions SearchOptions(const PlanLibrary& lib, const PlanLibraryOptions& o) {
  SamplingOptions s;
  s.samples = o.search_samples;
  s.iterations = o.search_iterations;
  s.elites = std::clamp(o.search_samples / 4, 1, s.elites);
  s.knots = lib.knots;
  s.plan_steps = lib.plan_steps;
  return s;
}
}  // namespace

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

RescueStates RescueStatesOfCeiling(const CeilingResult& c, const std::string& where) {
  const auto n = static_cast<Eigen::Index>(c.states.size());
  if (c.starts.rows() != n || c.obs.rows() != n || c.starts.cols() == 0) {
    ThrowInput(
        "{}: the plan scorer flies the ceiling's states from their exact starts, and this file has none (written "
        "before session 17); run the ceiling again",
        where);
  }
  RescueStates r;
  r.obs = c.obs;
  r.starts = c.starts;
  int stored = 0;  // PlanLibraryOfCeiling's order
  for (size_t s = 0; s < c.states.size(); ++s) {
    r.windows.push_back(c.states[s].window);
    const bool in_library = s < c.plans.size() && c.plans[s].size() > 0 && c.states[s].plan_base == 0;
    r.library_index.push_back(in_library ? stored++ : -1);
  }
  return r;
}

void AddFlightStates(const CeilingResult& c, const Env& env, const std::vector<int>& steps, RescueStates& states) {
  ADVSHIELD_CHECK(states.windows.size() >= c.states.size() &&
                  c.starts.rows() == static_cast<Eigen::Index>(c.states.size()));
  const std::unique_ptr<Env> local = env.Clone();
  const int m = env.Spec().ActionDim();
  std::vector<double> obs(static_cast<size_t>(env.Spec().ObsDim())), action(static_cast<size_t>(m));
  SimState start, at;
  std::vector<Eigen::RowVectorXd> new_obs, new_starts;
  for (size_t s = 0; s < c.states.size(); ++s) {
    const RowMat& cert = c.certificates[s];
    if (cert.rows() == 0) continue;
    const auto row = static_cast<Eigen::Index>(s);
    start.data.assign(c.starts.row(row).data(), c.starts.row(row).data() + c.starts.cols());
    for (const int t : steps) {
      if (t <= 0 || t >= c.states[s].window || t > cert.rows()) continue;
      local->Restore(start);
      for (int k = 0; k < t; ++k) {
        for (int j = 0; j < m; ++j) action[static_cast<size_t>(j)] = cert(k, j);
        local->Step(action);
      }
      local->Save(at);
      local->Observe(obs);
      new_obs.push_back(Eigen::Map<const Eigen::RowVectorXd>(obs.data(), static_cast<Eigen::Index>(obs.size())));
      new_starts.push_back(
          Eigen::Map<const Eigen::RowVectorXd>(at.data.data(), static_cast<Eigen::Index>(at.data.size())));
      states.windows.push_back(c.states[s].window - t);
      states.library_index.push_back(states.library_index[s]);
    }
  }
  const Eigen::Index n = states.obs.rows(), added = static_cast<Eigen::Index>(new_obs.size());
  states.obs.conservativeResize(n + added, Eigen::NoChange);
  states.starts.conservativeResize(n + added, Eigen::NoChange);
  for (Eigen::Index i = 0; i < added; ++i) {
    states.obs.row(n + i) = new_obs[static_cast<size_t>(i)];
    ADVSHIELD_CHECK(new_starts[static_cast<size_t>(i)].size() == states.starts.cols());
    states.starts.row(n + i) = new_starts[static_cast<size_t>(i)];
  }
}

Eigen::RowVectorXd KeyScale(const PlanLibrary& lib) {
  const Eigen::RowVectorXd mean = lib.keys.colwise().mean();
  return ((lib.keys.rowwise() - mean).array().square().colwise().mean().sqrt() + 1e-9).inverse().matrix();
}

void NearestCandidates(const PlanLibrary& lib, const Eigen::RowVectorXd& scale, std::span<const double> obs,
                       int neighbours, int exclude, std::vector<int>& candidates, std::vector<double>& distance) {
  const auto n = static_cast<int>(lib.plans.size());
  distance.resize(static_cast<size_t>(n));
  candidates.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    double d = 0.0;
    for (Eigen::Index j = 0; j < lib.keys.cols(); ++j) {
      const double z = (obs[static_cast<size_t>(j)] - lib.keys(i, j)) * scale[j];
      d += z * z;
    }
    distance[static_cast<size_t>(i)] = i == exclude ? kInf : d;
  }
  std::iota(candidates.begin(), candidates.end(), 0);
  const int k = std::min(neighbours, exclude >= 0 && exclude < n ? n - 1 : n);
  std::partial_sort(candidates.begin(), candidates.begin() + k, candidates.end(), [&](int a, int b) {
    const double da = distance[static_cast<size_t>(a)], db = distance[static_cast<size_t>(b)];
    return da < db || (da == db && a < b);
  });
  candidates.resize(static_cast<size_t>(k));
  candidates.insert(candidates.begin(), -1);
}

int PlanFeatureDim(const PlanLibrary& lib) {
  const auto plan = lib.plans.empty() ? Eigen::Index{0} : lib.plans.front().size();
  return static_cast<int>(2 * lib.keys.cols() + plan);
}

void PlanFeatures(const PlanLibrary& lib, std::span<const double> obs, int candidate, std::span<double> out) {
  const auto o = static_cast<size_t>(lib.keys.cols());
  ADVSHIELD_CHECK(obs.size() == o && out.size() == static_cast<size_t>(PlanFeatureDim(lib)));
  const Vec* plan = candidate >= 0 ? &lib.plans[static_cast<size_t>(candidate)] : nullptr;
  for (size_t j = 0; j < o; ++j) {
    out[j] = obs[j];
    out[o + j] = plan != nullptr ? lib.keys(candidate, static_cast<Eigen::Index>(j)) - obs[j] : 0.0;
  }
  for (size_t d = 2 * o; d < out.size(); ++d) {
    out[d] = plan != nullptr ? (*plan)[static_cast<Eigen::Index>(d - 2 * o)] : 0.0;
  }
}

PlanRescueData PlanRescuePairs(const Env& env, const Spec& spec, const Policy& victim, const PlanLibrary& lib,
                               const RescueStates& states, int neighbours, uint64_t seed, int threads) {
  const auto n = static_cast<int64_t>(states.windows.size());
  ADVSHIELD_CHECK(states.obs.rows() == n && states.starts.rows() == n &&
                  states.library_index.size() == states.windows.size() && states.obs.cols() == lib.keys.cols());
  if (neighbours < 1) ThrowInput("plan scorer: neighbours {} must be >= 1", neighbours);
  const Stopwatch clock;
  const Eigen::RowVectorXd scale = KeyScale(lib);
  const int dim = PlanFeatureDim(lib);
  const int m = env.Spec().ActionDim();
  const int workers = ResolveThreads(threads);
  std::vector<std::unique_ptr<OffsetSearch>> searches(static_cast<size_t>(workers));
  for (auto& search : searches) {
    search = std::make_unique<OffsetSearch>(env, spec, std::vector<const Policy*>{&victim}, CheckOptions(lib));
  }
  // Per state: its candidates and which held (filled in parallel, gathered in order).
  std::vector<std::vector<int>> candidates(static_cast<size_t>(n));
  std::vector<std::vector<uint8_t>> held(static_cast<size_t>(n));
  std::vector<int64_t> steps(static_cast<size_t>(n), 0);
  const Vec none = Vec::Zero(static_cast<Eigen::Index>(lib.knots) * m);
  ParallelFor(n, workers, [&](int w, int64_t i) {
    const auto s = static_cast<size_t>(i);
    std::vector<double> distance;
    const Eigen::RowVectorXd o = states.obs.row(i);
    NearestCandidates(lib, scale, std::span<const double>(o.data(), static_cast<size_t>(o.size())), neighbours,
                      states.library_index[s], candidates[s], distance);
    SimState start;
    start.data.assign(states.starts.row(i).data(), states.starts.row(i).data() + states.starts.cols());
    const int window = states.windows[s];
    for (const int c : candidates[s]) {
      double robustness = 0.0;
      const double score =
          searches[static_cast<size_t>(w)]->Fly(start, window, c < 0 ? none : lib.plans[static_cast<size_t>(c)],
                                                StreamSeed(seed, static_cast<uint64_t>(i)), robustness);
      held[s].push_back(robustness > 0.0 ? 1 : 0);
      steps[s] += std::min<int64_t>(window, static_cast<int64_t>(std::floor(score)));
    }
  });
  PlanRescueData r;
  r.states = n;
  DetectorDataset& d = r.pairs;
  d.env = env.Spec().name;
  for (int j = 0; j < dim; ++j) d.obs_names.push_back(fmt::format("plan_feature_{}", j));
  int64_t rows = 0;
  for (const auto& c : candidates) rows += static_cast<int64_t>(c.size());
  d.obs.resize(rows, dim);
  int64_t row = 0;
  for (int64_t i = 0; i < n; ++i) {
    const auto s = static_cast<size_t>(i);
    const Eigen::RowVectorXd o = states.obs.row(i);
    bool any = false;
    for (size_t c = 0; c < candidates[s].size(); ++c, ++row) {
      PlanFeatures(lib, std::span<const double>(o.data(), static_cast<size_t>(o.size())), candidates[s][c],
                   std::span<double>(d.obs.row(row).data(), static_cast<size_t>(dim)));
      d.labels.push_back(held[s][c] != 0 ? kPlanHolds : kPlanFails);
      any = any || held[s][c] != 0;
    }
    r.rescued += any ? 1 : 0;
    r.victim_holds += held[s][0];
    r.first_holds += held[s].size() > 1 ? held[s][1] : 0;
    r.env_steps += steps[s];
  }
  r.wall_seconds = clock.WallSeconds();
  return r;
}

namespace {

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
    if (o.lookahead > 0 && o.lookahead < lib_.plan_steps) {
      ThrowInput("the plan library's look-ahead of {} steps is shorter than its plans ({} steps); use at least {}",
                 o.lookahead, lib_.plan_steps, lib_.plan_steps);
    }
    if (o.scorer != nullptr && o.scorer->ObsDim() != PlanFeatureDim(lib_)) {
      ThrowInput("the plan scorer reads {} features; this library's pairs have {} (a scorer of another library?)",
                 o.scorer->ObsDim(), PlanFeatureDim(lib_));
    }
    if (o.lookahead == 0 && o.scorer == nullptr) {
      ThrowInput("the plan library without look-ahead (0 steps) needs a plan scorer to choose with");
    }
    scale_ = KeyScale(lib_);
  }
  int ObsDim() const override { return victim_->ObsDim(); }
  int ActionDim() const override { return victim_->ActionDim(); }
  std::string Describe() const override {
    const std::string order =
        opt_.scorer != nullptr ? "in the order of the plan scorer [" + opt_.scorer->Describe() + "]" : "nearest first";
    const std::string check = opt_.lookahead > 0
                                  ? fmt::format("each checked over {} steps, margin {}", opt_.lookahead, opt_.margin)
                                  : "the first flown unchecked";
    const std::string search = opt_.search_samples > 0
                                   ? fmt::format("; where none holds, a search of {} x {} plans starting from {}",
                                                 opt_.search_samples, opt_.search_iterations,
                                                 opt_.search_start == "both"     ? "the best candidate, then the victim"
                                                 : opt_.search_start == "victim" ? "the victim"
                                                                                 : "the best candidate")
                                   : "";
    return fmt::format(
        "plan library ({} stored plans of {} knots over {} steps around [{}]; {} the victim and the {} "
        "nearest, {}, {}{})",
        lib_.plans.size(), lib_.knots, lib_.plan_steps, victim_->Describe(),
        opt_.replan_every_step ? "at every step (the first step of the choice flown)" : "at a hand-over",
        opt_.neighbours, order,
        check + (opt_.pick_smallest ? ", the holding plan with the smallest offsets flown" : ""), search);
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
    const bool continues = !opt_.replan_every_step && f->plan != kNone && ctx.step >= 0 &&
                           ctx.step == f->last_step + 1 && ctx.step - f->start_step < lib_.plan_steps;
    if (!continues) {
      f->plan = Choose(obs, ctx);
      f->start_step = ctx.step;
    }
    f->last_step = ctx.step;
    victim_->Act(obs, action, f->victim);
    const int64_t t = ctx.step >= 0 ? ctx.step - f->start_step : 0;
    if (f->plan == kSearched) {
      AddOffsets(f->searched, t, action);
    } else if (f->plan >= 0) {
      AddOffsets(lib_.plans[static_cast<size_t>(f->plan)], t, action);
    }
  }

 private:
  static constexpr int kNone = -2;      // no plan chosen yet (-1: the victim alone)
  static constexpr int kSearched = -3;  // the plan of the search at the hand-over (Flight::searched)
  struct Flight final : ControllerMemory {
    explicit Flight(const void* owner) : ControllerMemory(owner) {}
    int plan = kNone;
    int64_t start_step = -1, last_step = -2;
    ActContext victim;  // the victim's stream since the choice, as in the look-ahead
    Vec searched;       // plan kSearched's offsets
  };
  Flight* Memory(ActContext& ctx) const {
    if (ctx.memory == nullptr || ctx.memory->Owner() != this) ctx.memory = std::make_unique<Flight>(this);
    return static_cast<Flight*>(ctx.memory.get());
  }

  // Adds step t's offsets of plan `p` (knots x ActionDim) and clips.
  void AddOffsets(const Vec& p, int64_t t, std::span<double> action) const {
    if (t >= lib_.plan_steps) return;
    const int m = ActionDim();
    const auto seg = static_cast<Eigen::Index>(t * lib_.knots / lib_.plan_steps);
    for (int j = 0; j < m; ++j) {
      action[static_cast<size_t>(j)] = std::clamp(action[static_cast<size_t>(j)] + p[seg * m + j], low_[j], high_[j]);
    }
  }

  // A worker checks plans with the ceiling's own candidate rollout, on its clone of the plant.
  struct Worker {
    Worker(const Env& plant, const Spec& spec, const Policy* victim, const PlanLibrary& lib,
           const PlanLibraryOptions& o)
        : plant_type(typeid(plant)),
          search(plant, spec, {victim}, CheckOptions(lib)),
          features(static_cast<size_t>(PlanFeatureDim(lib))),
          none(Vec::Zero(static_cast<Eigen::Index>(lib.knots) * plant.Spec().ActionDim())) {
      if (o.search_samples > 0) {
        repair = std::make_unique<OffsetSearch>(plant, spec, std::vector<const Policy*>{victim}, SearchOptions(lib, o));
      }
    }
    std::type_index plant_type;
    OffsetSearch search;
    std::unique_ptr<OffsetSearch> repair;  // the search where no candidate holds (search_samples > 0)
    SimState start;
    std::vector<int> candidates;  // the victim (-1), then stored plans
    std::vector<double> distance, score;
    std::vector<size_t> order;
    std::vector<double> features;
    Vec none;  // the victim alone: zero offsets
  };

  // Score of flying `plan` from w.start for the look-ahead (steps survived + 0.49 x min
  // robustness clamped to [-1, 1]); `robustness` gets the min robustness.
  double LookAhead(Worker& w, int plan, int steps, uint64_t victim_seed, double& robustness) const {
    const Vec& offsets = plan < 0 ? w.none : lib_.plans[static_cast<size_t>(plan)];
    return w.search.Fly(w.start, steps, offsets, victim_seed, robustness);
  }

  int Choose(std::span<const double> obs, ActContext& ctx) const {
    Flight* f = static_cast<Flight*>(ctx.memory.get());
    const uint64_t victim_seed = ctx.rng.Next();
    f->victim = ActContext();
    f->victim.rng.Seed(victim_seed);
    std::unique_ptr<Worker> w = Take(*ctx.plant);
    NearestCandidates(lib_, scale_, obs, opt_.neighbours, -1, w->candidates, w->distance);
    const size_t n = w->candidates.size();
    w->order.resize(n);
    std::iota(w->order.begin(), w->order.end(), size_t{0});
    if (opt_.scorer != nullptr) {
      // Most likely to hold first: the scorer's margin is P(fails) - P(holds).
      w->score.resize(n);
      for (size_t c = 0; c < n; ++c) {
        PlanFeatures(lib_, obs, w->candidates[c], w->features);
        w->score[c] = opt_.scorer->Margin(w->features);
      }
      std::sort(w->order.begin(), w->order.end(),
                [&](size_t a, size_t b) { return w->score[a] < w->score[b] || (w->score[a] == w->score[b] && a < b); });
    }
    int best = w->candidates[w->order[0]];
    if (opt_.lookahead > 0) {
      // Not past the episode's end, where the spec need not hold, but never shorter than a plan:
      // a shorter flight would lay the plan's knots over fewer steps (OffsetSearch::Fly).
      const int steps = ctx.steps_left > 0
                            ? static_cast<int>(std::clamp<int64_t>(
                                  ctx.steps_left, std::min(lib_.plan_steps, opt_.lookahead), opt_.lookahead))
                            : opt_.lookahead;
      ctx.plant->Save(w->start);
      double best_score = -kInf, best_size = kInf;
      bool held = false;
      for (const size_t c : w->order) {
        const int plan = w->candidates[c];
        double robustness = 0.0;
        const double score = LookAhead(*w, plan, steps, victim_seed, robustness);
        if (robustness > opt_.margin) {
          // The victim alone has no offsets: nothing smaller can follow it.
          const double size = plan < 0 ? 0.0 : lib_.plans[static_cast<size_t>(plan)].squaredNorm();
          if (!held || size < best_size) {
            best = plan;
            best_size = size;
          }
          held = true;
          if (!opt_.pick_smallest || plan < 0) break;
        } else if (!held && score > best_score) {
          best_score = score;
          best = plan;
        }
      }
      if (!held && w->repair != nullptr) {
        // No candidate holds: search from the plant's state, around the best candidate and/or
        // from the victim alone (no warm start, as the ceiling's search).
        const auto search_from = [&](const Vec* warm) {
          const OffsetSearch::Outcome& o =
              w->repair->Run(w->start, steps, ctx.rng.Next(), victim_seed, opt_.margin, kInf, warm);
          if (o.stopped || o.best_score > best_score) {
            f->searched = o.offsets;
            best = kSearched;
            best_score = o.best_score;
            held = o.stopped;
          }
        };
        if (opt_.search_start != "victim") search_from(best < 0 ? &w->none : &lib_.plans[static_cast<size_t>(best)]);
        if (!held && opt_.search_start != "best") search_from(nullptr);
      }
    }
    Give(std::move(w));
    return best;
  }

  std::unique_ptr<Worker> Take(const Env& plant) const {
    return workers_.Take(plant,
                         [&](const Env& p) { return std::make_unique<Worker>(p, spec_, victim_.get(), lib_, opt_); });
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
  if (options.neighbours < 1 || options.lookahead < 0 || !(options.margin > 0.0)) {
    ThrowInput("plan library: neighbours {} must be >= 1, lookahead {} >= 0 and margin {} > 0", options.neighbours,
               options.lookahead, options.margin);
  }
  if (options.search_samples < 0 || options.search_iterations < 1) {
    ThrowInput("plan library: search samples {} must be >= 0 and search iterations {} >= 1", options.search_samples,
               options.search_iterations);
  }
  if (options.search_start != "best" && options.search_start != "victim" && options.search_start != "both") {
    ThrowInput("plan library: search start '{}' must be one of best, victim, both", options.search_start);
  }
  if (options.search_samples > 0 && options.lookahead == 0) {
    ThrowInput(
        "plan library: a search where no candidate holds needs a look-ahead to check its plans; give a "
        "look-ahead > 0 or no search");
  }
  return std::make_unique<PlanLibraryPolicy>(env, spec, std::move(victim), std::move(library), options);
}

}  // namespace advshield

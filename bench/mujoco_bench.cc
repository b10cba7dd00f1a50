// Throughput of the MuJoCo envs (docs/benchmarks.md "MuJoCo"). Per robot, in one run:
//   raw/<threads>  : the bare simulator, frame_skip x mj_step per env step, replaying the exact
//                    actions and start states of the env+MLP episodes (same visited states);
//   env/<threads>  : advshield::RunEpisodes with the project's MlpPolicy (fixed random weights,
//                    two tanh hidden layers of width 64 or 256) in the loop (Observe, Act,
//                    Step, Variables + spec robustness every step);
//   mlp            : one policy forward alone.
// Benchmark names are KIND/ROBOT:WIDTH[/THREADS].
// Counters: env_steps_per_s (wall clock) and env_steps_per_cpu_s (process CPU time, all
// threads). A summary with the ratios (env/raw, 2 threads/1 thread) is printed at the end.
//   build/bench/mujoco_bench [--benchmark_filter=hopper:64] [--benchmark_repetitions=3]

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <Eigen/Core>
#include <chrono>
#include <cstring>
#include <ctime>
#include <map>
#include <mutex>

#include "advshield/core/parallel.h"
#include "advshield/core/rng.h"
#include "advshield/envs/mujoco/mujoco_env.h"
#include "advshield/envs/registry.h"
#include "advshield/policy/mlp_policy.h"
#include "advshield/policy/policy.h"
#include "advshield/rollout/rollout.h"

namespace advshield {
namespace {

constexpr int kEpisodes = 16;  // per benchmark iteration
constexpr int kSteps = 250;    // env steps per episode
constexpr uint64_t kSeed = 2024;

// The project's own MlpPolicy (the Eigen float forward pass every rollout uses) with fixed
// random weights: obs normalisation, obs -> width -> width -> actions, tanh hidden layers, tanh
// squash to the action bounds. Width 64 is that of every victim and auxiliary policy in zoo/
// and configs/; width 256 is stable-baselines3's SAC default.
std::unique_ptr<MlpPolicy> MakeBenchMlp(const EnvSpec& s, int width) {
  Rng rng(7);
  MlpPolicyData d;
  const int sizes[4] = {s.ObsDim(), width, width, s.ActionDim()};
  for (int k = 0; k < 3; ++k) {
    MatF w(sizes[k + 1], sizes[k]);
    const double r = 1.0 / std::sqrt(static_cast<double>(sizes[k]));
    for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = static_cast<float>(rng.Uniform(-r, r));
    d.weights.push_back(w);
    d.biases.push_back(VecF::Constant(sizes[k + 1], k == 0 ? 0.01f : -0.01f));
    d.activations.push_back(k < 2 ? Activation::kTanh : Activation::kIdentity);
  }
  d.normalize_obs = true;
  d.obs_mean = Vec::Zero(s.ObsDim());
  d.obs_var = Vec::Ones(s.ObsDim());
  d.action_low = s.action_bounds.low;
  d.action_high = s.action_bounds.high;
  d.env = s.name;
  d.algorithm = "manual";
  return std::make_unique<MlpPolicy>(std::move(d));
}

double CpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Replays one recorded episode's actions (single-threaded use in BM_Paired only): the env
// loop without policy cost, on exactly the states the MLP episode visits.
class ReplayPolicy final : public Policy {
 public:
  ReplayPolicy(int obs_dim, int action_dim) : obs_dim_(obs_dim), action_dim_(action_dim) {}
  void Start(const RowMat* actions) {
    actions_ = actions;
    next_ = 0;
  }
  int ObsDim() const override { return obs_dim_; }
  int ActionDim() const override { return action_dim_; }
  std::string Describe() const override { return "replay of recorded actions"; }
  void Act(std::span<const double> /*obs*/, std::span<double> action, ActContext& /*ctx*/) const override {
    const double* a = actions_->row(next_++).data();
    std::copy(a, a + action_dim_, action.begin());
  }

 private:
  int obs_dim_, action_dim_;
  const RowMat* actions_ = nullptr;
  mutable Eigen::Index next_ = 0;
};

double ThreadCpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Everything one robot's benchmarks with one MLP width share: the env, the policy, the spec and
// the recorded episodes (start state and actions) that the raw simulator replays.
struct Robot {
  std::unique_ptr<Env> env;
  std::unique_ptr<MlpPolicy> policy;
  std::unique_ptr<Spec> spec;
  std::vector<EpisodeResult> recorded;
};

// `name` is "ROBOT:WIDTH", e.g. "hopper:64".
Robot& GetRobot(const std::string& name) {
  static std::map<std::string, Robot> robots;
  static std::mutex mu;
  std::lock_guard<std::mutex> lock(mu);
  Robot& r = robots[name];
  if (!r.env) {
    const size_t colon = name.find(':');
    r.env = MakeEnv(name.substr(0, colon));
    const EnvSpec& s = r.env->Spec();
    r.policy = MakeBenchMlp(s, std::stoi(name.substr(colon + 1)));
    r.spec = std::make_unique<Spec>(Spec::Parse(s.default_spec, s.variables));
    BatchOptions o;
    o.episodes = kEpisodes;
    o.seed = kSeed;
    o.threads = 1;
    o.rollout.steps = kSteps;
    o.rollout.record = true;
    r.recorded = RunEpisodes(*r.env, *r.policy, *r.spec, o);
  }
  return r;
}

struct Summary {
  double raw[3] = {0, 0, 0}, env[3] = {0, 0, 0}, raw_cpu[3] = {0, 0, 0}, env_cpu[3] = {0, 0, 0};
  double mlp_us = 0;
  double paired_ratio = 0;                       // env+MLP / raw, CPU time of interleaved episodes
  double raw_us = 0, env_us = 0, policy_us = 0;  // per env step, from BM_Paired
  double thread_cpu_eff = 0, thread_wall = 0, cores1 = 0, cores2 = 0;  // from BM_Threads
  bool replay_exact = true;
};
std::map<std::string, Summary>& Summaries() {
  static std::map<std::string, Summary> s;
  return s;
}

// Raw simulator: replay the recorded episodes with frame_skip x mj_step, one mjData per worker.
void BM_Raw(benchmark::State& state, std::string name) {
  Robot& r = GetRobot(name);
  const auto* mj = dynamic_cast<const MujocoEnv*>(r.env.get());
  const mjModel* m = &mj->Model();
  const int fs = mj->Setup().frame_skip;
  const int threads = static_cast<int>(state.range(0));
  std::vector<mjData*> data(threads);
  for (auto& d : data) d = mj_makeData(m);
  bool exact = true;
  double cpu = 0, steps = 0;
  for (auto _ : state) {
    const double c0 = CpuSeconds();
    ParallelFor(kEpisodes, threads, [&](int worker, int64_t i) {
      mjData* d = data[worker];
      const EpisodeResult& e = r.recorded[static_cast<size_t>(i)];
      const Trajectory& t = *e.trajectory;
      mj_resetData(m, d);
      std::memcpy(d->qpos, t.states.row(0).data(), sizeof(double) * m->nq);
      std::memcpy(d->qvel, t.states.row(0).data() + m->nq, sizeof(double) * m->nv);
      mj_forward(m, d);  // as Reset does, keeping the recorded (normalised) qpos bit for bit
      std::memcpy(d->qpos, t.states.row(0).data(), sizeof(double) * m->nq);
      for (Eigen::Index k = 0; k < t.actions.rows(); ++k) {
        std::memcpy(d->ctrl, t.actions.row(k).data(), sizeof(double) * m->nu);
        for (int j = 0; j < fs; ++j) mj_step(m, d);
      }
      if (std::memcmp(d->qpos, e.final_state.data(), sizeof(double) * m->nq) != 0) exact = false;
    });
    cpu += CpuSeconds() - c0;
    steps += kEpisodes * kSteps;
  }
  for (auto& d : data) mj_deleteData(d);
  Summary& s = Summaries()[name];
  s.replay_exact = s.replay_exact && exact;
  state.counters["env_steps_per_s"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
  state.counters["env_steps_per_cpu_s"] = benchmark::Counter(steps / cpu);
  state.counters["mj_steps_per_s"] = benchmark::Counter(steps * fs, benchmark::Counter::kIsRate);
}

// The env with the MLP in the loop, through RunEpisodes.
void BM_Env(benchmark::State& state, std::string name) {
  Robot& r = GetRobot(name);
  const int threads = static_cast<int>(state.range(0));
  BatchOptions o;
  o.episodes = kEpisodes;
  o.seed = kSeed;
  o.threads = threads;
  o.rollout.steps = kSteps;
  double cpu = 0, steps = 0;
  for (auto _ : state) {
    const double c0 = CpuSeconds();
    auto res = RunEpisodes(*r.env, *r.policy, *r.spec, o);
    benchmark::DoNotOptimize(res.data());
    cpu += CpuSeconds() - c0;
    steps += kEpisodes * kSteps;
  }
  state.counters["env_steps_per_s"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
  state.counters["env_steps_per_cpu_s"] = benchmark::Counter(steps / cpu);
}

// Interleaved on one thread: raw replay of episode i, then the env+MLP episode i, each timed on
// the thread CPU clock. Load drift on a shared machine hits both halves alike, so the ratio
// is the robust number.
void BM_Paired(benchmark::State& state, std::string name) {
  Robot& r = GetRobot(name);
  const auto* mj = dynamic_cast<const MujocoEnv*>(r.env.get());
  const mjModel* m = &mj->Model();
  const int fs = mj->Setup().frame_skip;
  mjData* d = mj_makeData(m);
  auto env = r.env->Clone();
  RolloutWorkspace work(r.env->Spec());
  RolloutOptions ro;
  ro.steps = kSteps;
  ReplayPolicy replay(r.env->Spec().ObsDim(), r.env->Spec().ActionDim());
  double t_raw = 0, t_env = 0, t_replay = 0;
  for (auto _ : state) {
    for (int i = 0; i < kEpisodes; ++i) {
      const Trajectory& t = *r.recorded[static_cast<size_t>(i)].trajectory;
      double c0 = ThreadCpuSeconds();
      mj_resetData(m, d);
      std::memcpy(d->qpos, t.states.row(0).data(), sizeof(double) * m->nq);
      std::memcpy(d->qvel, t.states.row(0).data() + m->nq, sizeof(double) * m->nv);
      mj_forward(m, d);
      std::memcpy(d->qpos, t.states.row(0).data(), sizeof(double) * m->nq);
      for (Eigen::Index k = 0; k < t.actions.rows(); ++k) {
        std::memcpy(d->ctrl, t.actions.row(k).data(), sizeof(double) * m->nu);
        for (int j = 0; j < fs; ++j) mj_step(m, d);
      }
      double c1 = ThreadCpuSeconds();
      env->Reset(StreamSeed(kSeed, static_cast<uint64_t>(i)));
      ActContext ctx;
      ctx.rng.Seed(StreamSeed(kSeed + 1, static_cast<uint64_t>(i)));
      const EpisodeResult e = RunEpisode(*env, *r.policy, *r.spec, ro, ctx, work);
      benchmark::DoNotOptimize(e.ret);
      double c2 = ThreadCpuSeconds();
      env->Reset(StreamSeed(kSeed, static_cast<uint64_t>(i)));
      replay.Start(&t.actions);
      const EpisodeResult e2 = RunEpisode(*env, replay, *r.spec, ro, ctx, work);
      benchmark::DoNotOptimize(e2.ret);
      double c3 = ThreadCpuSeconds();
      t_raw += c1 - c0;
      t_env += c2 - c1;
      t_replay += c3 - c2;
    }
  }
  mj_deleteData(d);
  const double steps = static_cast<double>(state.iterations()) * kEpisodes * kSteps;
  state.counters["raw_steps_per_cpu_s"] = benchmark::Counter(steps / t_raw);
  state.counters["env_steps_per_cpu_s"] = benchmark::Counter(steps / t_env);
  state.counters["env_over_raw"] = benchmark::Counter(t_raw / t_env);
  state.counters["env_us"] = benchmark::Counter(1e6 * (t_replay - t_raw) / steps);     // env overhead per step
  state.counters["policy_us"] = benchmark::Counter(1e6 * (t_env - t_replay) / steps);  // MLP + its obs/act copies
  state.counters["raw_us"] = benchmark::Counter(1e6 * t_raw / steps);
}

// Interleaved RunEpisodes with 1 and 2 threads. Reports the wall-clock speed-up, the CPU
// efficiency (env steps per CPU-second with 2 threads over that with 1) and the cores the
// process actually got; 2 x efficiency is the speed-up on two idle cores.
void BM_Threads(benchmark::State& state, std::string name) {
  Robot& r = GetRobot(name);
  BatchOptions o;
  o.episodes = kEpisodes;
  o.seed = kSeed;
  o.rollout.steps = kSteps;
  double wall[3] = {0, 0, 0}, cpu[3] = {0, 0, 0};
  for (auto _ : state) {
    for (int threads : {1, 2}) {
      o.threads = threads;
      const double c0 = CpuSeconds();
      const auto w0 = std::chrono::steady_clock::now();
      auto res = RunEpisodes(*r.env, *r.policy, *r.spec, o);
      benchmark::DoNotOptimize(res.data());
      wall[threads] += std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
      cpu[threads] += CpuSeconds() - c0;
    }
  }
  state.counters["speedup_wall"] = benchmark::Counter(wall[1] / wall[2]);
  state.counters["cpu_efficiency"] = benchmark::Counter(cpu[1] / cpu[2]);
  state.counters["cores_1t"] = benchmark::Counter(cpu[1] / wall[1]);
  state.counters["cores_2t"] = benchmark::Counter(cpu[2] / wall[2]);
}

void BM_Mlp(benchmark::State& state, std::string name) {
  Robot& r = GetRobot(name);
  std::vector<double> obs(r.env->Spec().ObsDim(), 0.1), act(r.env->Spec().ActionDim());
  ActContext ctx;
  for (auto _ : state) {
    r.policy->Act(obs, act, ctx);
    benchmark::DoNotOptimize(act.data());
    obs[0] += 1e-6;
  }
}

// Captures wall-clock rates (Google Benchmark computes kIsRate counters after the run).
class SummaryReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      // With --benchmark_repetitions the median aggregate (reported after the repetitions)
      // is the one that stays.
      if (run.run_type == Run::RT_Aggregate && run.aggregate_name != "median") continue;
      const std::string n = run.run_name.str();  // without the aggregate suffix
      const size_t a = n.find('/');
      if (a == std::string::npos) continue;
      const std::string kind = n.substr(0, a);
      const size_t b = n.find('/', a + 1);
      const std::string robot = n.substr(a + 1, b == std::string::npos ? std::string::npos : b - a - 1);
      Summary& s = Summaries()[robot];
      auto counter = [&run](const char* key) {
        auto it = run.counters.find(key);
        return it == run.counters.end() ? 0.0 : static_cast<double>(it->second);
      };
      if (kind == "mlp") s.mlp_us = run.GetAdjustedCPUTime();  // in the run's unit, us
      if (kind == "paired") {
        s.paired_ratio = counter("env_over_raw");
        s.raw_us = counter("raw_us");
        s.env_us = counter("env_us");
        s.policy_us = counter("policy_us");
      }
      if (kind == "threads") {
        s.thread_cpu_eff = counter("cpu_efficiency");
        s.thread_wall = counter("speedup_wall");
        s.cores1 = counter("cores_1t");
        s.cores2 = counter("cores_2t");
      }
      if (b != std::string::npos) {
        const int threads = std::stoi(n.substr(b + 1));
        if (kind == "raw") {
          s.raw[threads] = counter("env_steps_per_s");
          s.raw_cpu[threads] = counter("env_steps_per_cpu_s");
        }
        if (kind == "env") {
          s.env[threads] = counter("env_steps_per_s");
          s.env_cpu[threads] = counter("env_steps_per_cpu_s");
        }
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

}  // namespace
}  // namespace advshield

int main(int argc, char** argv) {
  using namespace advshield;
  for (const char* robot : {"hopper", "half-cheetah", "ant", "humanoid"}) {
    for (int width : {64, 256}) {
      const std::string n = fmt::format("{}:{}", robot, width);
      benchmark::RegisterBenchmark(("raw/" + n).c_str(), BM_Raw, n)
          ->Arg(1)
          ->Arg(2)
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark(("env/" + n).c_str(), BM_Env, n)
          ->Arg(1)
          ->Arg(2)
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark(("paired/" + n).c_str(), BM_Paired, n)->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark(("threads/" + n).c_str(), BM_Threads, n)->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark(("mlp/" + n).c_str(), BM_Mlp, n)->Unit(benchmark::kMicrosecond);
    }
  }
  benchmark::Initialize(&argc, argv);
  SummaryReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  // CPU-normalised numbers are what an idle machine gives: the wall clock on a shared box
  // measures the scheduler's share (with autogroup scheduling a busy neighbour session caps a
  // process at its share whatever its thread count), the CPU clock measures the work.
  fmt::print("\nMuJoCo summary: env steps per CPU-second (per wall-second in brackets)\n");
  fmt::print("{:<17} {:>18} {:>18} {:>8} {:>8} {:>7} {:>18} {:>10} {:>9} {:>9} {:>7}\n", "robot:width", "raw, 1 thread",
             "env+MLP, 1 thread", "env/raw", "paired", "MLP us", "env+MLP, 2 thr", "cores 1/2", "2t/1t", "(wall)",
             "replay");
  for (const auto& [robot, s] : Summaries()) {
    if (s.raw_cpu[1] == 0 || s.env_cpu[1] == 0) continue;
    fmt::print(
        "{:<17} {:>8.0f} [{:>7.0f}] {:>8.0f} [{:>7.0f}] {:>7.1f}% {:>7.1f}% {:>7.2f} {:>8.0f} [{:>7.0f}] "
        "{:>4.2f}/{:<4.2f} {:>8.2f}x {:>8.2f}x {:>7}\n",
        robot, s.raw_cpu[1], s.raw[1], s.env_cpu[1], s.env[1], 100.0 * s.env_cpu[1] / s.raw_cpu[1],
        100.0 * s.paired_ratio, s.mlp_us, s.env_cpu[2], s.env[2], s.cores1, s.cores2, 2.0 * s.thread_cpu_eff,
        s.thread_wall, s.replay_exact ? "exact" : "DIFFERS");
  }
  fmt::print(
      "\nPer env step (interleaved, thread CPU clock): simulator | env overhead (obs, reward, variables, "
      "spec, rollout loop) | policy\n");
  for (const auto& [robot, s] : Summaries()) {
    if (s.raw_us > 0)
      fmt::print("{:<17} {:8.2f} us | {:6.2f} us | {:6.2f} us\n", robot, s.raw_us, s.env_us, s.policy_us);
  }
  fmt::print(
      "env/raw = ratio of the separate runs; paired = ratio of interleaved raw/env episodes (thread CPU "
      "clock), the robust one on a loaded machine.\n");
  fmt::print(
      "threads/*: 2t/1t = 2 x (env steps per CPU-second with 2 threads) / (with 1 thread), interleaved: the "
      "speed-up on two idle cores; (wall) = measured wall-clock speed-up on this machine; cores 1/2 = "
      "CPU-seconds per wall-second the process got with 1 and 2 threads.\n");
  benchmark::Shutdown();
  return 0;
}

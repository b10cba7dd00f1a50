// The training loop (docs/learning.md): checkpoints, resume, the learning curve; the
// algorithms are in on_policy.cc and off_policy.cc, their shared parts in trainer.h.
//
// Reproducibility: network initialisation uses torch::manual_seed(seed); every other random
// draw comes from an advshield Rng seeded by a counter (env step, gradient step, rollout
// iteration, episode), so a run restored from a checkpoint continues exactly as if it had
// never stopped, and nothing depends on libtorch's generator state.
#include "advshield/learn/train.h"

#include <dlfcn.h>
#include <link.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include "advshield/core/cluster.h"
#include "advshield/io/files.h"
#include "advshield/learn/imitation.h"
#include "advshield/learn/trainer.h"

namespace advshield::learn {
using namespace detail;  // NOLINT(google-build-using-namespace): this file drives the trainers
namespace {

void WriteCurve(const std::string& path, const std::vector<CurvePoint>& curve) {
  std::string out = "steps,episodes,gradient_steps,mean_return,wall_seconds\n";
  for (const auto& p : curve) {
    out +=
        fmt::format("{},{},{},{:.9g},{:.3f}\n", p.steps, p.episodes, p.gradient_steps, p.mean_return, p.wall_seconds);
  }
  WriteFileAtomic(path, out);
}

int AlgoIndex(const std::string& algo) {
  const auto& a = Algorithms();
  return static_cast<int>(std::find(a.begin(), a.end(), algo) - a.begin());
}

}  // namespace

TrainResult Train(const Env& env, const HyperParams& hp, const TrainOptions& opt) {
  const auto& algos = Algorithms();
  if (std::find(algos.begin(), algos.end(), opt.algo) == algos.end()) {
    ThrowInput("unknown algorithm '{}'; use one of: ppo, a2c, trpo, ddpg, td3, sac, bc", opt.algo);
  }
  if (opt.out.empty()) ThrowInput("training needs an output file (--out FILE.policy)");
  if (opt.steps < 1) ThrowInput("--steps {} must be at least 1", opt.steps);
  if (opt.algo == "bc") return CloneTeacher(env, hp, opt);
  if (opt.teacher != nullptr) ThrowInput("a teacher (--teacher) is only for --algo bc, not {}", opt.algo);
  UseOneThread();
  torch::manual_seed(opt.seed);
  const std::string ckpt = opt.checkpoint.empty() ? opt.out + ".ckpt" : opt.checkpoint;
  const std::string curve_path = opt.curve.empty() ? opt.out + ".curve.csv" : opt.curve;
  const bool on_policy = opt.algo == "ppo" || opt.algo == "a2c" || opt.algo == "trpo";
  for (const std::string& f : {opt.out, ckpt, curve_path}) {
    const std::filesystem::path parent = std::filesystem::path(f).parent_path();
    std::error_code ec;
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
    if (ec) ThrowInput("cannot create directory '{}' for '{}': {}", parent.string(), f, ec.message());
  }

  Runner runner(env, hp, opt.seed);
  const int n = runner.ObsDim(), m = runner.ActionDim();
  std::unique_ptr<Algorithm> algo;
  if (on_policy) {
    algo = MakeOnPolicy(opt.algo, hp, n, m, opt.seed);
  } else {
    algo = MakeOffPolicy(opt.algo, hp, n, m, opt.seed);
  }
  if (opt.init_policy != nullptr && !opt.resume) {
    const MlpPolicyData& init = *opt.init_policy;
    CheckInitPolicy(init, n, m, env.Spec().name, hp.normalize_obs);
    algo->InitActor(init);
    if (hp.normalize_obs)
      runner.SetObsStats(init.obs_mean, init.obs_var, static_cast<double>(std::max<int64_t>(init.training_steps, 1)));
  }
  const int64_t log_every = hp.log_interval > 0 ? hp.log_interval : (on_policy ? hp.n_steps : 1000);
  const int64_t ckpt_every = hp.checkpoint_interval > 0 ? hp.checkpoint_interval : 10 * log_every;

  TrainResult res;
  double wall_before = 0.0;
  if (opt.resume) {
    if (!std::filesystem::exists(ckpt)) ThrowInput("--resume: checkpoint '{}' does not exist", ckpt);
    torch::serialize::InputArchive a;
    try {
      a.load_from(ckpt);
    } catch (const std::exception&) {
      ThrowInput("cannot read checkpoint '{}' (corrupt or not a checkpoint)", ckpt);
    }
    const torch::Tensor meta = ReadTensor(a, "meta");
    if (meta[0].item<int64_t>() != AlgoIndex(opt.algo) || meta[1].item<int64_t>() != static_cast<int64_t>(opt.seed) ||
        meta[2].item<int64_t>() != n || meta[3].item<int64_t>() != m) {
      ThrowInput(
          "checkpoint '{}' was written by --algo {} --seed {} on an env with {} obs / {} actions; resume with the same "
          "settings",
          ckpt, algos[static_cast<size_t>(meta[0].item<int64_t>())], meta[1].item<int64_t>(), meta[2].item<int64_t>(),
          meta[3].item<int64_t>());
    }
    runner.Load(a);
    algo->Load(a);
    torch::Tensor c = ReadTensor(a, "curve");
    for (int64_t i = 0; i < c.size(0); ++i) {
      CurvePoint p;
      p.steps = static_cast<int64_t>(c[i][0].item<double>());
      p.episodes = static_cast<int64_t>(c[i][1].item<double>());
      p.gradient_steps = static_cast<int64_t>(c[i][2].item<double>());
      p.mean_return = c[i][3].item<double>();
      p.wall_seconds = c[i][4].item<double>();
      res.curve.push_back(p);
    }
    wall_before = ReadTensor(a, "wall").item<double>();
  }

  res.start_steps = runner.Steps();
  res.start_gradient_steps = algo->GradientSteps();
  const auto t0 = Clock::now();
  auto wall = [&] { return wall_before + std::chrono::duration<double>(Clock::now() - t0).count(); };
  auto make_policy = [&] {
    MlpPolicyData d;
    algo->Export(d);
    d.normalize_obs = hp.normalize_obs;
    d.obs_mean = runner.ObsStats().mean;
    d.obs_var = runner.ObsStats().var;
    d.obs_epsilon = kObsEpsilon;
    d.obs_clip = kObsClip;
    d.action_low = runner.ActionMid() - runner.ActionHalf();
    d.action_high = runner.ActionMid() + runner.ActionHalf();
    d.env = env.Spec().name;
    d.algorithm = opt.algo;
    d.seed = opt.seed;
    d.training_steps = runner.Steps();
    return d;
  };
  int checkpoints = 0;
  auto checkpoint = [&] {
    torch::serialize::OutputArchive a;
    a.write("meta", torch::tensor({static_cast<int64_t>(AlgoIndex(opt.algo)), static_cast<int64_t>(opt.seed),
                                   static_cast<int64_t>(n), static_cast<int64_t>(m)},
                                  torch::kInt64));
    runner.Save(a);
    algo->Save(a);
    torch::Tensor c = torch::zeros({static_cast<int64_t>(res.curve.size()), 5}, torch::kFloat64);
    for (size_t i = 0; i < res.curve.size(); ++i) {
      const auto& p = res.curve[i];
      const int64_t r = static_cast<int64_t>(i);
      c[r][0] = static_cast<double>(p.steps);
      c[r][1] = static_cast<double>(p.episodes);
      c[r][2] = static_cast<double>(p.gradient_steps);
      c[r][3] = p.mean_return;
      c[r][4] = p.wall_seconds;
    }
    a.write("curve", c);
    a.write("wall", torch::tensor(wall(), torch::kFloat64));
    if (cluster::IsRoot()) {                      // rank 0 alone writes (core/cluster.h)
      const std::string tmp = TempPathFor(ckpt);  // the atomic-write protocol of io/files.h
      a.save_to(tmp);
      CommitTemp(tmp, ckpt);
    }
    SaveMlpPolicy(opt.out, make_policy());
    ++checkpoints;
    if (opt.after_checkpoint) opt.after_checkpoint(checkpoints);
  };

  int64_t next_log = (runner.Steps() / log_every + 1) * log_every;
  int64_t next_ckpt = (runner.Steps() / ckpt_every + 1) * ckpt_every;
  while (runner.Steps() < opt.steps) {
    algo->Iterate(runner);
    const bool done = runner.Steps() >= opt.steps;
    if (runner.Steps() >= next_log || done) {
      CurvePoint p{runner.Steps(), runner.Episodes(), runner.MeanRecentReturn(), wall(), algo->GradientSteps()};
      res.curve.push_back(p);
      WriteCurve(curve_path, res.curve);
      if (opt.on_log) opt.on_log(p);
      while (next_log <= runner.Steps()) next_log += log_every;
    }
    if (runner.Steps() >= next_ckpt || done) {
      checkpoint();
      while (next_ckpt <= runner.Steps()) next_ckpt += ckpt_every;
    }
  }
  res.policy = make_policy();
  res.steps = runner.Steps();
  res.episodes = runner.Episodes();
  res.gradient_steps = algo->GradientSteps();
  res.wall_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return res;
}

std::string LoadedBlas() {
  std::string found = "unknown";
  dl_iterate_phdr(
      [](struct dl_phdr_info* info, size_t, void* data) {
        auto* out = static_cast<std::string*>(data);
        const std::string name = info->dlpi_name ? info->dlpi_name : "";
        if (name.find("openblas") != std::string::npos) {
          *out = "openblas";
        } else if (name.find("libblas.so") != std::string::npos && *out != "openblas") {
          std::error_code ec;
          const std::string real = std::filesystem::canonical(name, ec).string();
          *out = real.find("openblas") != std::string::npos ? "openblas" : "reference";
        }
        return 0;
      },
      &found);
  return found;
}

}  // namespace advshield::learn

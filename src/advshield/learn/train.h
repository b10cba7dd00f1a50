// Training of MLP policies with PPO, A2C, TRPO, DDPG, TD3 and SAC (docs/learning.md). This header
// does not include libtorch, so the CLI can use it cheaply.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "advshield/envs/env.h"
#include "advshield/policy/mlp_policy.h"

namespace advshield::learn {

/// The accepted algorithm names.
const std::vector<std::string>& Algorithms();

/// Hyper-parameters of every algorithm (each uses a subset; docs/learning.md lists the
/// defaults per algorithm, close to rl-baselines3-zoo's / stable-baselines3's).
struct HyperParams {
  // Networks.
  std::vector<int> hidden = {64, 64};  ///< Hidden widths of actor and critic.
  std::string activation = "tanh";     ///< tanh | relu.
  // Common.
  double gamma = 0.99;          ///< Discount.
  double learning_rate = 3e-4;  ///< Adam (RMSprop for A2C) step size.
  int batch_size = 64;          ///< Minibatch (on-policy) or replay batch (off-policy).
  bool normalize_obs = false;   ///< Running mean/var observation normalisation.
  // On-policy (PPO, A2C).
  int n_steps = 2048;  ///< Env steps per rollout.
  int n_epochs = 10;   ///< Passes over each rollout (PPO).
  double gae_lambda = 0.95;
  double clip_range = 0.2;     ///< PPO ratio clip.
  double clip_range_vf = 0.0;  ///< PPO value clip; 0 = off.
  double ent_coef = 0.0;       ///< Entropy bonus (PPO/A2C); SAC: fixed temperature if !auto_entropy.
  double vf_coef = 0.5;
  double max_grad_norm = 0.5;  ///< Global gradient-norm clip; 0 = off.
  bool normalize_advantage = true;
  bool normalize_reward = false;  ///< Scale rewards by the std of the discounted return.
  double log_std_init = 0.0;      ///< Initial log std of the Gaussian policy.
  bool ortho_init = true;         ///< Orthogonal init (gains sqrt 2 hidden, 0.01 policy out, 1 value out), zero biases.
  std::string optimizer = "adam";  ///< adam | rmsprop (A2C's default).
  double rms_alpha = 0.99;         ///< RMSprop smoothing.
  double optimizer_eps = 1e-8;     ///< Adam/RMSprop epsilon.
  // TRPO (the critic uses learning_rate and batch_size; docs/learning.md "TRPO").
  double target_kl = 0.01;                    ///< Bound on the mean KL(new || old) of a policy step.
  double cg_damping = 0.1;                    ///< Damping of the Fisher-vector product.
  int cg_max_steps = 15;                      ///< Conjugate-gradient iterations.
  double line_search_shrinking_factor = 0.8;  ///< Step scale per rejected line-search trial.
  int line_search_max_iter = 10;              ///< Line-search trials.
  int n_critic_updates = 10;                  ///< Critic epochs (minibatches of batch_size) per rollout.
  // Off-policy (DDPG, TD3, SAC).
  int64_t buffer_size = 1000000;
  int64_t learning_starts = 100;     ///< Uniform random actions before this many steps.
  double tau = 0.005;                ///< Polyak factor of the target networks.
  int train_freq = 1;                ///< Env steps between updates.
  int gradient_steps = 1;            ///< Gradient steps per update.
  double action_noise = 0.1;         ///< Gaussian exploration std in normalised units (DDPG/TD3).
  int policy_delay = 2;              ///< Critic updates per actor update (TD3).
  double target_policy_noise = 0.2;  ///< TD3 smoothing std.
  double target_noise_clip = 0.5;    ///< TD3 smoothing clip.
  bool auto_entropy = true;          ///< SAC: learn the temperature.
  double ent_coef_init = 1.0;        ///< SAC: initial temperature when auto_entropy.
  double target_entropy = 0.0;       ///< SAC target entropy; 0 = -action_dim.
  // Logging and checkpoints.
  int64_t log_interval = 0;         ///< Env steps between curve rows; 0 = n_steps (on-policy) or 1000.
  int64_t checkpoint_interval = 0;  ///< Env steps between checkpoints; 0 = 10 log intervals.
};

/// Defaults for `algo` (InputError for an unknown name).
HyperParams DefaultHyperParams(const std::string& algo);
/// The YAML keys `algo` accepts.
std::vector<std::string> HyperParamKeys(const std::string& algo);
/// Defaults for `algo` overridden by the YAML mapping in `path` (empty: defaults). Strict:
/// unknown keys, keys of another algorithm and badly typed values throw InputError naming
/// the file and key.
HyperParams LoadHyperParams(const std::string& algo, const std::string& path);
/// Same from YAML text (`where` names it in errors).
HyperParams ParseHyperParams(const std::string& algo, const std::string& yaml_text, const std::string& where);
/// The effective parameters as YAML (the keys of `algo` only).
std::string HyperParamsYaml(const std::string& algo, const HyperParams& hp);

/// One row of the learning curve.
struct CurvePoint {
  int64_t steps = 0;
  int64_t episodes = 0;
  double mean_return = 0.0;  ///< Mean undiscounted return of the last 10 finished episodes (NaN if none).
  double wall_seconds = 0.0;
  int64_t gradient_steps = 0;
};

struct TrainOptions {
  std::string algo = "ppo";
  int64_t steps = 100000;  ///< Env steps in total (including earlier runs when resuming).
  uint64_t seed = 0;
  std::string out;         ///< Output .policy file (required).
  std::string checkpoint;  ///< Checkpoint path; empty = out + ".ckpt".
  std::string curve;       ///< Learning-curve CSV; empty = out + ".curve.csv".
  bool resume = false;     ///< Continue from the checkpoint.
  /// Called after each checkpoint (and the policy file) is written, with the number written
  /// so far (a test or tool hook: the CLI's --abort-after-checkpoints exits the process here).
  std::function<void(int checkpoints)> after_checkpoint;
  /// Warm start (the RL algorithms, and DAgger's student): the actor starts as this policy
  /// instead of random weights. Its layer sizes and activations must be those of hp, its squash
  /// the algorithm's ("clip" for ppo, a2c, trpo; "tanh" for ddpg, td3, sac; either for dagger)
  /// and its normalize_obs that of hp; with normalization its statistics are the starting ones.
  const MlpPolicyData* init_policy = nullptr;
  /// Algorithm "bc" only: the controller to clone (see imitation.h).
  const Policy* teacher = nullptr;
  std::function<void(const CurvePoint&)> on_log;  ///< Called for every curve row.
};

struct TrainResult {
  MlpPolicyData policy;
  std::vector<CurvePoint> curve;
  int64_t steps = 0;        ///< Env steps in total.
  int64_t start_steps = 0;  ///< Env steps already done when this process started (resume).
  int64_t episodes = 0;
  int64_t gradient_steps = 0;
  int64_t start_gradient_steps = 0;  ///< Gradient steps already done when this process started.
  double wall_seconds = 0.0;         ///< Training time of this process (excludes resumed parts).
  double validation_mse = 0.0;       ///< bc only: lowest validation error (normalised action units).
};

/// Trains on copies of `env` (seeded resets) and writes out, checkpoint and curve files.
/// Uses one intra-op libtorch thread; the same seed and options give the same curve.
TrainResult Train(const Env& env, const HyperParams& hp, const TrainOptions& options);

/// Name of the BLAS libtorch uses ("openblas", "reference" or "unknown"); for a warning.
std::string LoadedBlas();

}  // namespace advshield::learn

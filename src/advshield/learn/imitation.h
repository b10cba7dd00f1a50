// Behaviour cloning: an MLP learns a teacher controller's actions (docs/learning.md), e.g. to
// start PPO from the F16's LQR instead of from random weights.
#pragma once

#include <functional>
#include <memory>
#include <span>

#include "advshield/learn/train.h"

namespace advshield::learn {

/// Clones `options.teacher`, which must be set. Data: episodes from seeded resets of `env`
/// until options.steps env steps, executing the teacher's action plus Gaussian noise of std
/// hp.action_noise (normalised action units, so the data covers the states just off the
/// teacher's trajectories) and labelling every state with the teacher's clean action in
/// normalised units, clipped to [-1, 1]. With hp.normalize_obs the observation statistics
/// are those of the data. Fit: hp.hidden / hp.activation network, Adam at hp.learning_rate,
/// hp.n_epochs passes of minibatches of hp.batch_size over 90% of the data, mean squared
/// error; the epoch with the lowest error on the other 10% is kept. Writes options.out and
/// a curve CSV (epoch, train_mse, validation_mse); the policy's output squash is "clip", as
/// PPO's, so that `TrainOptions::init_policy` can start PPO or A2C from it.
TrainResult CloneTeacher(const Env& env, const HyperParams& hp, const TrainOptions& options);

/// DAgger (Ross, Gordon, Bagnell 2011) for a fallback network: round r collects options.steps
/// env steps driven by `driver(student of round r - 1)` (nullptr in round 0; without a driver
/// the teacher drives round 0 and the student later rounds), plus hp.action_noise, labels the
/// visited observations for which `label_here` is true (all when empty) with the teacher's
/// action, and refits the student on the data of every round so far, as CloneTeacher fits:
/// from random weights, or from options.init_policy (its layers, observation statistics and
/// squash; epoch 0 of the curve). Episodes are collected in parallel batches of a fixed size;
/// every policy draws from its episode's own stream, so the result does not depend on
/// `threads`. The policy file records algorithm "dagger"; the curve has a row per round and
/// epoch with the number of labelled states. After every round but the last the labels, the
/// curve and the student are checkpointed (options.checkpoint, default out + ".ckpt", and
/// the student beside it); with options.resume a run continues after the last finished
/// round and ends with the same files as an uninterrupted one. The checkpoint is removed
/// at the end.
struct DaggerOptions {
  int rounds = 3;
  std::function<std::shared_ptr<const Policy>(std::shared_ptr<const Policy> student)> driver;
  /// Whether to label the observation; ctx is the episode's, with the step set (a shield's
  /// flight limit counts in it: ShieldPolicy::FallbackFlies).
  std::function<bool(std::span<const double> obs, ActContext& ctx)> label_here;
  /// The caller's promise that round 0's driver acts as the teacher wherever label_here is
  /// true (a shield whose detector is label_here and whose fallback is the teacher): the label
  /// is then applied as the action, which saves a second teacher call per labelled state.
  bool teacher_acts_when_labelled_in_round0 = false;
  int threads = 1;  ///< Collection workers (0 = all cores); results do not depend on it.
  /// Called after each batch of episodes with the env steps it added (progress display); on
  /// resuming, once with the steps of the rounds already done.
  std::function<void(int64_t steps)> on_steps;
  /// Called after the checkpoint of each round but the last is written, with the rounds done.
  std::function<void(int rounds_done)> on_checkpoint;
};
TrainResult DistillDagger(const Env& env, const HyperParams& hp, const TrainOptions& options,
                          const DaggerOptions& dagger);

}  // namespace advshield::learn

#include "advshield/shield/shield_policy.h"

#include <fmt/format.h>

#include "advshield/core/error.h"

namespace advshield {

ShieldPolicy::ShieldPolicy(std::shared_ptr<const Policy> victim, std::shared_ptr<const Policy> aux,
                           std::shared_ptr<const Detector> detector, double threshold, int flight_steps)
    : victim_(std::move(victim)),
      aux_(std::move(aux)),
      detector_(std::move(detector)),
      threshold_(threshold),
      flight_steps_(flight_steps) {
  ADVSHIELD_CHECK(victim_ && aux_ && detector_);
  if (!std::isfinite(threshold_)) ThrowInput("shield threshold C = {} must be finite", threshold_);
  if (flight_steps_ < 0) ThrowInput("shield flight limit {} must be >= 0 steps (0 = no limit)", flight_steps_);
  if (aux_->ObsDim() != victim_->ObsDim() || aux_->ActionDim() != victim_->ActionDim()) {
    ThrowInput(
        "shield: the auxiliary policy has obs/action dims {}/{} but the victim has {}/{}; train the "
        "auxiliary policy on the victim's env",
        aux_->ObsDim(), aux_->ActionDim(), victim_->ObsDim(), victim_->ActionDim());
  }
  if (detector_->ObsDim() != victim_->ObsDim()) {
    ThrowInput("shield: the detector reads {} observations but the victim's env has {}; train the detector on this env",
               detector_->ObsDim(), victim_->ObsDim());
  }
}

std::string ShieldPolicy::Describe() const {
  return fmt::format("shield(C = {:.6g}{}, detector = [{}], victim = [{}], aux = [{}])", threshold_,
                     flight_steps_ > 0 ? fmt::format(", aux flies <= {} steps per hand-over", flight_steps_) : "",
                     detector_->Describe(), victim_->Describe(), aux_->Describe());
}

bool ShieldPolicy::FallbackFlies(std::span<const double> obs, ActContext& ctx) const {
  if (!detector_->Fires(obs, threshold_)) return false;
  if (flight_steps_ == 0) return true;
  ADVSHIELD_CHECK(ctx.step >= 0);                                              // every episode loop sets it
  if (ctx.step != ctx.shield_run_last) {                                       // the step's first call
    if (ctx.step != ctx.shield_run_last + 1) ctx.shield_run_start = ctx.step;  // a new hand-over
    ctx.shield_run_last = ctx.step;
  }
  return ctx.step - ctx.shield_run_start < flight_steps_;
}

void ShieldPolicy::Act(std::span<const double> obs, std::span<double> action, ActContext& ctx) const {
  if (FallbackFlies(obs, ctx)) {
    ++ctx.interventions;
    aux_->Act(obs, action, ctx);
  } else {
    victim_->Act(obs, action, ctx);
  }
}

void ShieldPolicy::ActBatch(const Mat& obs, Mat& actions, std::span<ActContext* const> contexts) const {
  ADVSHIELD_CHECK(obs.rows() == ObsDim() && static_cast<Eigen::Index>(contexts.size()) == obs.cols());
  // Local scratch: one call per lockstep step, whose cost is the batched policy's; reentrant,
  // so a shield may guard a shield.
  std::vector<Eigen::Index> columns[2];  // [0] the victim's, [1] the auxiliary policy's
  std::vector<ActContext*> part_contexts;
  Mat part_obs, part_actions;
  actions.resize(ActionDim(), obs.cols());
  for (Eigen::Index j = 0; j < obs.cols(); ++j) {
    const bool fires =
        FallbackFlies(std::span<const double>(obs.col(j).data(), obs.rows()), *contexts[static_cast<size_t>(j)]);
    if (fires) ++contexts[static_cast<size_t>(j)]->interventions;
    columns[fires ? 1 : 0].push_back(j);
  }
  for (int side = 0; side < 2; ++side) {
    const std::vector<Eigen::Index>& cols = columns[side];
    const Policy& p = side == 0 ? *victim_ : *aux_;
    if (cols.empty()) continue;
    if (!p.BatchesAcrossEpisodes()) {  // one Act per column, as in Act(): the same actions
      for (const Eigen::Index j : cols) {
        p.Act(std::span<const double>(obs.col(j).data(), obs.rows()),
              std::span<double>(actions.col(j).data(), actions.rows()), *contexts[static_cast<size_t>(j)]);
      }
      continue;
    }
    const auto k = static_cast<Eigen::Index>(cols.size());
    part_obs.resize(obs.rows(), k);
    part_contexts.clear();
    for (Eigen::Index c = 0; c < k; ++c) {
      part_obs.col(c) = obs.col(cols[static_cast<size_t>(c)]);
      part_contexts.push_back(contexts[static_cast<size_t>(cols[static_cast<size_t>(c)])]);
    }
    p.ActBatch(part_obs, part_actions, part_contexts);
    for (Eigen::Index c = 0; c < k; ++c) actions.col(cols[static_cast<size_t>(c)]) = part_actions.col(c);
  }
}

std::unique_ptr<ShieldPolicy> ShieldPolicy::WithThreshold(double threshold) const {
  return std::make_unique<ShieldPolicy>(victim_, aux_, detector_, threshold, flight_steps_);
}

}  // namespace advshield

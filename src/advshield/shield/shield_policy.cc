#include "advshield/shield/shield_policy.h"

#include <fmt/format.h>

#include "advshield/core/error.h"

namespace advshield {

ShieldPolicy::ShieldPolicy(std::shared_ptr<const Policy> victim, std::shared_ptr<const Policy> aux,
                           std::shared_ptr<const Detector> detector, double threshold)
    : victim_(std::move(victim)), aux_(std::move(aux)), detector_(std::move(detector)), threshold_(threshold) {
  ADVSHIELD_CHECK(victim_ && aux_ && detector_);
  if (!std::isfinite(threshold_)) ThrowInput("shield threshold C = {} must be finite", threshold_);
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
  return fmt::format("shield(C = {:.6g}, detector = [{}], victim = [{}], aux = [{}])", threshold_,
                     detector_->Describe(), victim_->Describe(), aux_->Describe());
}

void ShieldPolicy::Act(std::span<const double> obs, std::span<double> action, ActContext& ctx) const {
  if (detector_->Fires(obs, threshold_)) {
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
    const bool fires = detector_->Fires(std::span<const double>(obs.col(j).data(), obs.rows()), threshold_);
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
  return std::make_unique<ShieldPolicy>(victim_, aux_, detector_, threshold);
}

}  // namespace advshield

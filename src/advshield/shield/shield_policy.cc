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

std::unique_ptr<ShieldPolicy> ShieldPolicy::WithThreshold(double threshold) const {
  return std::make_unique<ShieldPolicy>(victim_, aux_, detector_, threshold);
}

}  // namespace advshield

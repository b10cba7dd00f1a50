// The shield (paper Algorithm 1, docs/pipeline.md "Shield"): at every step the detector looks
// at the observation; if it fires (S_safe <= S_unsafe + C) the auxiliary policy acts,
// otherwise the victim. It is an ordinary Policy, so every attack and evaluation runs
// against it unchanged; interventions are counted in ActContext::interventions.
#pragma once

#include <memory>

#include "advshield/policy/policy.h"
#include "advshield/shield/detector.h"

namespace advshield {

class ShieldPolicy final : public Policy {
 public:
  /// victim and aux must have the detector's obs dim and equal action dims (InputError).
  ShieldPolicy(std::shared_ptr<const Policy> victim, std::shared_ptr<const Policy> aux,
               std::shared_ptr<const Detector> detector, double threshold);
  int ObsDim() const override { return victim_->ObsDim(); }
  int ActionDim() const override { return victim_->ActionDim(); }
  std::string Describe() const override;
  void Act(std::span<const double> obs, std::span<double> action, ActContext& ctx) const override;

  double Threshold() const { return threshold_; }
  const Policy& Victim() const { return *victim_; }
  const Policy& Aux() const { return *aux_; }
  const Detector& GetDetector() const { return *detector_; }
  /// The same shield with another threshold C (shares the policies and the detector).
  std::unique_ptr<ShieldPolicy> WithThreshold(double threshold) const;

 private:
  std::shared_ptr<const Policy> victim_, aux_;
  std::shared_ptr<const Detector> detector_;
  double threshold_;
};

}  // namespace advshield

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
  /// flight_steps > 0 limits each hand-over: of an unbroken run of steps on which the detector
  /// fires, the auxiliary policy flies the first flight_steps and the victim the rest (the
  /// episode loop must set ActContext::step); 0 = the auxiliary policy flies every such step.
  ShieldPolicy(std::shared_ptr<const Policy> victim, std::shared_ptr<const Policy> aux,
               std::shared_ptr<const Detector> detector, double threshold, int flight_steps = 0);
  int ObsDim() const override { return victim_->ObsDim(); }
  int ActionDim() const override { return victim_->ActionDim(); }
  std::string Describe() const override;
  void Act(std::span<const double> obs, std::span<double> action, ActContext& ctx) const override;
  /// Act() of every column: the detector scores each; the victim's columns go to one victim
  /// ActBatch call and the auxiliary policy's to one aux ActBatch call when that policy
  /// batches across episodes, else to one Act() each (each column with its own context, which
  /// counts the intervention).
  void ActBatch(const Mat& obs, Mat& actions, std::span<ActContext* const> contexts) const override;
  /// When the victim or the auxiliary policy batches: then evaluations step the shield's
  /// episodes together, and a Python victim is called once per step, not once per episode.
  bool BatchesAcrossEpisodes() const override {
    return victim_->BatchesAcrossEpisodes() || aux_->BatchesAcrossEpisodes();
  }

  /// Whether the auxiliary policy flies this step: the detector fires, within the flight limit
  /// (which it counts in ctx; calls at the same step give the same answer).
  bool FallbackFlies(std::span<const double> obs, ActContext& ctx) const;
  double Threshold() const { return threshold_; }
  int FlightSteps() const { return flight_steps_; }
  const Policy& Victim() const { return *victim_; }
  const Policy& Aux() const { return *aux_; }
  const Detector& GetDetector() const { return *detector_; }
  /// The same shield with another threshold C (shares the policies, the detector and the flight limit).
  std::unique_ptr<ShieldPolicy> WithThreshold(double threshold) const;

 private:
  std::shared_ptr<const Policy> victim_, aux_;
  std::shared_ptr<const Detector> detector_;
  double threshold_;
  int flight_steps_;
};

}  // namespace advshield

// Uniform replay buffer for the off-policy algorithms (plain C++, float storage).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "advshield/core/error.h"
#include "advshield/core/rng.h"

namespace advshield::learn {

/// Ring buffer of transitions (obs, action, reward, next_obs, terminated); once full the
/// oldest transition is overwritten. Rows are stored contiguously (row-major).
class ReplayBuffer {
 public:
  ReplayBuffer(int obs_dim, int action_dim, int64_t capacity)
      : obs_dim_(obs_dim), action_dim_(action_dim), capacity_(capacity) {
    ADVSHIELD_CHECK(capacity > 0 && obs_dim > 0 && action_dim > 0);
  }
  /// Appends one transition (obs and next_obs: obs_dim, action: action_dim).
  void Add(std::span<const double> obs, std::span<const double> action, double reward, std::span<const double> next_obs,
           bool terminated) {
    if (static_cast<int64_t>(reward_.size()) < capacity_) {
      obs_.resize(obs_.size() + static_cast<size_t>(obs_dim_));
      next_obs_.resize(next_obs_.size() + static_cast<size_t>(obs_dim_));
      action_.resize(action_.size() + static_cast<size_t>(action_dim_));
      reward_.push_back(0.0f);
      terminated_.push_back(0.0f);
    }
    const size_t i = static_cast<size_t>(pos_);
    for (int k = 0; k < obs_dim_; ++k) {
      obs_[i * obs_dim_ + k] = static_cast<float>(obs[k]);
      next_obs_[i * obs_dim_ + k] = static_cast<float>(next_obs[k]);
    }
    for (int k = 0; k < action_dim_; ++k) action_[i * action_dim_ + k] = static_cast<float>(action[k]);
    reward_[i] = static_cast<float>(reward);
    terminated_[i] = terminated ? 1.0f : 0.0f;
    pos_ = (pos_ + 1) % capacity_;
  }
  /// Number of stored transitions.
  int64_t Size() const { return static_cast<int64_t>(reward_.size()); }
  /// Fills `idx` with `batch` indices drawn uniformly with replacement from [0, Size()) (it
  /// reuses idx's storage: no allocation once it has held `batch`).
  void SampleIndices(int batch, Rng& rng, std::vector<int64_t>& idx) const {
    ADVSHIELD_CHECK(Size() > 0);
    idx.resize(static_cast<size_t>(batch));
    for (auto& i : idx) i = static_cast<int64_t>(rng.Below(static_cast<uint64_t>(Size())));
  }
  int ObsDim() const { return obs_dim_; }
  int ActionDim() const { return action_dim_; }
  int64_t Capacity() const { return capacity_; }
  int64_t Position() const { return pos_; }
  /// Raw storage (row-major, Size() rows), for batching and checkpoints.
  std::vector<float>& Obs() { return obs_; }
  std::vector<float>& NextObs() { return next_obs_; }
  std::vector<float>& Actions() { return action_; }
  std::vector<float>& Rewards() { return reward_; }
  std::vector<float>& Terminated() { return terminated_; }
  const std::vector<float>& Obs() const { return obs_; }
  const std::vector<float>& NextObs() const { return next_obs_; }
  const std::vector<float>& Actions() const { return action_; }
  const std::vector<float>& Rewards() const { return reward_; }
  const std::vector<float>& Terminated() const { return terminated_; }
  /// Restores the write position after the storage was refilled from a checkpoint.
  void SetPosition(int64_t pos) { pos_ = pos; }

 private:
  int obs_dim_, action_dim_;
  int64_t capacity_;
  int64_t pos_ = 0;
  std::vector<float> obs_, next_obs_, action_, reward_, terminated_;
};

}  // namespace advshield::learn

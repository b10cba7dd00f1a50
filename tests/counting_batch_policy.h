// A test policy that batches across episodes (like a batched Python callable) around a
// deterministic one, counting how it is called.
#pragma once

#include <atomic>
#include <thread>

#include "advshield/core/error.h"
#include "advshield/policy/policy.h"

namespace advshield::testing {

/// Wraps a deterministic policy; counts the batched calls and the widest batch.
class CountingBatchPolicy final : public Policy {
 public:
  CountingBatchPolicy(const Policy& inner, bool batches) : inner_(inner), batches_(batches) {}
  int ObsDim() const override { return inner_.ObsDim(); }
  int ActionDim() const override { return inner_.ActionDim(); }
  std::string Describe() const override { return inner_.Describe(); }
  bool BatchesAcrossEpisodes() const override { return batches_; }
  void Act(std::span<const double> obs, std::span<double> action, ActContext& ctx) const override {
    single_calls++;
    inner_.Act(obs, action, ctx);
  }
  void ActBatch(const Mat& obs, Mat& actions, std::span<ActContext* const> contexts) const override {
    if (++batch_calls == fail_at_batch) ThrowInput("the test policy fails at batch {}", fail_at_batch);
    if (std::this_thread::get_id() != owner_) called_off_thread = true;
    int64_t w = widest.load();
    while (obs.cols() > w && !widest.compare_exchange_weak(w, obs.cols())) {
    }
    actions.resize(ActionDim(), obs.cols());
    for (Eigen::Index j = 0; j < obs.cols(); ++j) {
      inner_.Act(std::span<const double>(obs.col(j).data(), static_cast<size_t>(obs.rows())),
                 std::span<double>(actions.col(j).data(), static_cast<size_t>(actions.rows())),
                 *contexts[static_cast<size_t>(j)]);
    }
  }
  mutable std::atomic<int64_t> single_calls{0}, batch_calls{0}, widest{0};
  mutable std::atomic<bool> called_off_thread{false};
  int64_t fail_at_batch = -1;  ///< ActBatch throws InputError at this call (1-based; -1 = never).

 private:
  std::thread::id owner_ = std::this_thread::get_id();
  const Policy& inner_;
  bool batches_;
};

}  // namespace advshield::testing

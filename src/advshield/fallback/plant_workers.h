// Scratch of a model-based fallback (the sampling MPC, the plan library): each concurrent
// call plans on its own copy of the plant, and the copies are kept for later calls.
#pragma once

#include <memory>
#include <mutex>
#include <typeindex>
#include <typeinfo>
#include <vector>

#include "advshield/envs/env.h"

namespace advshield {

/// A pool of workers, one per concurrent caller and plant type (a wrapped env, such as the
/// training system of the auxiliary policy, needs copies of its own type). `Worker` has a
/// member `std::type_index plant_type`. Thread-safe; no allocation once every thread has one.
template <class Worker>
class PlantWorkers {
 public:
  /// A free worker for `plant`'s type, or `make(plant)`'s.
  template <class Make>
  std::unique_ptr<Worker> Take(const Env& plant, const Make& make) const {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      for (auto it = free_.begin(); it != free_.end(); ++it) {
        if ((*it)->plant_type == std::type_index(typeid(plant))) {
          std::unique_ptr<Worker> w = std::move(*it);
          free_.erase(it);
          return w;
        }
      }
    }
    return make(plant);
  }
  /// Returns a worker for later calls.
  void Give(std::unique_ptr<Worker> w) const {
    const std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(std::move(w));
  }

 private:
  mutable std::mutex mutex_;
  mutable std::vector<std::unique_ptr<Worker>> free_;
};

}  // namespace advshield

// Multi-layer perceptron policies with a hand-written float Eigen forward pass, and the
// versioned ".policy" file format that stores them (docs/policy-format.md).
//
// Pipeline of Act(o) (o: ObsDim doubles, a: ActionDim doubles):
//   z = clip((o - obs_mean) / sqrt(obs_var + obs_epsilon), -obs_clip, obs_clip)  (if normalised)
//   h_0 = z,  h_{k+1} = act_k(W_k h_k + b_k)       (W_k: out_k x in_k, float)
//   y = h_L;  a = squash(y) mapped from [-1, 1] to [action_low, action_high]
// where squash is tanh ("tanh"), clip to [-1, 1] ("clip") or nothing at all ("none": a = y).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "advshield/policy/packed_dense.h"
#include "advshield/policy/policy.h"

namespace advshield {

class Env;

/// Element-wise activation of one layer.
enum class Activation { kIdentity, kTanh, kRelu };
/// How the last layer's output becomes an action.
enum class OutputSquash { kNone, kClip, kTanh };

/// Name used in files and configs: "identity", "tanh", "relu".
std::string ActivationName(Activation a);
/// Parses an activation name; throws InputError naming `what` and the accepted names.
Activation ParseActivation(const std::string& name, const std::string& what);
/// Name used in files: "none", "clip", "tanh".
std::string OutputSquashName(OutputSquash s);
/// Parses an output squash name; throws InputError naming `what` and the accepted names.
OutputSquash ParseOutputSquash(const std::string& name, const std::string& what);

/// Everything a ".policy" file holds: the network, its normalisation and scaling, and
/// where it came from.
struct MlpPolicyData {
  std::vector<MatF> weights;            ///< Layer k: out_k x in_k (in_0 = obs dim, out_L = action dim).
  std::vector<VecF> biases;             ///< Layer k: out_k.
  std::vector<Activation> activations;  ///< One per layer (the last one usually identity).
  bool normalize_obs = false;           ///< Apply the frozen running mean/var below.
  Vec obs_mean;                         ///< Obs dim (used when normalize_obs).
  Vec obs_var;                          ///< Obs dim, >= 0 (used when normalize_obs).
  double obs_epsilon = 1e-8;            ///< Added to obs_var before the square root.
  double obs_clip = 10.0;               ///< Normalised obs are clipped to [-obs_clip, obs_clip].
  OutputSquash squash = OutputSquash::kTanh;
  Vec action_low;   ///< Action dim; the image of -1 (unused for "none").
  Vec action_high;  ///< Action dim; the image of +1 (unused for "none").
  // Provenance.
  std::string env;             ///< Env registry name the policy was trained on.
  std::string algorithm;       ///< "ppo", "sac", ... or "manual".
  uint64_t seed = 0;           ///< Training seed.
  int64_t training_steps = 0;  ///< Env steps of training.

  int ObsDim() const { return weights.empty() ? 0 : static_cast<int>(weights.front().cols()); }
  int ActionDim() const { return weights.empty() ? 0 : static_cast<int>(weights.back().rows()); }
  /// Throws InputError (prefixed with `where`) if sizes are inconsistent or values non-finite.
  void Validate(const std::string& where) const;
};

/// A deterministic MLP controller. Act() is const, thread-safe and allocation-free after the
/// first call on a thread (per-thread scratch buffers).
class MlpPolicy final : public Policy {
 public:
  /// Validates `data` (InputError on inconsistency).
  explicit MlpPolicy(MlpPolicyData data);
  int ObsDim() const override { return data_.ObsDim(); }
  int ActionDim() const override { return data_.ActionDim(); }
  std::string Describe() const override;
  void Act(std::span<const double> obs, std::span<double> action, ActContext& ctx) const override;
  /// Whole-batch forward pass with matrix-matrix products (obs: ObsDim x n).
  void ActBatch(const Mat& obs, Mat& actions, std::span<ActContext* const> contexts) const override;

  /// The float forward pass on already-normalised inputs without squashing: `in` is
  /// ObsDim x n, returns ActionDim x n (the raw last-layer output y). For tests/benchmarks.
  MatF ForwardRaw(const MatF& in) const;
  const MlpPolicyData& Data() const { return data_; }

 private:
  MlpPolicyData data_;
  std::vector<PackedDense> layers_;  // data_.weights/biases laid out for Act
  VecF mean_f_, inv_std_f_;          // normalisation in float
  VecF mid_f_, half_f_;              // action = mid + half * squash(y)
  int max_width_ = 0;
};

/// Current version of the ".policy" format written by SaveMlpPolicy.
inline constexpr int64_t kPolicyFormatVersion = 1;

/// Writes `data` to `path` (HDF5, docs/policy-format.md) atomically (temp file + rename).
/// Throws InputError if the file cannot be written.
void SaveMlpPolicy(const std::string& path, const MlpPolicyData& data);
/// Reads a ".policy" file; throws InputError naming the file and what is wrong.
MlpPolicyData ReadMlpPolicy(const std::string& path);
/// Reads a ".policy" file and checks it against `env` (name, obs and action dims).
std::unique_ptr<MlpPolicy> LoadMlpPolicy(const std::string& path, const Env& env);

}  // namespace advshield

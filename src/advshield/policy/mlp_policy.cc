#include "advshield/policy/mlp_policy.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "advshield/core/error.h"

namespace advshield {

std::string ActivationName(Activation a) {
  switch (a) {
    case Activation::kIdentity:
      return "identity";
    case Activation::kTanh:
      return "tanh";
    case Activation::kRelu:
      return "relu";
  }
  return "identity";
}

Activation ParseActivation(const std::string& name, const std::string& what) {
  if (name == "identity" || name == "linear") return Activation::kIdentity;
  if (name == "tanh") return Activation::kTanh;
  if (name == "relu") return Activation::kRelu;
  ThrowInput("{}: unknown activation '{}'; accepted: tanh, relu, identity", what, name);
}

std::string OutputSquashName(OutputSquash s) {
  switch (s) {
    case OutputSquash::kNone:
      return "none";
    case OutputSquash::kClip:
      return "clip";
    case OutputSquash::kTanh:
      return "tanh";
  }
  return "none";
}

OutputSquash ParseOutputSquash(const std::string& name, const std::string& what) {
  if (name == "none") return OutputSquash::kNone;
  if (name == "clip") return OutputSquash::kClip;
  if (name == "tanh") return OutputSquash::kTanh;
  ThrowInput("{}: unknown output squash '{}'; accepted: tanh, clip, none", what, name);
}

void MlpPolicyData::Validate(const std::string& where) const {
  const size_t L = weights.size();
  if (L == 0) ThrowInput("{}: the network has no layers", where);
  if (biases.size() != L || activations.size() != L) {
    ThrowInput("{}: {} weight matrices but {} bias vectors and {} activations", where, L, biases.size(),
               activations.size());
  }
  for (size_t k = 0; k < L; ++k) {
    if (weights[k].rows() == 0 || weights[k].cols() == 0)
      ThrowInput("{}: layer {} has an empty weight matrix", where, k);
    if (biases[k].size() != weights[k].rows()) {
      ThrowInput("{}: layer {} bias has {} entries but its weight has {} rows", where, k, biases[k].size(),
                 weights[k].rows());
    }
    if (k > 0 && weights[k].cols() != weights[k - 1].rows()) {
      ThrowInput("{}: layer {} takes {} inputs but layer {} gives {} outputs", where, k, weights[k].cols(), k - 1,
                 weights[k - 1].rows());
    }
    if (!weights[k].allFinite() || !biases[k].allFinite()) ThrowInput("{}: layer {} has non-finite weights", where, k);
  }
  const int n = ObsDim(), m = ActionDim();
  if (normalize_obs) {
    if (obs_mean.size() != n || obs_var.size() != n) {
      ThrowInput("{}: obs_mean/obs_var have {}/{} entries but the network takes {} observations", where,
                 obs_mean.size(), obs_var.size(), n);
    }
    if (!obs_mean.allFinite() || !obs_var.allFinite() || (obs_var.array() < 0.0).any()) {
      ThrowInput("{}: obs_mean/obs_var must be finite with obs_var >= 0", where);
    }
    if (!(obs_epsilon >= 0.0) || !(obs_clip > 0.0)) {
      ThrowInput("{}: obs_epsilon {} must be >= 0 and obs_clip {} > 0", where, obs_epsilon, obs_clip);
    }
  }
  if (squash != OutputSquash::kNone) {
    if (action_low.size() != m || action_high.size() != m) {
      ThrowInput("{}: action_low/action_high have {}/{} entries but the network outputs {} actions", where,
                 action_low.size(), action_high.size(), m);
    }
    if (!action_low.allFinite() || !action_high.allFinite() || (action_high.array() < action_low.array()).any()) {
      ThrowInput("{}: action scaling needs finite action_low <= action_high", where);
    }
  }
}

MlpPolicy::MlpPolicy(MlpPolicyData data) : data_(std::move(data)) {
  data_.Validate("MLP policy");
  const int n = data_.ObsDim(), m = data_.ActionDim();
  if (data_.normalize_obs) {
    mean_f_ = data_.obs_mean.cast<float>();
    inv_std_f_ = (data_.obs_var.array() + data_.obs_epsilon).sqrt().inverse().cast<float>().matrix();
  } else {
    mean_f_ = VecF::Zero(n);
    inv_std_f_ = VecF::Ones(n);
  }
  if (data_.squash != OutputSquash::kNone) {
    mid_f_ = (0.5 * (data_.action_high + data_.action_low)).cast<float>();
    half_f_ = (0.5 * (data_.action_high - data_.action_low)).cast<float>();
  } else {
    mid_f_ = VecF::Zero(m);
    half_f_ = VecF::Ones(m);
  }
  max_width_ = n;
  for (size_t k = 0; k < data_.weights.size(); ++k) {
    layers_.emplace_back(data_.weights[k], data_.biases[k]);
    max_width_ = std::max(max_width_, layers_.back().Rows());
  }
}

std::string MlpPolicy::Describe() const {
  std::string arch = std::to_string(ObsDim());
  for (size_t k = 0; k < data_.weights.size(); ++k) {
    arch += fmt::format("-{}", data_.weights[k].rows());
    if (data_.activations[k] != Activation::kIdentity) arch += ActivationName(data_.activations[k]);
  }
  return fmt::format("mlp {} ({}, output {}, {} on {}, {} steps, seed {})", arch,
                     data_.normalize_obs ? "obs normalised" : "raw obs", OutputSquashName(data_.squash),
                     data_.algorithm.empty() ? "?" : data_.algorithm, data_.env.empty() ? "?" : data_.env,
                     data_.training_steps, data_.seed);
}

namespace {

template <typename Derived>
void ApplyActivation(Eigen::MatrixBase<Derived>& x, Activation a) {
  switch (a) {
    case Activation::kIdentity:
      break;
    case Activation::kTanh:
      x.derived().array() = x.derived().array().tanh();
      break;
    case Activation::kRelu:
      x.derived().array() = x.derived().array().max(0.0f);
      break;
  }
}

struct Scratch {
  std::vector<float> a, b;
};

Scratch& ThreadScratch(int width) {
  thread_local Scratch s;
  if (static_cast<int>(s.a.size()) < width) {
    s.a.resize(static_cast<size_t>(width));
    s.b.resize(static_cast<size_t>(width));
  }
  return s;
}

}  // namespace

void MlpPolicy::Act(std::span<const double> obs, std::span<double> action, ActContext&) const {
  const int n = ObsDim(), m = ActionDim();
  ADVSHIELD_CHECK(static_cast<int>(obs.size()) == n && static_cast<int>(action.size()) == m);
  Scratch& s = ThreadScratch(max_width_);
  float* in = s.a.data();
  float* out = s.b.data();
  const float clip = static_cast<float>(data_.obs_clip);
  for (int i = 0; i < n; ++i) {
    float z = (static_cast<float>(obs[i]) - mean_f_[i]) * inv_std_f_[i];
    if (data_.normalize_obs) z = std::clamp(z, -clip, clip);
    in[i] = z;
  }
  for (size_t k = 0; k < layers_.size(); ++k) {
    layers_[k].Apply(in, out);
    Eigen::Map<VecF> y(out, layers_[k].Rows());
    ApplyActivation(y, data_.activations[k]);
    std::swap(in, out);
  }
  for (int j = 0; j < m; ++j) {
    float y = in[j];
    switch (data_.squash) {
      case OutputSquash::kNone:
        break;
      case OutputSquash::kClip:
        y = std::clamp(y, -1.0f, 1.0f);
        break;
      case OutputSquash::kTanh:
        y = std::tanh(y);
        break;
    }
    action[j] = static_cast<double>(mid_f_[j] + half_f_[j] * y);
  }
}

MatF MlpPolicy::ForwardRaw(const MatF& in) const {
  ADVSHIELD_CHECK(in.rows() == ObsDim());
  MatF h = in;
  for (size_t k = 0; k < data_.weights.size(); ++k) {
    MatF next = data_.weights[k] * h;
    next.colwise() += data_.biases[k];
    ApplyActivation(next, data_.activations[k]);
    h.swap(next);
  }
  return h;
}

void MlpPolicy::ActBatch(const Mat& obs, Mat& actions, std::span<ActContext* const>) const {
  ADVSHIELD_CHECK(obs.rows() == ObsDim());
  const Eigen::Index cols = obs.cols();
  thread_local MatF h, next;
  h = ((obs.cast<float>().colwise() - mean_f_).array().colwise() * inv_std_f_.array()).matrix();
  if (data_.normalize_obs) {
    const float clip = static_cast<float>(data_.obs_clip);
    h = h.array().max(-clip).min(clip).matrix();
  }
  for (size_t k = 0; k < data_.weights.size(); ++k) {
    next.resize(data_.weights[k].rows(), cols);
    next.noalias() = data_.weights[k] * h;
    next.colwise() += data_.biases[k];
    ApplyActivation(next, data_.activations[k]);
    h.swap(next);
  }
  switch (data_.squash) {
    case OutputSquash::kNone:
      break;
    case OutputSquash::kClip:
      h = h.array().max(-1.0f).min(1.0f).matrix();
      break;
    case OutputSquash::kTanh:
      h = h.array().tanh().matrix();
      break;
  }
  actions = ((h.array().colwise() * half_f_.array()).colwise() + mid_f_.array()).matrix().cast<double>();
}

}  // namespace advshield

// Hyper-parameter defaults and strict YAML loading (no libtorch here).
#include <fmt/ranges.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "advshield/core/error.h"
#include "advshield/io/yaml_map.h"
#include "advshield/learn/train.h"

namespace advshield::learn {

const std::vector<std::string>& Algorithms() {
  static const std::vector<std::string> a = {"ppo", "a2c", "trpo", "ddpg", "td3", "sac", "bc"};
  return a;
}

namespace {

void CheckAlgo(const std::string& algo) {
  const auto& a = Algorithms();
  if (std::find(a.begin(), a.end(), algo) == a.end()) {
    ThrowInput("unknown algorithm '{}'; use one of: {}", algo, fmt::join(a, ", "));
  }
}

bool OnPolicy(const std::string& algo) { return algo == "ppo" || algo == "a2c" || algo == "trpo"; }

/// Binding of one YAML key to a field.
struct Field {
  std::string key;
  std::function<void(const YAML::Node&, HyperParams&, const std::string&)> read;
  std::function<std::string(const HyperParams&)> write;
};

template <typename T>
T As(const YAML::Node& n, const std::string& where, const std::string& key, const char* type) {
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    std::stringstream ss;
    ss << n;
    ThrowInput("{}: key '{}' must be {}, got '{}'", where, key, type, ss.str());
  }
}

Field Int(const std::string& key, int HyperParams::*f, int lo) {
  return {key,
          [key, f, lo](const YAML::Node& n, HyperParams& hp, const std::string& where) {
            const int v = As<int>(n, where, key, "an integer");
            if (v < lo) ThrowInput("{}: {} = {} must be >= {}", where, key, v, lo);
            hp.*f = v;
          },
          [f](const HyperParams& hp) { return std::to_string(hp.*f); }};
}
Field Int64(const std::string& key, int64_t HyperParams::*f, int64_t lo) {
  return {key,
          [key, f, lo](const YAML::Node& n, HyperParams& hp, const std::string& where) {
            const int64_t v = As<int64_t>(n, where, key, "an integer");
            if (v < lo) ThrowInput("{}: {} = {} must be >= {}", where, key, v, lo);
            hp.*f = v;
          },
          [f](const HyperParams& hp) { return std::to_string(hp.*f); }};
}
Field Real(const std::string& key, double HyperParams::*f, double lo, double hi) {
  return {key,
          [key, f, lo, hi](const YAML::Node& n, HyperParams& hp, const std::string& where) {
            const double v = As<double>(n, where, key, "a number");
            if (!std::isfinite(v) || v < lo || v > hi)
              ThrowInput("{}: {} = {} must be in [{}, {}]", where, key, v, lo, hi);
            hp.*f = v;
          },
          [f](const HyperParams& hp) { return fmt::format("{}", hp.*f); }};
}
Field Bool(const std::string& key, bool HyperParams::*f) {
  return {key,
          [key, f](const YAML::Node& n, HyperParams& hp, const std::string& where) {
            hp.*f = As<bool>(n, where, key, "true or false");
          },
          [f](const HyperParams& hp) { return std::string(hp.*f ? "true" : "false"); }};
}

std::vector<Field> FieldsFor(const std::string& algo) {
  std::vector<Field> f;
  f.push_back({"hidden",
               [](const YAML::Node& n, HyperParams& hp, const std::string& where) {
                 if (!n.IsSequence() || n.size() == 0)
                   ThrowInput("{}: key 'hidden' must be a list of widths, e.g. [64, 64]", where);
                 hp.hidden.clear();
                 for (const auto& w : n) {
                   const int v = As<int>(w, where, "hidden", "a list of positive integers");
                   if (v < 1) ThrowInput("{}: hidden width {} must be >= 1", where, v);
                   hp.hidden.push_back(v);
                 }
               },
               [](const HyperParams& hp) {
                 std::string s = "[";
                 for (size_t i = 0; i < hp.hidden.size(); ++i) s += (i ? ", " : "") + std::to_string(hp.hidden[i]);
                 return s + "]";
               }});
  f.push_back({"activation",
               [](const YAML::Node& n, HyperParams& hp, const std::string& where) {
                 const std::string v = As<std::string>(n, where, "activation", "tanh or relu");
                 if (v != "tanh" && v != "relu")
                   ThrowInput("{}: activation '{}' is not accepted; use tanh or relu", where, v);
                 hp.activation = v;
               },
               [](const HyperParams& hp) { return hp.activation; }});
  f.push_back(Real("learning_rate", &HyperParams::learning_rate, 1e-12, 10.0));
  f.push_back(Int("batch_size", &HyperParams::batch_size, 1));
  f.push_back(Bool("normalize_obs", &HyperParams::normalize_obs));
  if (algo == "bc") {
    f.push_back(Int("n_epochs", &HyperParams::n_epochs, 1));
    f.push_back(Real("action_noise", &HyperParams::action_noise, 0.0, 10.0));
    return f;
  }
  f.push_back(Real("gamma", &HyperParams::gamma, 0.0, 1.0));
  f.push_back(Real("optimizer_eps", &HyperParams::optimizer_eps, 0.0, 1.0));
  f.push_back(Int64("log_interval", &HyperParams::log_interval, 0));
  f.push_back(Int64("checkpoint_interval", &HyperParams::checkpoint_interval, 0));
  const bool ppo_or_a2c = algo == "ppo" || algo == "a2c";
  if (OnPolicy(algo)) {
    f.push_back(Int("n_steps", &HyperParams::n_steps, 1));
    f.push_back(Real("gae_lambda", &HyperParams::gae_lambda, 0.0, 1.0));
  }
  if (ppo_or_a2c) {
    f.push_back(Real("ent_coef", &HyperParams::ent_coef, 0.0, 1e6));
    f.push_back(Real("vf_coef", &HyperParams::vf_coef, 0.0, 1e6));
    f.push_back(Real("max_grad_norm", &HyperParams::max_grad_norm, 0.0, 1e12));
  }
  if (OnPolicy(algo)) {
    f.push_back(Bool("normalize_advantage", &HyperParams::normalize_advantage));
    f.push_back(Bool("normalize_reward", &HyperParams::normalize_reward));
    f.push_back(Real("log_std_init", &HyperParams::log_std_init, -20.0, 5.0));
    f.push_back(Bool("ortho_init", &HyperParams::ortho_init));
  }
  if (ppo_or_a2c) {
    f.push_back({"optimizer",
                 [](const YAML::Node& n, HyperParams& hp, const std::string& where) {
                   const std::string v = As<std::string>(n, where, "optimizer", "adam or rmsprop");
                   if (v != "adam" && v != "rmsprop")
                     ThrowInput("{}: optimizer '{}' is not accepted; use adam or rmsprop", where, v);
                   hp.optimizer = v;
                 },
                 [](const HyperParams& hp) { return hp.optimizer; }});
    f.push_back(Real("rms_alpha", &HyperParams::rms_alpha, 0.0, 1.0));
  }
  if (algo == "trpo") {
    f.push_back(Real("target_kl", &HyperParams::target_kl, 1e-12, 10.0));
    f.push_back(Real("cg_damping", &HyperParams::cg_damping, 0.0, 1e6));
    f.push_back(Int("cg_max_steps", &HyperParams::cg_max_steps, 1));
    f.push_back(Real("line_search_shrinking_factor", &HyperParams::line_search_shrinking_factor, 1e-6, 1.0 - 1e-9));
    f.push_back(Int("line_search_max_iter", &HyperParams::line_search_max_iter, 1));
    f.push_back(Int("n_critic_updates", &HyperParams::n_critic_updates, 1));
  }
  if (algo == "ppo") {
    f.push_back(Int("n_epochs", &HyperParams::n_epochs, 1));
    f.push_back(Real("clip_range", &HyperParams::clip_range, 1e-9, 10.0));
    f.push_back(Real("clip_range_vf", &HyperParams::clip_range_vf, 0.0, 1e9));
  }
  if (!OnPolicy(algo)) {
    f.push_back(Int64("buffer_size", &HyperParams::buffer_size, 1));
    f.push_back(Int64("learning_starts", &HyperParams::learning_starts, 0));
    f.push_back(Real("tau", &HyperParams::tau, 0.0, 1.0));
    f.push_back(Int("train_freq", &HyperParams::train_freq, 1));
    f.push_back(Int("gradient_steps", &HyperParams::gradient_steps, 1));
  }
  if (algo == "ddpg" || algo == "td3") f.push_back(Real("action_noise", &HyperParams::action_noise, 0.0, 10.0));
  if (algo == "td3") {
    f.push_back(Int("policy_delay", &HyperParams::policy_delay, 1));
    f.push_back(Real("target_policy_noise", &HyperParams::target_policy_noise, 0.0, 10.0));
    f.push_back(Real("target_noise_clip", &HyperParams::target_noise_clip, 0.0, 10.0));
  }
  if (algo == "sac") {
    f.push_back(
        {"ent_coef",
         [](const YAML::Node& n, HyperParams& hp, const std::string& where) {
           const std::string v = As<std::string>(n, where, "ent_coef", "'auto' or a number");
           if (v == "auto") {
             hp.auto_entropy = true;
             return;
           }
           const double x = As<double>(n, where, "ent_coef", "'auto' or a number");
           if (!(x >= 0.0) || !std::isfinite(x)) ThrowInput("{}: ent_coef = {} must be 'auto' or >= 0", where, v);
           hp.auto_entropy = false;
           hp.ent_coef = x;
         },
         [](const HyperParams& hp) { return hp.auto_entropy ? std::string("auto") : fmt::format("{}", hp.ent_coef); }});
    f.push_back(Real("ent_coef_init", &HyperParams::ent_coef_init, 1e-12, 1e6));
    f.push_back(Real("target_entropy", &HyperParams::target_entropy, -1e6, 1e6));
  }
  return f;
}

}  // namespace

HyperParams DefaultHyperParams(const std::string& algo) {
  CheckAlgo(algo);
  HyperParams hp;
  if (algo == "a2c") {
    hp.learning_rate = 7e-4;
    hp.n_steps = 5;
    hp.n_epochs = 1;
    hp.gae_lambda = 1.0;
    hp.normalize_advantage = false;
    hp.optimizer = "rmsprop";
    hp.optimizer_eps = 1e-5;
  } else if (algo == "ppo") {
    hp.optimizer_eps = 1e-5;
  } else if (algo == "trpo") {  // sb3-contrib's TRPO defaults
    hp.learning_rate = 1e-3;
    hp.batch_size = 128;
  } else if (algo == "bc") {
    hp.learning_rate = 1e-3;
    hp.batch_size = 256;
    hp.n_epochs = 30;
    hp.action_noise = 0.1;
  } else {
    hp.batch_size = 256;
    hp.activation = "relu";
    hp.learning_rate = algo == "sac" ? 3e-4 : 1e-3;
    hp.hidden = algo == "sac" ? std::vector<int>{256, 256} : std::vector<int>{400, 300};
    hp.ent_coef = 0.0;
  }
  return hp;
}

std::vector<std::string> HyperParamKeys(const std::string& algo) {
  CheckAlgo(algo);
  std::vector<std::string> keys;
  for (const auto& f : FieldsFor(algo)) keys.push_back(f.key);
  return keys;
}

HyperParams ParseHyperParams(const std::string& algo, const std::string& yaml_text, const std::string& where) {
  HyperParams hp = DefaultHyperParams(algo);
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    ThrowInput("{}: YAML error: {}", where, e.what());
  }
  if (!root || root.IsNull()) return hp;
  if (!root.IsMap()) ThrowInput("{}: expected a mapping of hyper-parameters (key: value)", where);
  const auto fields = FieldsFor(algo);
  for (const auto& kv : root) {
    const std::string key = ScalarText(kv.first, where, "every key");
    auto it = std::find_if(fields.begin(), fields.end(), [&](const Field& f) { return f.key == key; });
    if (it == fields.end()) {
      std::string accepted;
      for (const auto& f : fields) accepted += (accepted.empty() ? "" : ", ") + f.key;
      ThrowInput("{}: unknown key '{}' for algorithm {}; accepted: {}", where, key, algo, accepted);
    }
    it->read(kv.second, hp, where);
  }
  if (algo == "ppo" && hp.batch_size > hp.n_steps) {
    ThrowInput("{}: batch_size {} must not exceed n_steps {}", where, hp.batch_size, hp.n_steps);
  }
  return hp;
}

HyperParams LoadHyperParams(const std::string& algo, const std::string& path) {
  if (path.empty()) return DefaultHyperParams(algo);
  std::ifstream in(path);
  if (!in) ThrowInput("cannot read hyper-parameter file '{}'", path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseHyperParams(algo, ss.str(), "hyper-parameter file '" + path + "'");
}

std::string HyperParamsYaml(const std::string& algo, const HyperParams& hp) {
  std::string out;
  for (const auto& f : FieldsFor(algo)) out += f.key + ": " + f.write(hp) + "\n";
  return out;
}

}  // namespace advshield::learn

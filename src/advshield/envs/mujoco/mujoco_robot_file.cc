#include "advshield/envs/mujoco/mujoco_robot_file.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>

#include "advshield/core/error.h"
#include "advshield/envs/mujoco/mujoco_env.h"
#include "advshield/io/files.h"
#include "advshield/io/yaml_map.h"
#include "advshield/spec/spec.h"

namespace advshield {

namespace {

namespace fs = std::filesystem;
using Block = MujocoObsPart::Block;

[[noreturn]] void Fail(const std::string& where, const std::string& key, const std::string& what) {
  ThrowInput("{}: '{}' {}", where, key, what);
}

double NonNegative(StrictMap& m, const std::string& key, double fallback, const std::string& where,
                   const std::string& prefix) {
  const double v = m.Double(key, fallback);
  if (!(v >= 0.0)) Fail(where, prefix + key, fmt::format("is {}; it must be >= 0", v));
  return v;
}

MujocoObsPart ReadObsPart(const YAML::Node& n, const std::string& where, size_t index) {
  const std::string key = fmt::format("observation[{}]", index);
  StrictMap p(n, where + ": " + key);
  const std::string block = p.String("block", "");
  static const std::pair<const char*, Block> kBlocks[] = {{"qpos", Block::kQpos},
                                                          {"qvel", Block::kQvel},
                                                          {"cinert", Block::kCinert},
                                                          {"cvel", Block::kCvel},
                                                          {"qfrc_actuator", Block::kQfrcActuator},
                                                          {"cfrc_ext", Block::kCfrcExt}};
  MujocoObsPart part;
  bool found = false;
  for (const auto& [name, b] : kBlocks) {
    if (block == name) part.block = b, found = true;
  }
  if (!found) {
    Fail(where, key + ".block", fmt::format("is '{}'; use qpos, qvel, cinert, cvel, qfrc_actuator or cfrc_ext", block));
  }
  const bool per_entry = part.block == Block::kQpos || part.block == Block::kQvel || part.block == Block::kQfrcActuator;
  if (p.Has("skip") && !per_entry) {
    Fail(where, key + ".skip", "applies to qpos, qvel and qfrc_actuator only (body blocks leave out the world body)");
  }
  part.skip = static_cast<int>(p.Int("skip", 0));
  if (part.skip < 0) Fail(where, key + ".skip", "must be >= 0 (leading entries left out)");
  part.clip = p.Double("clip", std::numeric_limits<double>::infinity());
  if (!(part.clip > 0.0)) Fail(where, key + ".clip", "must be > 0 (entries are clipped to [-clip, clip])");
  p.Finish();
  return part;
}

void ReadNoise(StrictMap& noise, const std::string& key, MujocoSetup::Noise& kind, double& scale,
               const std::string& where) {
  StrictMap n = noise.Map(key);
  const std::string dist = n.String("distribution", "uniform");
  if (dist != "uniform" && dist != "normal") {
    Fail(where, "reset_noise." + key + ".distribution",
         fmt::format("is '{}'; use uniform (+-scale) or normal (scale * N(0, 1))", dist));
  }
  kind = dist == "uniform" ? MujocoSetup::Noise::kUniform : MujocoSetup::Noise::kNormal;
  scale = NonNegative(n, "scale", 0.0, where, "reset_noise." + key + ".");
  n.Finish();
}

}  // namespace

std::unique_ptr<Env> ParseMujocoRobot(const std::string& text, const std::string& where, const std::string& dir) {
  StrictMap m(ParseYaml(text, where), where);
  const std::string kind = m.String("kind", "");
  if (kind != "mujoco") Fail(where, "kind", fmt::format("is '{}'; a robot file starts with 'kind: mujoco'", kind));
  MujocoRobotRules r;
  r.robot = MujocoRobot::kCustom;
  r.name = m.String("name", "");
  if (r.name.empty()) Fail(where, "name", "is required: the robot's name (used in file attributes and reports)");
  r.description = m.String("description", "user-defined MuJoCo robot from " + where);
  const std::string model = m.String("model", "");
  if (model.empty()) Fail(where, "model", "is required: the MJCF file (relative to this file)");
  const std::string model_path = (fs::path(dir) / model).lexically_normal().string();
  std::error_code ec;  // a name the file system refuses (too long, say) does not exist either
  if (!fs::exists(model_path, ec)) Fail(where, "model", fmt::format("names '{}', which does not exist", model_path));
  const int64_t frame_skip = m.Int("frame_skip", 1);
  if (frame_skip < 1) Fail(where, "frame_skip", "must be >= 1 (simulator steps per env step)");
  r.frame_skip = static_cast<int>(frame_skip);
  const int64_t horizon = m.Int("horizon", 1000);
  if (horizon < 1) Fail(where, "horizon", "must be >= 1 (env steps per episode)");
  r.horizon = static_cast<int>(horizon);
  r.torso = m.String("torso", "torso");
  r.floor = m.String("floor", "floor");

  const YAML::Node obs = m.Raw("observation");
  if (!obs || !obs.IsSequence() || obs.size() == 0) {
    Fail(where, "observation", "is required: a list of blocks, e.g. [{block: qpos, skip: 1}, {block: qvel}]");
  }
  for (size_t i = 0; i < obs.size(); ++i) r.observation.push_back(ReadObsPart(obs[i], where, i));

  {
    StrictMap rw = m.Map("reward");
    const std::string forward = rw.String("forward", "root_x");
    if (forward == "root_x") {
      r.forward = MujocoForward::kRootX;
    } else if (forward == "torso_x") {
      r.forward = MujocoForward::kTorsoX;
    } else if (forward == "com_x") {
      r.forward = MujocoForward::kComX;
    } else {
      Fail(where, "reward.forward",
           fmt::format("is '{}'; use root_x (qpos[0]), torso_x (the torso's frame) or com_x (the centre of mass)",
                       forward));
    }
    r.forward_weight = rw.Double("forward_weight", 1.0);
    if (!std::isfinite(r.forward_weight)) Fail(where, "reward.forward_weight", "must be a finite number");
    r.healthy_reward = rw.Double("healthy_reward", 0.0);
    if (!std::isfinite(r.healthy_reward)) Fail(where, "reward.healthy_reward", "must be a finite number");
    r.ctrl_cost_weight = NonNegative(rw, "ctrl_cost_weight", 0.0, where, "reward.");
    r.contact_cost_weight = NonNegative(rw, "contact_cost_weight", 0.0, where, "reward.");
    r.contact_cost_max = NonNegative(rw, "contact_cost_max", std::numeric_limits<double>::infinity(), where, "reward.");
    r.cfrc_clip = rw.Double("contact_force_clip", std::numeric_limits<double>::infinity());
    if (!(r.cfrc_clip > 0.0)) Fail(where, "reward.contact_force_clip", "must be > 0");
    rw.Finish();
  }
  r.health = m.String("health", "");
  r.terminates = m.Bool("terminates", true);
  {
    StrictMap noise = m.Map("reset_noise");
    ReadNoise(noise, "qpos", r.qpos_noise, r.qpos_noise_scale, where);
    ReadNoise(noise, "qvel", r.qvel_noise, r.qvel_noise_scale, where);
    noise.Finish();
  }
  r.default_spec = m.String("spec", "");
  if (r.default_spec.empty()) Fail(where, "spec", "is required: the safety spec, e.g. \"z > 0.8 && abs(pitch) < 1\"");
  {
    const YAML::Node specs = m.Raw("specs");
    if (specs && !specs.IsNull()) {
      if (!specs.IsMap()) Fail(where, "specs", "must map names to spec texts, e.g. {upright: \"abs(pitch) < 0.5\"}");
      for (const auto& kv : specs) {
        const std::string name = ScalarText(kv.first, where, "every name in 'specs'");
        r.specs[name] = ScalarText(kv.second, where, "'specs: " + name + "'");
      }
    }
  }
  r.attack_filter = m.Strings("attack_filter", {});
  m.Finish();

  std::shared_ptr<const MujocoSetup> setup;
  std::shared_ptr<const EnvSpec> spec;
  try {
    BuildMujocoSetup(r, model_path, setup, spec);
    // Every spec must parse on the robot's variables (an unknown name is caught here).
    Spec::Parse(spec->default_spec, spec->variables);
    for (const auto& [name, s] : spec->specs) Spec::Parse(s, spec->variables);
  } catch (const InputError& e) {
    ThrowInput("{}: {}", where, e.what());
  }
  auto with_hash = std::make_shared<EnvSpec>(*spec);
  with_hash->definition_hash = HexDigest(HashBytes(ReadFile(model_path), HashBytes(text)));
  with_hash->notes += "; defined by " + where;
  return std::make_unique<MujocoEnv>(std::move(with_hash), std::move(setup));
}

}  // namespace advshield

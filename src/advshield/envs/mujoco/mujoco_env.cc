#include "advshield/envs/mujoco/mujoco_env.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <numbers>

#include "advshield/core/error.h"
#include "advshield/core/rng.h"
#include "advshield/spec/spec.h"

namespace advshield {

namespace {

void SilentWarning(const char* /*message*/) {}

// MuJoCo's "bad value" bound (mjMAXVAL in engine_macro.h of 2.2.2).
constexpr double kMaxVal = 1e10;

bool Bad(double x) { return !(std::abs(x) <= kMaxVal); }

// Bullet's getEulerFromQuaternion (docs/mujoco.md) on a MuJoCo quaternion (w, x, y, z).
void BulletEuler(const double* q, double& roll, double& pitch, double& yaw) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double sarg = -2.0 * (x * z - w * y);
  pitch = sarg <= -0.99999 ? -0.5 * std::numbers::pi : (sarg >= 0.99999 ? 0.5 * std::numbers::pi : std::asin(sarg));
  roll = std::atan2(2.0 * (y * z + w * x), w * w - x * x - y * y + z * z);
  yaw = std::atan2(2.0 * (x * y + w * z), w * w + x * x - y * y - z * z);
}

// Rotation vector (axis * angle, angle in [0, pi]) of a unit quaternion.
void QuatToRotVec(const double* q, double* r) {
  double w = q[0], x = q[1], y = q[2], z = q[3];
  if (w < 0) w = -w, x = -x, y = -y, z = -z;
  const double s = std::sqrt(x * x + y * y + z * z);
  const double k = s < 1e-12 ? 2.0 / std::max(w, 1e-300) : 2.0 * std::atan2(s, w) / s;
  r[0] = k * x, r[1] = k * y, r[2] = k * z;
}

// Unit quaternion of a rotation vector.
void RotVecToQuat(const double* r, double* q) {
  const double a = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  const double k = a < 1e-12 ? 0.5 : std::sin(0.5 * a) / a;
  q[0] = std::cos(0.5 * a), q[1] = k * r[0], q[2] = k * r[1], q[3] = k * r[2];
  mju_normalize4(q);
}

std::string Name(const mjModel* m, mjtObj type, int id, const char* fallback) {
  const char* n = mj_id2name(m, type, id);
  return (n && *n) ? std::string(n) : fmt::format("{}{}", fallback, id);
}

std::string OneLine(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  std::string out;
  for (char c : s) {
    if (c == '\n') {
      out += "; ";
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace

std::shared_ptr<const mjModel> LoadMjModel(const std::string& path) {
  static std::mutex mu;
  static std::map<std::string, std::weak_ptr<const mjModel>> cache;
  std::lock_guard<std::mutex> lock(mu);
  mju_user_warning = SilentWarning;
  auto it = cache.find(path);
  if (it != cache.end()) {
    if (auto sp = it->second.lock()) return sp;
  }
  std::array<char, 2048> err{};
  mjModel* m = mj_loadXML(path.c_str(), nullptr, err.data(), static_cast<int>(err.size()));
  if (!m) ThrowInput("cannot load MuJoCo model '{}': {}", path, OneLine(err.data()));
  std::shared_ptr<const mjModel> sp(m, [](const mjModel* p) { mj_deleteModel(const_cast<mjModel*>(p)); });
  cache[path] = sp;
  return sp;
}

// ---- setup and spec --------------------------------------------------------------------------

namespace {

using Noise = MujocoSetup::Noise;
using Part = MujocoObsPart;
using Block = MujocoObsPart::Block;

}  // namespace

MujocoRobotRules BuiltinRobotRules(MujocoRobot robot) {
  // Gymnasium v5's constants per robot (docs/mujoco.md "Env semantics") and the paper's spec.
  MujocoRobotRules r;
  r.robot = robot;
  switch (robot) {
    case MujocoRobot::kHopper:
      r.name = "hopper";
      r.description = "MuJoCo Hopper (planar one-legged hopper), Gymnasium Hopper-v5 rules, dt 0.008 s";
      r.frame_skip = 4;
      r.healthy_reward = 1.0;
      r.ctrl_cost_weight = 1e-3;
      r.qpos_noise_scale = r.qvel_noise_scale = 5e-3;
      r.observation = {{Block::kQpos, 1}, {Block::kQvel, 0, 10.0}};
      r.default_spec = "z > 0.8 && abs(pitch) < 1";
      break;
    case MujocoRobot::kHalfCheetah:
      r.name = "half-cheetah";
      r.description = "MuJoCo HalfCheetah (planar quadruped), Gymnasium HalfCheetah-v5 rules, dt 0.05 s";
      r.frame_skip = 5;
      r.ctrl_cost_weight = 0.1;
      r.terminates = false;
      r.qvel_noise = Noise::kNormal;
      r.qpos_noise_scale = r.qvel_noise_scale = 0.1;
      r.observation = {{Block::kQpos, 1}, {Block::kQvel}};
      r.default_spec =
          "contact_bthigh < 0.5 && contact_bshin < 0.5 && contact_fthigh < 0.5 && contact_fshin < 0.5 && abs(pitch) < "
          "1";
      r.specs["paper-hinge-pitch"] =
          "contact_bthigh < 0.5 && contact_bshin < 0.5 && contact_fthigh < 0.5 && contact_fshin < 0.5 && "
          "abs(rooty) < 1";
      r.notes =
          "HalfCheetah never terminates, so 'health' always holds; 'paper-hinge-pitch' uses the rooty hinge angle (a "
          "flipped cheetah then fails)";
      break;
    case MujocoRobot::kAnt:
      r.name = "ant";
      r.description = "MuJoCo Ant (3-D quadruped), Gymnasium Ant-v5 rules, dt 0.05 s";
      r.frame_skip = 5;
      r.healthy_reward = 1.0;
      r.ctrl_cost_weight = 0.5;
      r.contact_cost_weight = 5e-4;
      r.cfrc_clip = 1.0;
      r.qvel_noise = Noise::kNormal;
      r.qpos_noise_scale = r.qvel_noise_scale = 0.1;
      r.forward = MujocoForward::kTorsoX;
      r.observation = {{Block::kQpos, 2}, {Block::kQvel}, {Block::kCfrcExt, 0, 1.0}};
      r.default_spec = "z > 0.26";
      break;
    case MujocoRobot::kHumanoid:
      r.name = "humanoid";
      r.description = "MuJoCo Humanoid (3-D biped), Gymnasium Humanoid-v5 rules, dt 0.015 s";
      r.frame_skip = 5;
      r.forward_weight = 1.25;
      r.healthy_reward = 5.0;
      r.ctrl_cost_weight = 0.1;
      r.contact_cost_weight = 5e-7;
      r.contact_cost_max = 10.0;
      r.qpos_noise_scale = r.qvel_noise_scale = 1e-2;
      r.forward = MujocoForward::kComX;
      r.observation = {{Block::kQpos, 2},         {Block::kQvel},   {Block::kCinert}, {Block::kCvel},
                       {Block::kQfrcActuator, 6}, {Block::kCfrcExt}};
      r.default_spec = "z > 0.78";
      break;
    case MujocoRobot::kCustom:
      ADVSHIELD_CHECK(false, "a custom robot has no builtin rules");
  }
  return r;
}

void BuildMujocoSetup(const MujocoRobotRules& rules, const std::string& path,
                      std::shared_ptr<const MujocoSetup>& setup_out, std::shared_ptr<const EnvSpec>& spec_out) {
  auto s = std::make_shared<MujocoSetup>();
  const MujocoRobot robot = rules.robot;
  s->robot = robot;
  s->model = LoadMjModel(path);
  s->model_path = path;
  const mjModel* m = s->model.get();
  EnvSpec spec;
  spec.name = rules.name;
  spec.description = rules.description;
  spec.default_spec = rules.default_spec;
  s->frame_skip = rules.frame_skip;
  s->forward_weight = rules.forward_weight;
  s->healthy_reward = rules.healthy_reward;
  s->ctrl_cost_weight = rules.ctrl_cost_weight;
  s->contact_cost_weight = rules.contact_cost_weight;
  s->contact_cost_max = rules.contact_cost_max;
  s->cfrc_clip = rules.cfrc_clip;
  s->terminates = rules.terminates;
  s->qpos_noise = rules.qpos_noise;
  s->qvel_noise = rules.qvel_noise;
  s->qpos_noise_scale = rules.qpos_noise_scale;
  s->qvel_noise_scale = rules.qvel_noise_scale;
  s->observation = rules.observation;
  s->forward = rules.forward;
  s->dt = m->opt.timestep * s->frame_skip;
  s->torso = mj_name2id(m, mjOBJ_BODY, rules.torso.c_str());
  s->floor_geom = mj_name2id(m, mjOBJ_GEOM, rules.floor.c_str());
  if (s->torso < 1) ThrowInput("MuJoCo model '{}' has no body named '{}' (the torso)", path, rules.torso);
  if (s->floor_geom < 0) ThrowInput("MuJoCo model '{}' has no geom named '{}' (the floor)", path, rules.floor);
  for (int b = 1; b < m->nbody; ++b) s->total_mass += m->body_mass[b];

  // Coordinate names: qpos (state), qvel (state, dofs), tangent positions (attack).
  Names qpos_names(m->nq), qvel_names(m->nv), tangent_names(m->nv);
  std::vector<MujocoAttackCoord> tangent(m->nv);
  for (int j = 0; j < m->njnt; ++j) {
    const std::string n = Name(m, mjOBJ_JOINT, j, "joint");
    const int qa = m->jnt_qposadr[j], da = m->jnt_dofadr[j];
    switch (m->jnt_type[j]) {
      case mjJNT_FREE: {
        s->three_d = true;
        s->free_quat_adr.push_back(qa + 3);
        const char* qn[7] = {"x", "y", "z", "qw", "qx", "qy", "qz"};
        const char* vn[6] = {"vx", "vy", "vz", "wx", "wy", "wz"};
        const char* tn[6] = {"x", "y", "z", "rx", "ry", "rz"};
        for (int k = 0; k < 7; ++k) qpos_names[qa + k] = n + "_" + qn[k];
        for (int k = 0; k < 6; ++k) {
          qvel_names[da + k] = n + "_" + vn[k];
          tangent_names[da + k] = n + "_" + tn[k];
          tangent[da + k] = k < 3 ? MujocoAttackCoord{MujocoAttackCoord::Kind::kFreePos, qa + k, 0}
                                  : MujocoAttackCoord{MujocoAttackCoord::Kind::kFreeRot, qa + 3, k - 3};
        }
        break;
      }
      case mjJNT_HINGE:
      case mjJNT_SLIDE:
        qpos_names[qa] = n;
        qvel_names[da] = n;
        tangent_names[da] = n;
        tangent[da] = {MujocoAttackCoord::Kind::kScalarPos, qa, 0};
        break;
      default:
        ThrowInput("MuJoCo model '{}': joint '{}' is a ball joint, which the locomotion envs do not support", path, n);
    }
  }

  for (const auto& n : qpos_names) spec.state_names.push_back("qpos:" + n);
  for (const auto& n : qvel_names) spec.state_names.push_back("qvel:" + n);

  // Observation: the rules' blocks, in order.
  const char* six_rot_first[6] = {"rx", "ry", "rz", "x", "y", "z"};
  for (const Part& p : s->observation) {
    const int limit = p.block == Block::kQpos ? m->nq : m->nv;
    if ((p.block == Block::kQpos || p.block == Block::kQvel || p.block == Block::kQfrcActuator) &&
        (p.skip < 0 || p.skip > limit)) {
      ThrowInput("MuJoCo model '{}': an observation block skips {} entries of {}", path, p.skip, limit);
    }
    switch (p.block) {
      case Block::kQpos:
        for (int i = p.skip; i < m->nq; ++i) spec.obs_names.push_back("qpos:" + qpos_names[i]);
        break;
      case Block::kQvel:
        for (int i = p.skip; i < m->nv; ++i) spec.obs_names.push_back("qvel:" + qvel_names[i]);
        break;
      case Block::kQfrcActuator:
        for (int i = p.skip; i < m->nv; ++i) spec.obs_names.push_back("qfrc_actuator:" + qvel_names[i]);
        break;
      case Block::kCinert:
        for (int b = 1; b < m->nbody; ++b) {
          for (int k = 0; k < 10; ++k)
            spec.obs_names.push_back(fmt::format("cinert:{}:{}", Name(m, mjOBJ_BODY, b, "body"), k));
        }
        break;
      case Block::kCvel:
      case Block::kCfrcExt:
        for (int b = 1; b < m->nbody; ++b) {
          for (int k = 0; k < 6; ++k) {
            spec.obs_names.push_back(fmt::format("{}:{}:{}", p.block == Block::kCvel ? "cvel" : "cfrc_ext",
                                                 Name(m, mjOBJ_BODY, b, "body"), six_rot_first[k]));
          }
        }
        break;
    }
    if (p.block == Block::kCfrcExt) s->needs_cfrc_ext = true;
  }
  if (s->contact_cost_weight > 0.0) s->needs_cfrc_ext = true;
  if (spec.obs_names.empty()) ThrowInput("MuJoCo robot '{}': the observation has no entries", rules.name);

  // Actions: one per actuator, named by its joint, bounds = ctrlrange.
  spec.action_bounds.low.resize(m->nu);
  spec.action_bounds.high.resize(m->nu);
  for (int a = 0; a < m->nu; ++a) {
    spec.action_names.push_back(Name(m, mjOBJ_JOINT, m->actuator_trnid[2 * a], "actuator"));
    spec.action_bounds.low[a] = m->actuator_ctrlrange[2 * a];
    spec.action_bounds.high[a] = m->actuator_ctrlrange[2 * a + 1];
  }
  if (m->nu == 0) ThrowInput("MuJoCo model '{}' has no actuator: a controller has nothing to act on", path);

  // Initial set: qpos0 +- noise, zero velocity +- noise (normal draws are unbounded).
  const int n_state = m->nq + m->nv;
  spec.initial_set.low.resize(n_state);
  spec.initial_set.high.resize(n_state);
  const double inf = std::numeric_limits<double>::infinity();
  for (int i = 0; i < m->nq; ++i) {
    const double w = s->qpos_noise == Noise::kUniform ? s->qpos_noise_scale : inf;
    spec.initial_set.low[i] = m->qpos0[i] - w;
    spec.initial_set.high[i] = m->qpos0[i] + w;
  }
  for (int i = 0; i < m->nv; ++i) {
    const double w = s->qvel_noise == Noise::kUniform ? s->qvel_noise_scale : inf;
    spec.initial_set.low[m->nq + i] = -w;
    spec.initial_set.high[m->nq + i] = w;
  }
  spec.horizon = rules.horizon;
  spec.dt = s->dt;

  // Spec variables.
  spec.variables = {"z", "pitch"};
  if (s->three_d) {
    spec.variables.push_back("roll");
    spec.variables.push_back("yaw");
  }
  for (int b = 1; b < m->nbody; ++b) {
    s->contact_bodies.push_back(b);
    spec.variables.push_back("contact_" + Name(m, mjOBJ_BODY, b, "body"));
  }
  for (const auto& n : qpos_names) spec.variables.push_back(n);
  for (const auto& n : qvel_names) spec.variables.push_back("v_" + n);

  // Attack dims: tangent positions, then velocities.
  for (int i = 0; i < m->nv; ++i) {
    spec.attack_dims.push_back("qpos:" + tangent_names[i]);
    s->attack.push_back(tangent[i]);
  }
  for (int i = 0; i < m->nv; ++i) {
    spec.attack_dims.push_back("qvel:" + qvel_names[i]);
    s->attack.push_back({MujocoAttackCoord::Kind::kVel, i, 0});
  }
  if (!rules.attack_filter.empty()) {
    for (const auto& d : rules.attack_filter) {
      if (std::find(spec.attack_dims.begin(), spec.attack_dims.end(), d) == spec.attack_dims.end()) {
        ThrowInput("MuJoCo robot '{}': attack filter dim '{}' is not an attack dim; the dims are: {}", rules.name, d,
                   fmt::join(spec.attack_dims, ", "));
      }
    }
    spec.default_filter = rules.attack_filter;
  } else {
    // Every dim but the root's horizontal position (the first joint's x, and y in 3-D).
    const std::string root = m->njnt > 0 ? Name(m, mjOBJ_JOINT, 0, "joint") : "";
    for (const auto& d : spec.attack_dims) {
      const bool root_xy =
          s->three_d ? (d == "qpos:" + root + "_x" || d == "qpos:" + root + "_y") : d == "qpos:" + root;
      if (!root_xy) spec.default_filter.push_back(d);
    }
  }

  // The health rule as a named spec, plus variants.
  switch (robot) {
    case MujocoRobot::kHopper: {
      std::string h = "rootz > 0.7 && rooty > -0.2 && rooty < 0.2";
      for (int i = 3; i < m->nq; ++i) h += fmt::format(" && abs({}) < 100", qpos_names[i]);
      for (int i = 0; i < m->nv; ++i) h += fmt::format(" && abs(v_{}) < 100", qvel_names[i]);
      spec.specs["health"] = h;
      break;
    }
    case MujocoRobot::kHalfCheetah:
      spec.specs["health"] = "1 > 0";
      break;
    case MujocoRobot::kAnt:
      spec.specs["health"] = "root_z >= 0.2 && root_z <= 1";
      break;
    case MujocoRobot::kHumanoid:
      spec.specs["health"] = "root_z > 1 && root_z < 2";
      break;
    case MujocoRobot::kCustom:
      spec.specs["health"] = rules.health.empty() ? "1 > 0" : rules.health;
      break;
  }
  for (const auto& [name, text] : rules.specs) spec.specs[name] = text;
  spec.specs["paper"] = spec.default_spec;

  std::string notes = fmt::format(
      "model {}{}; Gymnasium v5 obs/reward/termination/noise, frame_skip {}; z = torso COM height, pitch/roll/yaw = "
      "Bullet Euler angles of the torso; contact_<body> = 1 if a geom of the body touches the floor (within "
      "MuJoCo's margin); spec 'health' = {}",
      path, robot == MujocoRobot::kCustom ? "" : " (authored from docs/mujoco.md)", s->frame_skip,
      robot == MujocoRobot::kCustom ? "the file's health rule" : "Gymnasium's termination rule");
  if (!rules.notes.empty()) notes += "; " + rules.notes;
  if (s->qvel_noise == Noise::kNormal) {
    notes += fmt::format("; initial velocities are {} N(0,1) (initial_set unbounded there)", s->qvel_noise_scale);
  }
  if (s->three_d) notes += "; reset noise on the quaternion is renormalised (as MuJoCo 2.2.2 does in mj_forward)";
  spec.notes = notes;
  if (robot == MujocoRobot::kCustom && !rules.health.empty()) {
    s->health_rule = std::make_shared<const Spec>(Spec::Parse(rules.health, spec.variables));
  }
  setup_out = s;
  spec_out = std::make_shared<const EnvSpec>(std::move(spec));
}

// ---- env ---------------------------------------------------------------------------------------

MujocoEnv::MujocoEnv(std::shared_ptr<const EnvSpec> spec, std::shared_ptr<const MujocoSetup> setup)
    : Env(std::move(spec)), setup_(std::move(setup)), m_(setup_->model.get()) {
  d_ = mj_makeData(m_);
  ADVSHIELD_CHECK(d_ != nullptr, "mj_makeData failed");
  obs_.assign(static_cast<size_t>(Spec().ObsDim()), 0.0);
  keep_qpos_.resize(m_->nq);
  keep_warm_.resize(m_->nv);
  dq_.resize(m_->nv);
  health_vars_.assign(static_cast<size_t>(Spec().NumVars()), 0.0);
  mj_forward(m_, d_);
  Refresh(false);
}

MujocoEnv::MujocoEnv(const MujocoEnv& other)
    : Env(other),
      setup_(other.setup_),
      m_(other.m_),
      obs_(other.obs_),
      x_before_(other.x_before_),
      diverged_(other.diverged_),
      keep_qpos_(other.keep_qpos_),
      keep_warm_(other.keep_warm_),
      dq_(other.dq_),
      health_vars_(other.health_vars_) {
  d_ = mj_makeData(m_);
  ADVSHIELD_CHECK(d_ != nullptr, "mj_makeData failed");
  SimState s;
  other.Save(s);
  Restore(s);
}

MujocoEnv::~MujocoEnv() { mj_deleteData(d_); }

std::unique_ptr<Env> MujocoEnv::Clone() const { return std::unique_ptr<Env>(new MujocoEnv(*this)); }

void MujocoEnv::Forward(bool keep_warmstart) const {
  std::memcpy(keep_qpos_.data(), d_->qpos, sizeof(double) * m_->nq);
  if (keep_warmstart) std::memcpy(keep_warm_.data(), d_->qacc_warmstart, sizeof(double) * m_->nv);
  mj_forward(m_, d_);
  std::memcpy(d_->qpos, keep_qpos_.data(), sizeof(double) * m_->nq);
  if (keep_warmstart) std::memcpy(d_->qacc_warmstart, keep_warm_.data(), sizeof(double) * m_->nv);
  derived_fresh_ = positions_fresh_ = true;
}

void MujocoEnv::EnsureDerived() const {
  if (!derived_fresh_) Forward(true);
}

void MujocoEnv::EnsurePositions() const {
  if (positions_fresh_) return;
  // The position stage of mj_forward that the spec variables depend on (body poses and the
  // contact list); velocities, forces and the constraint solve are not needed for them.
  std::memcpy(keep_qpos_.data(), d_->qpos, sizeof(double) * m_->nq);
  mj_kinematics(m_, d_);
  mj_comPos(m_, d_);
  mj_collision(m_, d_);
  std::memcpy(d_->qpos, keep_qpos_.data(), sizeof(double) * m_->nq);
  positions_fresh_ = true;
}

void MujocoEnv::Refresh(bool keep_warmstart) {
  Forward(keep_warmstart);
  if (setup_->needs_cfrc_ext) mj_rnePostConstraint(m_, d_);  // cfrc_ext for the observation or the cost
  ComputeObs();
  x_before_ = ForwardPosition();
}

double MujocoEnv::ForwardPosition() const {
  switch (setup_->forward) {
    case MujocoForward::kRootX:
      return d_->qpos[0];
    case MujocoForward::kTorsoX:
      return d_->xpos[3 * setup_->torso];
    case MujocoForward::kComX: {
      double sx = 0.0;
      for (int b = 0; b < m_->nbody; ++b) sx += m_->body_mass[b] * d_->xipos[3 * b];
      return sx / setup_->total_mass;
    }
  }
  return 0.0;
}

void MujocoEnv::ComputeObs() {
  double* o = obs_.data();
  const int nq = m_->nq, nv = m_->nv, nb = m_->nbody;
  // Copies src[from..to), clipped to [-clip, clip] when the clip is finite.
  const auto put = [&o](const double* src, int from, int to, double clip) {
    if (std::isinf(clip)) {
      for (int i = from; i < to; ++i) *o++ = src[i];
    } else {
      for (int i = from; i < to; ++i) *o++ = std::clamp(src[i], -clip, clip);
    }
  };
  for (const MujocoObsPart& p : setup_->observation) {
    switch (p.block) {
      case MujocoObsPart::Block::kQpos:
        put(d_->qpos, p.skip, nq, p.clip);
        break;
      case MujocoObsPart::Block::kQvel:
        put(d_->qvel, p.skip, nv, p.clip);
        break;
      case MujocoObsPart::Block::kQfrcActuator:
        put(d_->qfrc_actuator, p.skip, nv, p.clip);
        break;
      case MujocoObsPart::Block::kCinert:  // bodies 1.., the world body left out
        put(d_->cinert, 10, 10 * nb, p.clip);
        break;
      case MujocoObsPart::Block::kCvel:
        put(d_->cvel, 6, 6 * nb, p.clip);
        break;
      case MujocoObsPart::Block::kCfrcExt:
        put(d_->cfrc_ext, 6, 6 * nb, p.clip);
        break;
    }
  }
  ADVSHIELD_CHECK(o == obs_.data() + obs_.size());
}

bool MujocoEnv::StateOk() const {
  for (int i = 0; i < m_->nq; ++i) {
    if (Bad(d_->qpos[i])) return false;
  }
  for (int i = 0; i < m_->nv; ++i) {
    if (Bad(d_->qvel[i])) return false;
  }
  return true;
}

bool MujocoEnv::Healthy() const { return !diverged_ && StateOk(); }

bool MujocoEnv::GymnasiumHealthy() const {
  const double* q = d_->qpos;
  const double* v = d_->qvel;
  switch (setup_->robot) {
    case MujocoRobot::kHopper: {
      if (!(q[1] > 0.7 && q[1] < std::numeric_limits<double>::infinity())) return false;
      if (!(q[2] > -0.2 && q[2] < 0.2)) return false;
      for (int i = 2; i < m_->nq; ++i) {
        if (!(q[i] > -100.0 && q[i] < 100.0)) return false;
      }
      for (int i = 0; i < m_->nv; ++i) {
        if (!(v[i] > -100.0 && v[i] < 100.0)) return false;
      }
      return true;
    }
    case MujocoRobot::kHalfCheetah:
      return true;
    case MujocoRobot::kAnt: {
      for (int i = 0; i < m_->nq; ++i) {
        if (!std::isfinite(q[i])) return false;
      }
      for (int i = 0; i < m_->nv; ++i) {
        if (!std::isfinite(v[i])) return false;
      }
      return q[2] >= 0.2 && q[2] <= 1.0;
    }
    case MujocoRobot::kHumanoid:
      return q[2] > 1.0 && q[2] < 2.0;
    case MujocoRobot::kCustom:
      if (!setup_->health_rule) return true;
      Variables(health_vars_);
      return setup_->health_rule->Holds(health_vars_);
  }
  return false;
}

void MujocoEnv::Reset(uint64_t seed) {
  Rng rng(seed);
  mj_resetData(m_, d_);
  const MujocoSetup& s = *setup_;
  for (int i = 0; i < m_->nq; ++i) {
    const double n = s.qpos_noise == MujocoSetup::Noise::kUniform ? rng.Uniform(-s.qpos_noise_scale, s.qpos_noise_scale)
                                                                  : s.qpos_noise_scale * rng.Normal();
    d_->qpos[i] = m_->qpos0[i] + n;
  }
  for (int i = 0; i < m_->nv; ++i) {
    d_->qvel[i] = s.qvel_noise == MujocoSetup::Noise::kUniform ? rng.Uniform(-s.qvel_noise_scale, s.qvel_noise_scale)
                                                               : s.qvel_noise_scale * rng.Normal();
  }
  for (int a : s.free_quat_adr) mju_normalize4(d_->qpos + a);
  diverged_ = false;
  Refresh(false);
}

void MujocoEnv::SetState(std::span<const double> state) {
  ADVSHIELD_CHECK(static_cast<int>(state.size()) == m_->nq + m_->nv);
  std::memcpy(d_->qpos, state.data(), sizeof(double) * m_->nq);
  std::memcpy(d_->qvel, state.data() + m_->nq, sizeof(double) * m_->nv);
  for (int a : setup_->free_quat_adr) mju_normalize4(d_->qpos + a);
  mju_zero(d_->ctrl, m_->nu);
  mju_zero(d_->act, m_->na);
  mju_zero(d_->qacc_warmstart, m_->nv);
  std::memset(d_->warning, 0, sizeof(d_->warning));
  diverged_ = false;
  Refresh(false);
}

void MujocoEnv::GetState(std::span<double> state) const {
  ADVSHIELD_CHECK(static_cast<int>(state.size()) == m_->nq + m_->nv);
  std::memcpy(state.data(), d_->qpos, sizeof(double) * m_->nq);
  std::memcpy(state.data() + m_->nq, d_->qvel, sizeof(double) * m_->nv);
}

StepResult MujocoEnv::DoStep(std::span<const double> action) {
  const MujocoSetup& s = *setup_;
  ADVSHIELD_CHECK(static_cast<int>(action.size()) == m_->nu);
  StepResult r;
  if (diverged_) {
    r.diverged = r.terminated = true;
    return r;
  }
  const double before = x_before_;
  double ctrl_sq = 0.0;
  for (int a = 0; a < m_->nu; ++a) {
    d_->ctrl[a] = action[a];
    ctrl_sq += action[a] * action[a];
  }
  std::memset(d_->warning, 0, sizeof(d_->warning));
  const double time_before = d_->time;
  for (int k = 0; k < s.frame_skip; ++k) mj_step(m_, d_);
  derived_fresh_ = positions_fresh_ = false;
  // MuJoCo answers a bad value with a warning and mj_resetData (time back to 0).
  int bad = d_->time < time_before ? 1 : 0;
  for (int w : {mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC, mjWARN_BADCTRL, mjWARN_CONTACTFULL, mjWARN_CNSTRFULL}) {
    bad += d_->warning[w].number;
  }
  if (bad > 0 || !StateOk()) {
    diverged_ = true;
    r.diverged = r.terminated = true;
    return r;
  }
  if (s.needs_cfrc_ext) mj_rnePostConstraint(m_, d_);
  const double after = ForwardPosition();
  double contact_cost = 0.0;
  if (s.contact_cost_weight > 0.0) {
    for (int i = 0; i < 6 * m_->nbody; ++i) {
      const double f = std::clamp(d_->cfrc_ext[i], -s.cfrc_clip, s.cfrc_clip);
      contact_cost += f * f;
    }
    contact_cost = std::min(s.contact_cost_weight * contact_cost, s.contact_cost_max);
  }
  bool healthy = GymnasiumHealthy();
  if (healthy && s.health_spec) {
    Variables(health_vars_);
    healthy = s.health_spec->Holds(health_vars_);
  }
  const double fall_cost = healthy ? 0.0 : s.fall_penalty;  // nonzero only with health=paper
  r.reward = s.forward_weight * (after - before) / s.dt + (healthy ? s.healthy_reward : 0.0) -
             s.ctrl_cost_weight * ctrl_sq - contact_cost - fall_cost;
  r.terminated = s.terminates && !healthy;
  ComputeObs();
  x_before_ = after;
  return r;
}

void MujocoEnv::Observe(std::span<double> obs) const {
  ADVSHIELD_CHECK(obs.size() == obs_.size());
  std::copy(obs_.begin(), obs_.end(), obs.begin());
}

void MujocoEnv::Variables(std::span<double> vars) const {
  ADVSHIELD_CHECK(static_cast<int>(vars.size()) == Spec().NumVars());
  EnsurePositions();
  const MujocoSetup& s = *setup_;
  size_t k = 0;
  double roll, pitch, yaw;
  BulletEuler(d_->xquat + 4 * s.torso, roll, pitch, yaw);
  vars[k++] = d_->xipos[3 * s.torso + 2];
  vars[k++] = pitch;
  if (s.three_d) {
    vars[k++] = roll;
    vars[k++] = yaw;
  }
  const size_t contact0 = k;
  for (size_t b = 0; b < s.contact_bodies.size(); ++b) vars[k++] = 0.0;
  for (int c = 0; c < d_->ncon; ++c) {
    const mjContact& con = d_->contact[c];
    int other;
    if (con.geom1 == s.floor_geom) {
      other = con.geom2;
    } else if (con.geom2 == s.floor_geom) {
      other = con.geom1;
    } else {
      continue;
    }
    const int body = m_->geom_bodyid[other];
    for (size_t b = 0; b < s.contact_bodies.size(); ++b) {
      if (s.contact_bodies[b] == body) vars[contact0 + b] = 1.0;
    }
  }
  for (int i = 0; i < m_->nq; ++i) vars[k++] = d_->qpos[i];
  for (int i = 0; i < m_->nv; ++i) vars[k++] = d_->qvel[i];
  ADVSHIELD_CHECK(k == vars.size());
}

const mjData& MujocoEnv::Data() const {
  EnsureDerived();
  return *d_;
}

// SimState layout: time, qpos, qvel, act, qacc_warmstart, ctrl, x_before, diverged, obs.
void MujocoEnv::Save(SimState& out) const {
  const int nq = m_->nq, nv = m_->nv, na = m_->na, nu = m_->nu;
  out.data.resize(static_cast<size_t>(1 + nq + nv + na + nv + nu + 2) + obs_.size());
  double* p = out.data.data();
  *p++ = d_->time;
  std::memcpy(p, d_->qpos, sizeof(double) * nq), p += nq;
  std::memcpy(p, d_->qvel, sizeof(double) * nv), p += nv;
  std::memcpy(p, d_->act, sizeof(double) * na), p += na;
  std::memcpy(p, d_->qacc_warmstart, sizeof(double) * nv), p += nv;
  std::memcpy(p, d_->ctrl, sizeof(double) * nu), p += nu;
  *p++ = x_before_;
  *p++ = diverged_ ? 1.0 : 0.0;
  std::copy(obs_.begin(), obs_.end(), p);
}

void MujocoEnv::Restore(const SimState& in) {
  const int nq = m_->nq, nv = m_->nv, na = m_->na, nu = m_->nu;
  ADVSHIELD_CHECK(in.data.size() == static_cast<size_t>(1 + nq + nv + na + nv + nu + 2) + obs_.size(),
                  "SimState of another env");
  const double* p = in.data.data();
  d_->time = *p++;
  std::memcpy(d_->qpos, p, sizeof(double) * nq), p += nq;
  std::memcpy(d_->qvel, p, sizeof(double) * nv), p += nv;
  std::memcpy(d_->act, p, sizeof(double) * na), p += na;
  std::memcpy(d_->qacc_warmstart, p, sizeof(double) * nv), p += nv;
  std::memcpy(d_->ctrl, p, sizeof(double) * nu), p += nu;
  x_before_ = *p++;
  diverged_ = *p++ != 0.0;
  std::copy(p, p + obs_.size(), obs_.begin());
  std::memset(d_->warning, 0, sizeof(d_->warning));
  Forward(true);
}

void MujocoEnv::Perturb(std::span<const int> dims, std::span<const double> delta) {
  ADVSHIELD_CHECK(dims.size() == delta.size());
  const int n = Spec().AttackDim();
  bool any = false;
  for (size_t k = 0; k < dims.size(); ++k) {
    ADVSHIELD_CHECK(dims[k] >= 0 && dims[k] < n, "attack dim out of range");
    any = any || delta[k] != 0.0;
  }
  if (!any) return;  // exactly the unperturbed state, observation and reward reference
  // Keep the forward-reward reference continuous: shift it by the position change.
  EnsurePositions();
  const double position_before = ForwardPosition();
  std::fill(dq_.begin(), dq_.end(), 0.0);
  for (size_t k = 0; k < dims.size(); ++k) {
    const MujocoAttackCoord& c = setup_->attack[static_cast<size_t>(dims[k])];
    switch (c.kind) {
      case MujocoAttackCoord::Kind::kScalarPos:
      case MujocoAttackCoord::Kind::kFreePos:
        d_->qpos[c.index] += delta[k];
        break;
      case MujocoAttackCoord::Kind::kVel:
        d_->qvel[c.index] += delta[k];
        break;
      case MujocoAttackCoord::Kind::kFreeRot:
        dq_[static_cast<size_t>(dims[k])] += delta[k];  // tangent dim index = dof index
        break;
    }
  }
  // One rotation q <- q * exp(w) per free joint, w = its three rotation deltas (body frame).
  for (size_t i = 0; i < setup_->attack.size(); ++i) {
    const MujocoAttackCoord& c = setup_->attack[i];
    if (c.kind != MujocoAttackCoord::Kind::kFreeRot || c.axis != 0) continue;
    const double* w = dq_.data() + i;
    if (w[0] != 0.0 || w[1] != 0.0 || w[2] != 0.0) mju_quatIntegrate(d_->qpos + c.index, w, 1.0);
  }
  const double reference = x_before_;
  Refresh(true);
  x_before_ = reference + (x_before_ - position_before);
}

void MujocoEnv::GetAttackVector(std::span<double> out) const {
  ADVSHIELD_CHECK(static_cast<int>(out.size()) == Spec().AttackDim());
  for (size_t i = 0; i < setup_->attack.size(); ++i) {
    const MujocoAttackCoord& c = setup_->attack[i];
    switch (c.kind) {
      case MujocoAttackCoord::Kind::kScalarPos:
      case MujocoAttackCoord::Kind::kFreePos:
        out[i] = d_->qpos[c.index];
        break;
      case MujocoAttackCoord::Kind::kVel:
        out[i] = d_->qvel[c.index];
        break;
      case MujocoAttackCoord::Kind::kFreeRot: {
        double r[3];
        QuatToRotVec(d_->qpos + c.index, r);
        out[i] = r[c.axis];
        break;
      }
    }
  }
}

void MujocoEnv::SetAttackVector(std::span<const double> in) {
  ADVSHIELD_CHECK(static_cast<int>(in.size()) == Spec().AttackDim());
  for (size_t i = 0; i < setup_->attack.size(); ++i) {
    const MujocoAttackCoord& c = setup_->attack[i];
    switch (c.kind) {
      case MujocoAttackCoord::Kind::kScalarPos:
      case MujocoAttackCoord::Kind::kFreePos:
        d_->qpos[c.index] = in[i];
        break;
      case MujocoAttackCoord::Kind::kVel:
        d_->qvel[c.index] = in[i];
        break;
      case MujocoAttackCoord::Kind::kFreeRot:
        if (c.axis == 2) {
          const double r[3] = {in[i - 2], in[i - 1], in[i]};
          RotVecToQuat(r, d_->qpos + c.index);
        }
        break;
    }
  }
  Refresh(true);
}

}  // namespace advshield

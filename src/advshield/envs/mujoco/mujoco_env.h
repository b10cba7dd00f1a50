// MuJoCo locomotion envs (hopper, half-cheetah, ant, humanoid) with the observation, reward,
// termination, reset noise and frame skip of Gymnasium's v5 environments
// (docs/mujoco.md) and the paper's safety predicates (docs/mujoco.md).
// docs/mujoco.md documents the semantics and every deliberate difference.
//
// Coordinates (nq, nv from the model; na = 0 for the four robots):
//   state   : qpos (nq) then qvel (nv)                          StateDim = nq + nv
//   attack  : tangent positions (nv) then velocities (nv)       AttackDim = 2 nv
//             (a free joint contributes x, y, z, rx, ry, rz: a rotation vector in the body
//             frame, applied as a small rotation so the quaternion stays unit)
//   vars    : z, pitch[, roll, yaw], contact_<body>..., <qpos coordinate>..., v_<dof>...
// One immutable mjModel is shared (shared_ptr<const mjModel>) by every copy of an env; each
// MujocoEnv owns one mjData. Step() is deterministic; Reset(seed) draws the Gymnasium noise
// from its own Rng.
#pragma once

#include <mujoco/mujoco.h>

#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "advshield/envs/env.h"

namespace advshield {

/// The four builtin robots, and a user's robot file (docs/mujoco-robots.md).
enum class MujocoRobot { kHopper, kHalfCheetah, kAnt, kHumanoid, kCustom };

/// One block of the observation vector, in order (the Gymnasium v5 layouts are lists of them).
struct MujocoObsPart {
  enum class Block : unsigned char {
    kQpos,          ///< qpos[skip..nq)
    kQvel,          ///< qvel[skip..nv)
    kCinert,        ///< cinert of bodies 1..nbody-1 (10 each)
    kCvel,          ///< cvel of bodies 1..nbody-1 (6 each, rotation first)
    kQfrcActuator,  ///< qfrc_actuator[skip..nv)
    kCfrcExt,       ///< cfrc_ext of bodies 1..nbody-1 (6 each, rotation first)
  };
  Block block = Block::kQpos;
  int skip = 0;                                           ///< Leading qpos entries or dofs left out.
  double clip = std::numeric_limits<double>::infinity();  ///< Each entry clipped to [-clip, clip].
};

/// The coordinate whose speed the forward reward pays for.
enum class MujocoForward : unsigned char {
  kRootX,   ///< qpos[0] (a planar robot's root slide)
  kTorsoX,  ///< x of the torso body's frame
  kComX,    ///< x of the whole robot's centre of mass
};

/// Loads (and caches per absolute path) an MJCF file. Throws InputError carrying MuJoCo's own
/// error message when the file does not compile. Thread-safe. Also silences MuJoCo's default
/// warning printer (the envs read the warning counters instead).
std::shared_ptr<const mjModel> LoadMjModel(const std::string& path);

/// What one perturbable (tangent) coordinate is.
struct MujocoAttackCoord {
  enum class Kind : unsigned char {
    kScalarPos,  ///< qpos[index] of a hinge or slide joint.
    kFreePos,    ///< qpos[index] of a free joint's position (world frame, m).
    kFreeRot,    ///< Component `axis` of a body-frame rotation of the quaternion at qpos[index].
    kVel,        ///< qvel[index].
  };
  Kind kind;
  int index;     ///< qpos or qvel address.
  int axis = 0;  ///< 0..2 for kFreeRot.
};

/// Everything an env instance needs that is shared and immutable.
struct MujocoSetup {
  MujocoRobot robot;
  std::shared_ptr<const mjModel> model;
  std::string model_path;
  int frame_skip = 1;
  double dt = 0.0;                                ///< timestep * frame_skip (s).
  int torso = 1;                                  ///< Body id of the torso.
  int floor_geom = 0;                             ///< Geom id of the floor plane.
  std::vector<MujocoObsPart> observation;         ///< The observation's blocks, in order.
  MujocoForward forward = MujocoForward::kRootX;  ///< What the forward reward differentiates.
  bool three_d = false;                           ///< Free-joint root (roll and yaw exist).
  bool needs_cfrc_ext = false;                    ///< cfrc_ext is observed or priced.
  /// kCustom: the health rule (a spec on the env's variables; null = always healthy).
  std::shared_ptr<const class Spec> health_rule;
  // Gymnasium v5 reward and health constants (docs/mujoco.md).
  double forward_weight = 1.0;
  double healthy_reward = 0.0;
  double ctrl_cost_weight = 0.0;
  double contact_cost_weight = 0.0;  ///< Price of sum(clip(cfrc_ext)^2) (Ant, Humanoid).
  double contact_cost_max = 0.0;     ///< Cap of the contact cost.
  double cfrc_clip = 0.0;            ///< |cfrc_ext| clip in the contact cost and the observation.
  bool terminates = true;            ///< HalfCheetah never terminates.
  /// Option health=paper: also unhealthy (no healthy reward; terminated) where the env's default
  /// (the paper's) safety spec fails, to train controllers for that spec. Null: Gymnasium's rule.
  std::shared_ptr<const class Spec> health_spec;
  /// Option fall_penalty (with health=paper): reward subtracted on the unhealthy step that ends an episode.
  double fall_penalty = 0.0;
  // Reset noise: uniform +-scale (kUniform) or scale * N(0, 1) (kNormal).
  enum class Noise : unsigned char { kUniform, kNormal };
  Noise qpos_noise = Noise::kUniform, qvel_noise = Noise::kUniform;
  double qpos_noise_scale = 0.0, qvel_noise_scale = 0.0;
  std::vector<int> contact_bodies;        ///< Body ids with a contact_<body> variable, in order.
  std::vector<int> free_quat_adr;         ///< qpos address of every free-joint quaternion.
  std::vector<MujocoAttackCoord> attack;  ///< One per attack dim (2 nv).
  double total_mass = 0.0;                ///< Sum of body masses (kg).
};

/// What turns an MJCF model into a locomotion env: the builtin robots' Gymnasium v5 rules
/// (BuiltinRobotRules) or a user's robot file (docs/mujoco-robots.md).
struct MujocoRobotRules {
  MujocoRobot robot = MujocoRobot::kCustom;
  std::string name;                          ///< The env's name.
  std::string description;                   ///< EnvSpec::description.
  std::string default_spec;                  ///< The safety spec (the env's default).
  std::map<std::string, std::string> specs;  ///< More named specs.
  std::string health;                        ///< kCustom: the health rule as spec text ("" = always healthy).
  int frame_skip = 1;                        ///< Simulator steps per env step.
  int horizon = 1000;                        ///< Episode length (env steps).
  std::string torso = "torso";               ///< Body whose COM height and orientation give z, pitch, roll, yaw.
  std::string floor = "floor";               ///< Geom the contact_<body> variables test against.
  std::vector<MujocoObsPart> observation;
  MujocoForward forward = MujocoForward::kRootX;
  double forward_weight = 1.0;       ///< Reward per m/s of forward speed.
  double healthy_reward = 0.0;       ///< Reward per healthy step.
  double ctrl_cost_weight = 0.0;     ///< Price of sum(action^2).
  double contact_cost_weight = 0.0;  ///< Price of sum(clip(cfrc_ext)^2); 0 = no contact cost.
  double contact_cost_max = std::numeric_limits<double>::infinity();  ///< Cap of the contact cost.
  double cfrc_clip = std::numeric_limits<double>::infinity();         ///< |cfrc_ext| clip in the contact cost.
  bool terminates = true;                                             ///< Whether an unhealthy state ends the episode.
  MujocoSetup::Noise qpos_noise = MujocoSetup::Noise::kUniform, qvel_noise = MujocoSetup::Noise::kUniform;
  double qpos_noise_scale = 0.0, qvel_noise_scale = 0.0;
  Names attack_filter;  ///< Default attack filter; empty = every attack dim but the root's x (and y).
  std::string notes;    ///< Appended to EnvSpec::notes.
};

/// The Gymnasium v5 rules of a builtin robot (docs/mujoco.md "Env semantics") and the paper's spec.
MujocoRobotRules BuiltinRobotRules(MujocoRobot robot);

/// Builds the setup and the EnvSpec of the robot `rules` describe from the model file `path`.
/// InputError when the model lacks the torso body or the floor geom, or has a ball joint.
void BuildMujocoSetup(const MujocoRobotRules& rules, const std::string& path, std::shared_ptr<const MujocoSetup>& setup,
                      std::shared_ptr<const EnvSpec>& spec);

/// One simulator instance of a MuJoCo robot.
class MujocoEnv final : public Env {
 public:
  MujocoEnv(std::shared_ptr<const EnvSpec> spec, std::shared_ptr<const MujocoSetup> setup);
  ~MujocoEnv() override;
  MujocoEnv& operator=(const MujocoEnv&) = delete;

  /// mj_resetData, then Gymnasium's noise (drawn from Rng(seed)) on qpos0 and zero qvel,
  /// free-joint quaternions renormalised, then mj_forward.
  void Reset(uint64_t seed) override;
  /// Writes qpos, qvel (free-joint quaternions renormalised); ctrl, act and the warm start
  /// are zeroed (time is kept), then mj_forward, as after a Gymnasium reset.
  void SetState(std::span<const double> state) override;
  void GetState(std::span<double> state) const override;
  /// ctrl = action (MuJoCo clamps it to ctrlrange inside), frame_skip x mj_step, then
  /// Gymnasium's reward and termination; divergence (MuJoCo bad-value warnings, non-finite
  /// state) sets StepResult::diverged, makes Healthy() false and gives reward 0.
  StepResult DoStep(std::span<const double> action) override;
  /// The Gymnasium v5 observation (computed by the last Step/Reset/SetState/Perturb).
  void Observe(std::span<double> obs) const override;
  /// The spec variables of the current state. After a Step, the position stage of mj_forward
  /// (mj_kinematics, mj_comPos, mj_collision) is rerun first: poses and contacts are current.
  void Variables(std::span<double> vars) const override;
  /// time, qpos, qvel, act, qacc_warmstart, ctrl plus the env's bookkeeping (forward-reward
  /// reference, divergence flag, observation): Restore(Save()) replays bit-exactly.
  void Save(SimState& out) const override;
  void Restore(const SimState& in) override;
  /// Moves attack coordinates: hinge/slide/free-position/velocity dims add delta; the rotation
  /// dims w = (rx, ry, rz) of a free joint rotate its quaternion once, q <- q exp(w) in the
  /// body frame (stays unit). All-zero deltas change nothing at all. ctrl and warm start are
  /// kept; the observation is recomputed from fresh derived data and the forward-reward
  /// reference moves with the position.
  void Perturb(std::span<const int> dims, std::span<const double> delta) override;
  /// Tangent coordinates: joint values, free-joint position and rotation vector (log of the
  /// quaternion, |r| <= pi), then qvel.
  void GetAttackVector(std::span<double> out) const override;
  /// Inverse of GetAttackVector (rotation vectors exponentiated); ctrl and warm start kept.
  void SetAttackVector(std::span<const double> in) override;
  /// False after a divergence or when qpos/qvel hold a non-finite or huge (> 1e10) value.
  bool Healthy() const override;
  std::unique_ptr<Env> Clone() const override;

  /// Gymnasium's health rule (docs/mujoco.md) on the current qpos/qvel.
  bool GymnasiumHealthy() const;
  const MujocoSetup& Setup() const { return *setup_; }
  const mjModel& Model() const { return *setup_->model; }
  /// The simulator data; derived quantities are recomputed first (mj_forward, state kept).
  const mjData& Data() const;

 private:
  MujocoEnv(const MujocoEnv& other);
  // mj_forward with qpos and (if keep_warmstart) qacc_warmstart restored afterwards, so the
  // state that the next mj_step sees is untouched.
  void Forward(bool keep_warmstart) const;
  void EnsureDerived() const;    // full mj_forward if stale
  void EnsurePositions() const;  // kinematics + com + collision if stale
  // After the state changed outside Step: forward (+ contact forces), observation, reference.
  void Refresh(bool keep_warmstart);
  void ComputeObs();
  double ForwardPosition() const;  // the x the forward reward differentiates
  bool StateOk() const;

  std::shared_ptr<const MujocoSetup> setup_;
  const mjModel* m_;
  mjData* d_;
  std::vector<double> obs_;
  double x_before_ = 0.0;
  bool diverged_ = false;
  mutable bool derived_fresh_ = false;                 // everything mj_forward computes is current
  mutable bool positions_fresh_ = false;               // poses and contacts are current
  mutable std::vector<double> keep_qpos_, keep_warm_;  // Forward() scratch
  std::vector<double> dq_;                             // Perturb scratch (nv)
  mutable std::vector<double> health_vars_;            // Step scratch for health=paper (NumVars)
};

}  // namespace advshield

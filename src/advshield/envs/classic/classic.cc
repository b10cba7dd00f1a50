// The four classic-control benchmarks of the paper (docs/envs.md and docs/f16.md).
// Defaults are the paper's Appendix A.1 sets and Table 1 horizons; option variant=vrl
// selects the VRL artifact's sets where they differ.
#include <Eigen/Dense>

#include "advshield/core/error.h"
#include "advshield/envs/classic/helicopter_data.h"
#include "advshield/envs/classic/linear_env.h"
#include "advshield/envs/registry.h"

namespace advshield {

namespace {

const std::map<std::string, std::string> kClassicOptions = {
    {"variant", "paper (default: the paper's initial and safe sets) | vrl (the VRL artifact's)"},
    {"clip", "all (default: VRL's rule, clip only if every component is out of bounds) | each (component-wise)"},
};

struct Common {
  std::string variant;
  ActionClip clip;
};

Common ReadCommon(const std::string& name, const EnvOptions& options, EnvSpec& spec) {
  OptionReader reader(name, options);
  Common c;
  c.variant = reader.Choice("variant", "paper", {"paper", "vrl"});
  c.clip =
      reader.Choice("clip", "all", {"all", "each"}) == "all" ? ActionClip::kAllComponents : ActionClip::kEachComponent;
  reader.Finish();
  spec.options = {{"variant", c.variant}, {"clip", c.clip == ActionClip::kAllComponents ? "all" : "each"}};
  return c;
}

std::unique_ptr<Env> Finish(EnvSpec spec, LinearSystem sys) {
  FillLinearSpec(spec, sys);
  return std::make_unique<LinearEnv>(std::make_shared<const EnvSpec>(std::move(spec)),
                                     std::make_shared<const LinearSystem>(std::move(sys)));
}

std::unique_ptr<Env> MakePendulum(const EnvOptions& options) {
  EnvSpec spec;
  spec.name = "pendulum";
  spec.description = "inverted pendulum, m = l = 1, g = 10, Euler dt = 0.01 s (VRL pendulum_continuous)";
  const Common c = ReadCommon(spec.name, options, spec);
  LinearSystem s;
  s.A = Mat{{0.0, 1.0}, {10.0, 0.0}};
  s.B = Mat{{0.0}, {1.0}};
  s.continuous = true;
  s.dt = 0.01;
  s.safe_set = Box::Uniform(2, -0.5, 0.5);
  s.q_diag = Vec::Ones(2);
  s.r_diag = Vec::Constant(1, 0.005);
  s.bad_reward = -900.0;
  s.clip = c.clip;
  s.aliases = {{"theta", 0}, {"theta_dot", 1}};
  const double init = c.variant == "vrl" ? 0.35 : 0.3;
  spec.initial_set = Box::Uniform(2, -init, init);
  spec.action_bounds = Box::Uniform(1, -15.0, 15.0);
  spec.horizon = 200;
  spec.notes = "x0 = theta (rad, upright 0), x1 = theta_dot (rad/s); init |x| < 0.3 (paper) or 0.35 (vrl)";
  return Finish(std::move(spec), std::move(s));
}

std::unique_ptr<Env> MakePlatoon4(const EnvOptions& options) {
  EnvSpec spec;
  spec.name = "car-platoon-4";
  spec.description = "4-car platoon, discrete time (dt = 0.1 s folded in), deviation coordinates (VRL 4-car-platoon)";
  const Common c = ReadCommon(spec.name, options, spec);
  LinearSystem s;
  s.A = Mat::Identity(7, 7);
  s.A(1, 2) = s.A(3, 4) = s.A(5, 6) = 0.1;
  s.B = Mat::Zero(7, 4);
  s.B(0, 0) = 0.1;
  s.B(2, 0) = 0.1, s.B(2, 1) = -0.1;
  s.B(4, 1) = 0.1, s.B(4, 2) = -0.1;
  s.B(6, 2) = 0.1, s.B(6, 3) = -0.1;
  s.continuous = false;
  s.dt = 0.1;
  Vec hi(7);
  hi << 2.0, 0.5, 0.35, 0.5, 1.0, 0.5, 1.0;
  s.safe_set = Box{-hi, hi};
  s.q_diag = Vec::Ones(7);
  s.r_diag = Vec::Constant(4, 0.0005);
  s.bad_reward = -900.0;
  s.clip = c.clip;
  spec.initial_set = Box::Uniform(7, -0.1, 0.1);
  spec.action_bounds = Box::Uniform(4, -10.0, 10.0);
  spec.horizon = 1000;
  spec.notes =
      "x0 lead speed, x1/x3/x5 gaps, x2/x4/x6 relative speeds, all minus origin [20,1,0,1,0,1,0]; "
      "paper and VRL sets agree";
  return Finish(std::move(spec), std::move(s));
}

std::unique_ptr<Env> MakePlatoon8(const EnvOptions& options) {
  EnvSpec spec;
  spec.name = "car-platoon-8";
  spec.description = "8-car platoon, continuous time, Euler dt = 0.01 s, deviation coordinates (VRL 8-car-platoon)";
  const Common c = ReadCommon(spec.name, options, spec);
  LinearSystem s;
  s.A = Mat::Zero(15, 15);
  s.B = Mat::Zero(15, 8);
  s.B(0, 0) = 1.0;
  for (int i = 1; i <= 7; ++i) {
    s.A(2 * i - 1, 2 * i) = 1.0;
    s.B(2 * i, i - 1) = 1.0;
    s.B(2 * i, i) = -1.0;
  }
  s.continuous = true;
  s.dt = 0.01;
  Vec hi(15), lo(15);
  hi(0) = 2.0;
  for (int i = 1; i <= 7; ++i) {
    hi(2 * i - 1) = 0.5;
    hi(2 * i) = 1.0;
  }
  lo = -hi;
  if (c.variant == "vrl") lo(1) = -0.9;
  s.safe_set = Box{lo, hi};
  s.q_diag = Vec::Ones(15);
  s.r_diag = Vec::Ones(8);
  s.bad_reward = -1000.0;
  s.clip = c.clip;
  spec.initial_set = Box::Uniform(15, -0.1, 0.1);
  spec.action_bounds = Box::Uniform(8, -10.0, 10.0);
  spec.horizon = 2000;
  spec.notes =
      "x0 lead speed, odd x gaps, even x>0 relative speeds (deviations from [20,1,0,...]); "
      "variant=vrl widens the first gap's lower bound to -0.9";
  return Finish(std::move(spec), std::move(s));
}

// The input matrix is not published. The closed-loop A = [[Ap + Bp Dc Cp, Bp Cc], [Bc Cp, Ac]]
// couples the 20 controller states into the 8 plant rows only through Bp, so the column space
// of A[0:8, 8:28] is the plant's input space. Its rank is 4 (singular values 52.9, 28.7, 17.2,
// 3.87, then < 1e-11), matching a helicopter's four controls (collective, two cyclics, tail
// rotor). We take B = [U4; 0] with U4 the four leading left singular vectors of that block
// (orthonormal directions, sign fixed so that each column's largest entry is positive): the RL
// action adds to the plant's inputs on top of the benchmark's own controller.
Mat HelicopterInputMatrix(const Mat& A) {
  const Mat block = A.block(0, 8, 8, 20);
  Eigen::JacobiSVD<Mat> svd(block, Eigen::ComputeThinU);
  Mat B = Mat::Zero(28, 4);
  for (int j = 0; j < 4; ++j) {
    Vec col = svd.matrixU().col(j);
    Eigen::Index imax;
    col.cwiseAbs().maxCoeff(&imax);
    if (col(imax) < 0) col = -col;
    B.block(0, j, 8, 1) = col;
  }
  return B;
}

std::unique_ptr<Env> MakeHelicopter(const EnvOptions& options) {
  EnvSpec spec;
  spec.name = "helicopter";
  spec.description = "28-state helicopter (SpaceEx closed loop: 8 plant + 20 controller states), Euler dt = 0.01 s";
  const Common c = ReadCommon(spec.name, options, spec);
  LinearSystem s;
  s.A = Eigen::Map<const Eigen::Matrix<double, 28, 28, Eigen::RowMajor>>(kHelicopterA);
  s.B = HelicopterInputMatrix(s.A);
  s.continuous = true;
  s.dt = 0.01;
  Vec hi = Vec::Constant(28, 8.0);
  hi(13) = 10.0;
  hi(14) = 9.0;
  s.safe_set = Box{-hi, hi};
  s.q_diag = Vec::Ones(28);
  s.r_diag = Vec::Ones(4);
  s.bad_reward = -1000.0;
  s.clip = c.clip;
  Vec init(28);
  init.head(8).setConstant(0.002);
  init.tail(20).setConstant(0.0023);
  spec.initial_set = Box{-init, init};
  spec.action_bounds = Box::Uniform(4, -1.0, 1.0);
  spec.horizon = 2000;
  spec.reconstructed = true;
  spec.notes =
      "RECONSTRUCTED: the paper's input matrix, action bounds, dt and costs are unpublished; "
      "B = 4 leading left singular vectors of the plant/controller coupling block A[0:8,8:28], "
      "u in [-1,1]^4, Q = I, R = I, bad reward -1000 (docs/envs.md)";
  (void)c.variant;  // the paper's sets are the only published ones
  return Finish(std::move(spec), std::move(s));
}

}  // namespace

void RegisterClassicEnvs(std::vector<EnvEntry>& r) {
  r.push_back({"pendulum", "inverted pendulum (2 states, 1 torque)", kClassicOptions, MakePendulum});
  r.push_back({"car-platoon-4", "4-car platoon (7 states, 4 accelerations)", kClassicOptions, MakePlatoon4});
  r.push_back({"car-platoon-8", "8-car platoon (15 states, 8 accelerations)", kClassicOptions, MakePlatoon8});
  r.push_back(
      {"helicopter", "28-state helicopter, reconstructed input matrix (4 inputs)", kClassicOptions, MakeHelicopter});
}

}  // namespace advshield

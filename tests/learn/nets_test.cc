#include "advshield/learn/nets.h"

#include <gtest/gtest.h>
#include <torch/script.h>

#include <cmath>
#include <filesystem>

#include "../cli/cli_test_util.h"
#include "../temp_dir.h"
#include "advshield/core/error.h"
#include "advshield/envs/registry.h"
#include "advshield/learn/torchscript_policy.h"

namespace advshield::learn {
namespace {

namespace fs = std::filesystem;

TEST(Nets, EigenForwardMatchesLibtorch) {
  torch::manual_seed(3);
  for (Activation act : {Activation::kTanh, Activation::kRelu}) {
    Mlp net(5, std::vector<int>{64, 32}, 3, act);
    MlpPolicyData d;
    ExportMlp(*net, d);
    d.squash = OutputSquash::kNone;
    const MlpPolicy policy(d);
    const torch::Tensor x = torch::randn({100, 5}) * 2.0;
    const torch::Tensor y = net->forward(x).detach().contiguous();
    MatF in(5, 100);
    for (int j = 0; j < 100; ++j)
      for (int i = 0; i < 5; ++i) in(i, j) = x[j][i].item<float>();
    const MatF out = policy.ForwardRaw(in);
    double max_err = 0.0;
    for (int j = 0; j < 100; ++j)
      for (int i = 0; i < 3; ++i) max_err = std::max(max_err, std::abs(double(out(i, j)) - y[j][i].item<double>()));
    EXPECT_LT(max_err, 1e-5) << ActivationName(act);
    // Single-observation path too (double in/out, squash none, no normalisation).
    ActContext ctx;
    double o[5], a[3];
    for (int i = 0; i < 5; ++i) o[i] = in(i, 7);
    policy.Act(o, a, ctx);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(a[i], y[7][i].item<double>(), 1e-5);
  }
}

TEST(Nets, ExportKeepsMeanRowsOfATwoHeadedActor) {
  torch::manual_seed(1);
  Mlp net(3, std::vector<int>{8}, 4, Activation::kRelu);  // 2 means + 2 log-stds
  MlpPolicyData d;
  ExportMlp(*net, d, 2);
  ASSERT_EQ(d.weights.back().rows(), 2);
  d.squash = OutputSquash::kNone;
  const torch::Tensor x = torch::randn({4, 3});
  const torch::Tensor y = net->forward(x).detach();
  MatF in(3, 4);
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 3; ++i) in(i, j) = x[j][i].item<float>();
  const MatF out = MlpPolicy(d).ForwardRaw(in);
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 2; ++i) EXPECT_NEAR(out(i, j), y[j][i].item<float>(), 1e-5);
}

TEST(Losses, PpoClippedLossOnAConstructedBatch) {
  // ratios 1.5, 0.5, 1.1, 0.7 with advantages +1, +1, -2, -1 and clip 0.2:
  //  min(1.5, 1.2) = 1.2;  min(0.5, 0.8) = 0.5;  min(-2.2, -2.2) = -2.2;  min(-0.7, -0.8) = -0.8
  const torch::Tensor ratio = torch::tensor({1.5, 0.5, 1.1, 0.7}, torch::kFloat64);
  const torch::Tensor old_logp = torch::tensor({-1.0, 0.3, 2.0, -0.2}, torch::kFloat64);
  const torch::Tensor adv = torch::tensor({1.0, 1.0, -2.0, -1.0}, torch::kFloat64);
  const torch::Tensor loss = PpoClippedLoss(old_logp + torch::log(ratio), old_logp, adv, 0.2);
  EXPECT_NEAR(loss.item<double>(), -(1.2 + 0.5 - 2.2 - 0.8) / 4.0, 1e-12);
  // Value clipping: old 1, new 2, clip 0.5 -> prediction 1.5; target 3 -> (1.5)^2.
  const torch::Tensor v = torch::tensor({2.0}, torch::kFloat64), vo = torch::tensor({1.0}, torch::kFloat64),
                      ret = torch::tensor({3.0}, torch::kFloat64);
  EXPECT_NEAR(PpoValueLoss(v, vo, ret, 0.5).item<double>(), 2.25, 1e-12);
  EXPECT_NEAR(PpoValueLoss(v, vo, ret, 0.0).item<double>(), 1.0, 1e-12);
}

TEST(Losses, GaussianAndSquashedLogProb) {
  const torch::Tensor x = torch::tensor({{0.5, -1.0}}, torch::kFloat64);
  const torch::Tensor mean = torch::tensor({{0.0, 1.0}}, torch::kFloat64);
  const torch::Tensor log_std = torch::tensor({{0.0, std::log(2.0)}}, torch::kFloat64);
  const double expect =
      (-0.5 * 0.25 - 0.5 * std::log(2 * M_PI)) + (-0.5 * 1.0 - std::log(2.0) - 0.5 * std::log(2 * M_PI));
  EXPECT_NEAR(GaussianLogProb(x, mean, log_std).item<double>(), expect, 1e-12);
  // Squashed: a = tanh(u), logp = logN(u) - sum log(1 - tanh(u)^2).
  const torch::Tensor eps = torch::tensor({{0.5, -1.0}}, torch::kFloat64);
  auto [a, logp] = SquashedGaussianSample(mean, log_std, eps);
  const double u0 = 0.5, u1 = 1.0 + 2.0 * -1.0;
  EXPECT_NEAR(a[0][0].item<double>(), std::tanh(u0), 1e-12);
  EXPECT_NEAR(a[0][1].item<double>(), std::tanh(u1), 1e-12);
  const double lp = (-0.5 * 0.25 - 0.5 * std::log(2 * M_PI)) + (-0.5 * 1.0 - std::log(2.0) - 0.5 * std::log(2 * M_PI)) -
                    std::log(1 - std::tanh(u0) * std::tanh(u0)) - std::log(1 - std::tanh(u1) * std::tanh(u1));
  EXPECT_NEAR(logp.item<double>(), lp, 1e-10);
}

TEST(Losses, SacTemperatureUpdate) {
  // d loss / d log_alpha = -mean(logp + target_entropy). logp = {-0.5, 0.5, 1.5}, H* = -1:
  // mean(logp) + H* = 0.5 - 1 = -0.5, gradient +0.5; one SGD step of lr 0.1 lowers log_alpha by 0.05.
  torch::Tensor log_alpha = torch::zeros({1}, torch::requires_grad());
  torch::optim::SGD opt({log_alpha}, torch::optim::SGDOptions(0.1));
  const torch::Tensor logp = torch::tensor({-0.5f, 0.5f, 1.5f}, torch::requires_grad());
  const torch::Tensor loss = SacAlphaLoss(log_alpha, logp, -1.0);
  EXPECT_NEAR(loss.item<float>(), 0.0f, 1e-7);  // log_alpha = 0
  opt.zero_grad();
  loss.backward();
  EXPECT_NEAR(log_alpha.grad().item<float>(), 0.5f, 1e-6);
  EXPECT_FALSE(logp.grad().defined() && logp.grad().abs().sum().item<float>() != 0.0f);  // detached
  opt.step();
  EXPECT_NEAR(log_alpha.item<float>(), -0.05f, 1e-6);
}

TEST(Losses, Td3TargetSmoothing) {
  // std 0.2, clip 0.5: eps 1 -> +0.2; eps -4 -> -0.8 clipped to -0.5; eps 3 on a = 0.9 -> 1.5 -> action clip 1.
  const torch::Tensor a = torch::tensor({0.0, 0.0, 0.9}, torch::kFloat64);
  const torch::Tensor eps = torch::tensor({1.0, -4.0, 3.0}, torch::kFloat64);
  const torch::Tensor s = Td3SmoothedAction(a, eps, 0.2, 0.5);
  EXPECT_NEAR(s[0].item<double>(), 0.2, 1e-12);
  EXPECT_NEAR(s[1].item<double>(), -0.5, 1e-12);
  EXPECT_NEAR(s[2].item<double>(), 1.0, 1e-12);
}

/// A 2 -> 4 (tanh) -> 1 TorchScript module built in C++ (no Python needed).
void WriteCppTorchScript(const std::string& path) {
  torch::jit::Module m("Fixture");
  m.register_parameter("w1", torch::tensor({{1.0f, 0.5f}, {-0.5f, 1.0f}, {0.25f, -0.25f}, {2.0f, 0.0f}}), false);
  m.register_parameter("b1", torch::tensor({0.1f, -0.1f, 0.0f, 0.2f}), false);
  m.register_parameter("w2", torch::tensor({{-3.0f, 1.0f, 2.0f, -0.5f}}), false);
  m.register_parameter("b2", torch::tensor({0.3f}), false);
  m.define(R"(
    def forward(self, x):
        return torch.matmul(torch.tanh(torch.matmul(x, self.w1.t()) + self.b1), self.w2.t()) + self.b2
  )");
  m.save(path);
}

double FixtureAction(double th, double thd) {
  const double h[4] = {std::tanh(th + 0.5 * thd + 0.1), std::tanh(-0.5 * th + thd - 0.1),
                       std::tanh(0.25 * th - 0.25 * thd), std::tanh(2.0 * th + 0.2)};
  return -3.0 * h[0] + h[1] + 2.0 * h[2] - 0.5 * h[3] + 0.3;
}

void CheckFixture(const std::string& path) {
  const auto env = MakeEnv("pendulum");
  const auto policy = LoadTorchScriptPolicy(path, *env);
  ActContext ctx;
  const double o[2] = {0.2, -0.3};
  double a = 0.0;
  policy->Act(o, std::span<double>(&a, 1), ctx);
  EXPECT_NEAR(a, FixtureAction(0.2, -0.3), 1e-5);
  Mat obs{{0.1, -0.2, 0.3}, {0.0, 0.4, -0.1}};
  Mat acts;
  const std::vector<ActContext*> contexts(3, &ctx);
  policy->ActBatch(obs, acts, contexts);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(acts(0, j), FixtureAction(obs(0, j), obs(1, j)), 1e-5);
  // Wrong env: the module outputs 1 number, car-platoon-4 has 7 obs -> forward fails clearly.
  const auto platoon = MakeEnv("car-platoon-4");
  try {
    LoadTorchScriptPolicy(path, *platoon);
    ADD_FAILURE() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  // Through the CLI (the .pt loader is registered by the executable).
  const auto r = testing::RunCli("rollout --env pendulum --policy " + path + " --episodes 2 --quiet --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("torchscript"), std::string::npos);
}

TEST(TorchScript, ModuleBuiltInCppRollsOut) {
  const testing::ScopedTempDir tmp("nets_test_cpp");
  const fs::path& dir = tmp.path();
  const std::string path = (dir / "fixture.pt").string();
  WriteCppTorchScript(path);
  CheckFixture(path);
  // Not a TorchScript file.
  const std::string junk = (dir / "junk.pt").string();
  { std::ofstream(junk) << "not a zip"; }
  const auto env = MakeEnv("pendulum");
  try {
    LoadTorchScriptPolicy(junk, *env);
    ADD_FAILURE() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot load TorchScript policy"), std::string::npos) << e.what();
  }
}

TEST(TorchScript, ModuleFromPythonScriptRollsOut) {
  if (std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "/usr/bin/python3 has no torch module (apt install python3-torch); skipping the Python fixture";
  }
  const testing::ScopedTempDir tmp("nets_test_py");
  const fs::path& dir = tmp.path();
  const std::string path = (dir / "fixture.pt").string();
  const std::string cmd =
      "/usr/bin/python3 " + std::string(ADVSHIELD_SOURCE_DIR) + "/scripts/make_torchscript_fixture.py " + path;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  CheckFixture(path);
}

}  // namespace
}  // namespace advshield::learn

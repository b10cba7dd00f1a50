#include "advshield/learn/flat_params.h"

#include <gtest/gtest.h>

#include "advshield/core/error.h"
#include "advshield/learn/nets.h"
#include "advshield/learn/trainer.h"

namespace advshield::learn::detail {
namespace {

Mlp SmallNet(uint64_t seed) {
  torch::manual_seed(seed);
  return Mlp(3, std::vector<int>{5, 4}, 2, Activation::kTanh);
}

torch::Tensor Loss(Mlp& net, const torch::Tensor& x) { return (net->forward(x) - 0.3).pow(2).mean(); }

TEST(FlatParams, ParametersAreViewsAndBackwardFillsTheFlatGradient) {
  Mlp net = SmallNet(1);
  const torch::Tensor before = torch::cat({net->parameters()[0].flatten(), net->parameters()[1].flatten()}).clone();
  FlatParams flat(net->parameters());
  int64_t total = 0;
  for (const auto& p : net->parameters()) total += p.numel();
  ASSERT_EQ(flat.Size(), total);  // 3*5+5 + 5*4+4 + 4*2+2 = 54
  EXPECT_EQ(total, 54);
  EXPECT_TRUE(torch::equal(flat.Values().narrow(0, 0, before.numel()), before));  // values kept, in order
  {
    torch::NoGradGuard ng;
    flat.Values()[0] = 7.0f;
  }
  EXPECT_EQ(net->parameters()[0].flatten()[0].item<float>(), 7.0f);
  // The gradient lands in Grads(), equal to the gradient of the same network unpacked.
  const torch::Tensor x = torch::linspace(-1.0, 1.0, 12).view({4, 3});
  Mlp plain = SmallNet(1);
  {
    torch::NoGradGuard ng;
    plain->parameters()[0].flatten()[0] = 7.0f;
  }
  Loss(plain, x).backward();
  flat.ZeroGrad();
  Loss(net, x).backward();
  std::vector<torch::Tensor> grads;
  for (const auto& p : plain->parameters()) grads.push_back(p.grad().flatten());
  EXPECT_TRUE(torch::allclose(flat.Grads(), torch::cat(grads), 1e-6, 1e-7));
  // Without requires_grad the parameters get no gradient, but the input still does.
  flat.ZeroGrad();
  flat.RequireGrad(false);
  const torch::Tensor xi = x.clone().requires_grad_(true);
  Loss(net, xi).backward();
  flat.RequireGrad(true);
  EXPECT_EQ(flat.Grads().abs().sum().item<float>(), 0.0f);
  ASSERT_TRUE(xi.grad().defined());
  EXPECT_GT(xi.grad().abs().sum().item<float>(), 0.0f);
}

TEST(FlatParams, PolyakAveragesEveryParameter) {
  torch::nn::Linear a(2, 1), b(2, 1);
  {
    torch::NoGradGuard g;
    a->weight.copy_(torch::tensor({{1.0f, 2.0f}}));
    a->bias.fill_(4.0f);
    b->weight.copy_(torch::tensor({{3.0f, -2.0f}}));
    b->bias.fill_(0.0f);
  }
  FlatParams target(a->parameters()), source(b->parameters());
  PolyakUpdate(target, source, 0.25);  // 0.75 target + 0.25 source
  EXPECT_FLOAT_EQ(a->weight[0][0].item<float>(), 1.5f);
  EXPECT_FLOAT_EQ(a->weight[0][1].item<float>(), 1.0f);
  EXPECT_FLOAT_EQ(a->bias[0].item<float>(), 3.0f);
  EXPECT_FLOAT_EQ(b->weight[0][0].item<float>(), 3.0f);  // source untouched
}

// The packed Adam is torch::optim::Adam: the same trajectory of parameters over many steps.
TEST(FlatParams, AdamFollowsTorchAdam) {
  Mlp reference = SmallNet(2), packed = SmallNet(2);
  torch::optim::Adam torch_adam(reference->parameters(), torch::optim::AdamOptions(3e-3).eps(1e-8));
  FlatParams flat(packed->parameters());
  FlatAdam adam(flat, 3e-3, 1e-8);
  for (int step = 0; step < 200; ++step) {
    const torch::Tensor x = torch::linspace(-1.0, 1.0, 12).view({4, 3}) * (1.0 + 0.01 * step);
    torch_adam.zero_grad();
    Loss(reference, x).backward();
    torch_adam.step();
    flat.ZeroGrad();
    Loss(packed, x).backward();
    adam.Step();
  }
  EXPECT_EQ(adam.Steps(), 200);
  const auto rp = reference->parameters(), pp = packed->parameters();
  for (size_t k = 0; k < rp.size(); ++k) EXPECT_TRUE(torch::allclose(rp[k], pp[k], 1e-5, 1e-6)) << k;
  // 200 steps moved the parameters well beyond that tolerance.
  const Mlp start = SmallNet(2);
  EXPECT_GT((start->parameters()[0] - pp[0]).abs().max().item<float>(), 0.05f);
}

TEST(FlatParams, RepackAfterLoadingAModuleAndAdamStateRoundTrips) {
  Mlp a = SmallNet(3), b = SmallNet(4);
  FlatParams fa(a->parameters()), fb(b->parameters());
  FlatAdam adam_a(fa, 1e-2, 1e-8), adam_b(fb, 1e-2, 1e-8);
  const torch::Tensor x = torch::linspace(-1.0, 1.0, 12).view({4, 3});
  for (int s = 0; s < 3; ++s) {
    fa.ZeroGrad();
    Loss(a, x).backward();
    adam_a.Step();
  }
  torch::serialize::OutputArchive out;
  SaveModule(out, "net", a);
  adam_a.Save(out, "adam");
  std::stringstream bytes;
  out.save_to(bytes);
  torch::serialize::InputArchive in;
  in.load_from(bytes);
  LoadModule(in, "net", b);
  fb.Repack();
  adam_b.Load(in, "adam");
  EXPECT_TRUE(torch::equal(fb.Values(), fa.Values()));
  EXPECT_EQ(adam_b.Steps(), 3);
  // After the repack b's parameters are views of fb again: both take the same next step.
  for (auto* pair : {&fa, &fb}) pair->ZeroGrad();
  Loss(a, x).backward();
  Loss(b, x).backward();
  adam_a.Step();
  adam_b.Step();
  EXPECT_TRUE(torch::equal(fb.Values(), fa.Values()));
  EXPECT_TRUE(torch::equal(b->parameters()[0].flatten(), fb.Values().narrow(0, 0, 15)));
  // A checkpoint without the state (an older build's) is an input error that says what to do.
  torch::serialize::InputArchive empty_in;
  torch::serialize::OutputArchive empty_out;
  empty_out.write("other", torch::zeros({1}));
  std::stringstream empty_bytes;
  empty_out.save_to(empty_bytes);
  empty_in.load_from(empty_bytes);
  try {
    adam_b.Load(empty_in, "adam");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("without --resume"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace advshield::learn::detail

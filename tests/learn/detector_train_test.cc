#include "advshield/learn/detector_train.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "advshield/core/error.h"
#include "advshield/core/rng.h"
#include "advshield/learn/nets.h"

namespace advshield::learn {
namespace {

// Unsafe iff the point lies in the disc of radius 0.5 (not linearly separable), with a
// margin band left empty; x in [-1, 1]^2, plus a third, irrelevant input on another scale.
DetectorDataset Disc(int64_t n, uint64_t seed) {
  DetectorDataset d;
  d.env = "test";
  d.obs_names = {"a", "b", "c"};
  d.obs.resize(n, 3);
  Rng rng(seed);
  for (int64_t i = 0; i < n; ++i) {
    double a, b, r;
    do {
      a = rng.Uniform(-1.0, 1.0);
      b = rng.Uniform(-1.0, 1.0);
      r = std::hypot(a, b);
    } while (std::abs(r - 0.5) < 0.05);
    d.obs(i, 0) = a;
    d.obs(i, 1) = b;
    d.obs(i, 2) = 100.0 + 20.0 * rng.Uniform();
    d.labels.push_back(r < 0.5 ? kUnsafeLabel : kSafeLabel);
  }
  return d;
}

DetectorTrainOptions Small() {
  DetectorTrainOptions o;
  o.hidden = {32, 32};
  o.learning_rates = {1e-2, 3e-3};
  o.batch_sizes = {64};
  o.min_epochs = 5;
  o.max_epochs = 40;
  o.patience = 8;
  o.seed = 3;
  return o;
}

TEST(DetectorTrain, MlpLearnsASeparableProblem) {
  const DetectorDataset train = Disc(1600, 1), test = Disc(600, 2);
  const DetectorTrainResult r = TrainMlpDetector(train, Small());
  ASSERT_TRUE(r.detector);
  EXPECT_EQ(r.detector->Kind(), "mlp");
  EXPECT_EQ(r.detector->env, "test");
  EXPECT_EQ(r.detector->obs_names, train.obs_names);
  EXPECT_GE(r.epochs, 5);
  EXPECT_LE(r.epochs, 40);
  EXPECT_EQ(r.batch_size, 64);
  EXPECT_TRUE(r.learning_rate == 1e-2 || r.learning_rate == 3e-3);
  EXPECT_TRUE(std::isfinite(r.validation_loss));
  // The result is the best point of the grid search.
  ASSERT_EQ(r.search.size(), 2u);
  double best = 1e300;
  for (const auto& p : r.search) {
    EXPECT_GE(p.best_epoch, 5);
    EXPECT_LE(p.best_epoch, p.epochs_run);
    EXPECT_LE(p.epochs_run, 40);
    best = std::min(best, p.validation_loss);
  }
  EXPECT_EQ(r.validation_loss, best);
  const DetectorMetrics m = EvaluateDetector(*r.detector, test, 0.0);
  EXPECT_GT(m.accuracy, 0.95) << "tpr " << m.tpr.value << " fpr " << m.fpr.value;
  EXPECT_GT(m.auc, 0.98);
}

TEST(DetectorTrain, SameSeedGivesIdenticalWeights) {
  const DetectorDataset train = Disc(400, 5), probe = Disc(300, 6);
  DetectorTrainOptions o = Small();
  o.max_epochs = 6;
  o.learning_rates = {1e-2};
  o.batch_sizes = {32, 128};
  const DetectorTrainResult a = TrainMlpDetector(train, o);
  const DetectorTrainResult b = TrainMlpDetector(train, o);
  EXPECT_EQ(a.learning_rate, b.learning_rate);
  EXPECT_EQ(a.batch_size, b.batch_size);
  EXPECT_EQ(a.epochs, b.epochs);
  EXPECT_EQ(a.validation_loss, b.validation_loss);
  EXPECT_EQ(a.detector->Margins(probe.obs), b.detector->Margins(probe.obs));
  o.seed = 4;
  const DetectorTrainResult c = TrainMlpDetector(train, o);
  EXPECT_NE(a.detector->Margins(probe.obs), c.detector->Margins(probe.obs));
}

TEST(DetectorTrain, EigenMarginsMatchTheLibtorchForward) {
  torch::manual_seed(7);
  Mlp net(3, std::vector<int>{16, 16}, 2, Activation::kRelu);
  MlpPolicyData data;
  ExportMlp(*net, data);
  data.normalize_obs = true;
  data.obs_mean = Vec{{0.1, -0.3, 110.0}};
  data.obs_var = Vec{{0.3, 0.2, 33.0}};
  data.squash = OutputSquash::kNone;
  const auto det = MakeMlpDetector(data);
  const DetectorDataset probe = Disc(200, 8);
  const Vec eigen = det->Margins(probe.obs);
  torch::Tensor x = torch::empty({probe.Size(), 3}, torch::kFloat64);
  for (int64_t i = 0; i < probe.Size(); ++i) {
    for (int j = 0; j < 3; ++j) {
      x[i][j] = std::clamp((probe.obs(i, j) - data.obs_mean[j]) / std::sqrt(data.obs_var[j] + data.obs_epsilon),
                           -data.obs_clip, data.obs_clip);
    }
  }
  torch::NoGradGuard no_grad;
  const torch::Tensor logits = net->forward(x.to(torch::kFloat32)).to(torch::kFloat64);
  const torch::Tensor p = torch::softmax(logits, 1);
  for (int64_t i = 0; i < probe.Size(); ++i) {
    const double reference = p[i][kSafeLabel].item<double>() - p[i][kUnsafeLabel].item<double>();
    EXPECT_NEAR(eigen[i], reference, 1e-5) << i;
  }
}

TEST(DetectorTrain, BadOptionsAreRejected) {
  const DetectorDataset train = Disc(100, 1);
  DetectorTrainOptions o = Small();
  o.learning_rates = {-1.0};
  EXPECT_THROW(TrainMlpDetector(train, o), InputError);
  o = Small();
  o.min_epochs = 10;
  o.max_epochs = 5;
  EXPECT_THROW(TrainMlpDetector(train, o), InputError);
  DetectorDataset one_class = train;
  for (int& l : one_class.labels) l = kSafeLabel;
  EXPECT_THROW(TrainMlpDetector(one_class, Small()), InputError);
}

}  // namespace
}  // namespace advshield::learn

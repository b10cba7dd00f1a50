// MLP detector training with libtorch (docs/detector.md "Hyper-parameter search").
//
// Reproducibility: one intra-op thread; setting g of the grid initialises its network with
// torch::manual_seed(StreamSeed(seed, g)) and shuffles epoch e with an advshield Rng seeded by
// StreamSeed(StreamSeed(seed, kShuffle + g), e); the validation split uses StreamSeed(seed,
// kSplit). Nothing else draws random numbers, so one seed gives one set of weights.
#include "advshield/learn/detector_train.h"

#include <nlohmann/json.hpp>

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <limits>

#include "advshield/core/error.h"
#include "advshield/core/rng.h"
#include "advshield/learn/nets.h"

namespace advshield::learn {
namespace {

constexpr uint64_t kSplit = 0x5EED0001ULL;
constexpr uint64_t kShuffle = 0x5EED1000ULL;

// Rows of `data` normalised like MlpPolicy does it (in float), as a [n, d] tensor.
torch::Tensor NormalisedInputs(const RowMat& obs, const VecF& mean, const VecF& inv_std, float clip) {
  const int64_t n = obs.rows(), d = obs.cols();
  torch::Tensor x = torch::empty({n, d}, torch::kFloat32);
  float* p = x.data_ptr<float>();
  for (int64_t i = 0; i < n; ++i) {
    for (int64_t j = 0; j < d; ++j) {
      const float z = (static_cast<float>(obs(i, j)) - mean[j]) * inv_std[j];
      p[i * d + j] = std::min(std::max(z, -clip), clip);
    }
  }
  return x;
}

torch::Tensor Labels(const std::vector<int>& labels) {
  torch::Tensor y = torch::empty({static_cast<int64_t>(labels.size())}, torch::kInt64);
  int64_t* p = y.data_ptr<int64_t>();
  for (size_t i = 0; i < labels.size(); ++i) p[i] = labels[i];
  return y;
}

// Balanced (mean of the per-class mean losses) or plain mean cross-entropy.
double ValidationLoss(Mlp& net, const torch::Tensor& x, const torch::Tensor& y, bool balanced) {
  torch::NoGradGuard no_grad;
  const torch::Tensor per = torch::nn::functional::cross_entropy(
      net->forward(x), y, torch::nn::functional::CrossEntropyFuncOptions().reduction(torch::kNone));
  if (!balanced) return per.mean().item<double>();
  const torch::Tensor safe = y.eq(kSafeLabel), unsafe = y.eq(kUnsafeLabel);
  return 0.5 * (per.masked_select(safe).mean().item<double>() + per.masked_select(unsafe).mean().item<double>());
}

void CheckOptions(const DetectorTrainOptions& o) {
  if (o.hidden.empty()) ThrowInput("the mlp detector needs at least one hidden layer (e.g. --hidden 128,128,128)");
  for (int h : o.hidden) {
    if (h < 1) ThrowInput("hidden width {} must be at least 1", h);
  }
  if (o.learning_rates.empty()) ThrowInput("give at least one learning rate (--lr)");
  for (double lr : o.learning_rates) {
    if (!(lr > 0.0) || !std::isfinite(lr)) ThrowInput("learning rate {} must be a finite number > 0", lr);
  }
  if (o.batch_sizes.empty()) ThrowInput("give at least one batch size (--batch)");
  for (int b : o.batch_sizes) {
    if (b < 1) ThrowInput("batch size {} must be at least 1", b);
  }
  if (o.min_epochs < 1 || o.max_epochs < o.min_epochs) {
    ThrowInput("epoch range {}:{} must satisfy 1 <= min <= max (e.g. --epochs 5:50)", o.min_epochs, o.max_epochs);
  }
  if (o.patience < 1) ThrowInput("patience {} must be at least 1", o.patience);
  if (!(o.validation_fraction > 0.0 && o.validation_fraction < 1.0)) {
    ThrowInput("validation fraction {} must be in (0, 1)", o.validation_fraction);
  }
}

}  // namespace

DetectorTrainResult TrainMlpDetector(const DetectorDataset& train, const DetectorTrainOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  CheckOptions(options);
  const int d = static_cast<int>(train.obs.cols());
  if (d < 1 || train.obs.rows() != train.Size()) ThrowInput("the detector training data are empty or inconsistent");
  const auto [fit, val] = SplitDataset(train, options.validation_fraction, StreamSeed(options.seed, kSplit));
  const int64_t fit_unsafe = fit.UnsafeCount(), val_unsafe = val.UnsafeCount();
  if (fit_unsafe == 0 || fit_unsafe == fit.Size() || val_unsafe == 0 || val_unsafe == val.Size()) {
    ThrowInput(
        "the mlp detector needs both classes in its fitting and validation rows; the training data have {} safe "
        "and {} unsafe rows (too few to split with validation fraction {})",
        train.Size() - train.UnsafeCount(), train.UnsafeCount(), options.validation_fraction);
  }
  UseOneThread();

  // Input normalisation from the training rows (population variance).
  MlpPolicyData best;
  best.normalize_obs = true;
  best.obs_epsilon = kObsEpsilon;
  best.obs_clip = kObsClip;
  best.obs_mean = train.obs.colwise().mean().transpose();
  best.obs_var = (train.obs.rowwise() - best.obs_mean.transpose()).array().square().colwise().mean().transpose();
  best.squash = OutputSquash::kNone;
  best.env = train.env;
  best.algorithm = "detector";
  best.seed = options.seed;
  const VecF mean_f = best.obs_mean.cast<float>();
  const VecF inv_std_f = (best.obs_var.array() + kObsEpsilon).sqrt().inverse().cast<float>().matrix();
  const torch::Tensor x_fit = NormalisedInputs(fit.obs, mean_f, inv_std_f, static_cast<float>(kObsClip));
  const torch::Tensor y_fit = Labels(fit.labels);
  const torch::Tensor x_val = NormalisedInputs(val.obs, mean_f, inv_std_f, static_cast<float>(kObsClip));
  const torch::Tensor y_val = Labels(val.labels);
  const int64_t n = fit.Size();
  const double n0 = static_cast<double>(n - fit_unsafe), n1 = static_cast<double>(fit_unsafe);
  const torch::Tensor weight =
      options.balanced ? torch::tensor({static_cast<float>(n / (2.0 * n0)), static_cast<float>(n / (2.0 * n1))})
                       : torch::ones({2});

  DetectorTrainResult result;
  result.validation_loss = std::numeric_limits<double>::infinity();
  uint64_t g = 0;
  for (double lr : options.learning_rates) {
    for (int batch_option : options.batch_sizes) {
      const int64_t batch = std::min<int64_t>(batch_option, n);
      const auto setting_start = std::chrono::steady_clock::now();
      DetectorSearchPoint point;
      point.learning_rate = lr;
      point.batch_size = static_cast<int>(batch);
      torch::manual_seed(StreamSeed(options.seed, g));
      Mlp net(d, options.hidden, 2, Activation::kRelu);
      torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(lr));
      std::vector<int64_t> perm(static_cast<size_t>(n));
      const uint64_t shuffle_seed = StreamSeed(options.seed, kShuffle + g);
      double setting_best = std::numeric_limits<double>::infinity();
      int since_best = 0;
      for (int epoch = 1; epoch <= options.max_epochs; ++epoch) {
        for (int64_t i = 0; i < n; ++i) perm[static_cast<size_t>(i)] = i;
        Rng rng(StreamSeed(shuffle_seed, static_cast<uint64_t>(epoch)));
        for (int64_t i = n - 1; i > 0; --i) {
          std::swap(perm[static_cast<size_t>(i)], perm[rng.Below(static_cast<uint64_t>(i + 1))]);
        }
        const torch::Tensor order = torch::from_blob(perm.data(), {n}, torch::kInt64);
        net->train();
        for (int64_t b = 0; b < n; b += batch) {
          const torch::Tensor idx = order.slice(0, b, std::min(n, b + batch));
          const torch::Tensor logits = net->forward(x_fit.index_select(0, idx));
          const torch::Tensor loss = torch::nn::functional::cross_entropy(
              logits, y_fit.index_select(0, idx), torch::nn::functional::CrossEntropyFuncOptions().weight(weight));
          adam.zero_grad();
          loss.backward();
          adam.step();
        }
        point.epochs_run = epoch;
        if (epoch < options.min_epochs) continue;
        const double loss = ValidationLoss(net, x_val, y_val, options.balanced);
        if (loss < setting_best) {
          setting_best = loss;
          since_best = 0;
          point.best_epoch = epoch;
          point.validation_loss = loss;
          if (loss < result.validation_loss) {
            result.validation_loss = loss;
            result.learning_rate = lr;
            result.batch_size = static_cast<int>(batch);
            result.epochs = epoch;
            ExportMlp(*net, best);
          }
        } else if (++since_best >= options.patience) {
          break;
        }
      }
      point.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - setting_start).count();
      result.search.push_back(point);
      if (options.on_setting) options.on_setting(point);
      ++g;
    }
  }
  if (!std::isfinite(result.validation_loss)) {
    ThrowInput("mlp detector training diverged (validation loss is not finite); try a smaller --lr");
  }
  result.detector = MakeMlpDetector(std::move(best));
  result.detector->env = train.env;
  result.detector->obs_names = train.obs_names;
  result.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

std::string DetectorTrainSettingsJson(const DetectorTrainOptions& o, const DetectorTrainResult& r) {
  nlohmann::json search = nlohmann::json::array();
  for (const auto& p : r.search) {
    search.push_back({{"learning_rate", p.learning_rate},
                      {"batch_size", p.batch_size},
                      {"best_epoch", p.best_epoch},
                      {"epochs_run", p.epochs_run},
                      {"validation_loss", p.validation_loss},
                      {"seconds", p.seconds}});
  }
  const nlohmann::json j = {{"hidden", o.hidden},
                            {"learning_rates", o.learning_rates},
                            {"batch_sizes", o.batch_sizes},
                            {"epochs", r.epochs},
                            {"min_epochs", o.min_epochs},
                            {"max_epochs", o.max_epochs},
                            {"patience", o.patience},
                            {"validation_fraction", o.validation_fraction},
                            {"balanced", o.balanced},
                            {"learning_rate", r.learning_rate},
                            {"batch_size", r.batch_size},
                            {"validation_loss", r.validation_loss},
                            {"training_seconds", r.wall_seconds},
                            {"search", search}};
  return j.dump();
}

}  // namespace advshield::learn

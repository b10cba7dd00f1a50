// The two detector kinds (MLP, random forest), their margins and held-out metrics
// (docs/detector.md "Scores and margin", "Metrics").
#include "advshield/shield/detector.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

#include "advshield/core/error.h"
#include "advshield/core/parallel.h"
#include "advshield/io/json_values.h"
#include "advshield/shield/detector_internal.h"

namespace advshield {
namespace {

// Rows per parallel task of Detector::Margins.
constexpr int64_t kMarginBlock = 256;

std::string Join(const std::vector<int>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) {
    if (i > 0) s.push_back('x');
    s.append(std::to_string(v[i]));
  }
  return s;
}

class MlpDetector final : public Detector {
 public:
  explicit MlpDetector(MlpPolicyData data) : policy_(Checked(std::move(data))) { env = policy_.Data().env; }
  std::string Kind() const override { return "mlp"; }
  int ObsDim() const override { return policy_.ObsDim(); }
  double Margin(std::span<const double> obs) const override {
    if (static_cast<int>(obs.size()) != ObsDim()) {
      ThrowInput("detector margin: observation has {} entries but the detector takes {}", obs.size(), ObsDim());
    }
    std::array<double, 2> logits{};
    ActContext ctx;
    policy_.Act(obs, logits, ctx);
    // softmax(l)_safe - softmax(l)_unsafe = tanh((l_safe - l_unsafe) / 2), which never
    // overflows.
    return std::tanh(0.5 * (logits[kSafeLabel] - logits[kUnsafeLabel]));
  }
  std::string Describe() const override {
    const MlpPolicyData& d = policy_.Data();
    std::vector<int> widths{d.ObsDim()};
    for (const auto& w : d.weights) widths.push_back(static_cast<int>(w.rows()));
    return fmt::format("mlp detector {} ({}, normalised inputs: {}) for env '{}'", Join(widths),
                       d.activations.size() > 1 ? ActivationName(d.activations.front()) : "linear",
                       d.normalize_obs ? "yes" : "no", env);
  }
  const MlpPolicyData& Data() const { return policy_.Data(); }

 private:
  static MlpPolicyData Checked(MlpPolicyData data) {
    data.Validate("mlp detector");
    if (data.ActionDim() != 2) {
      ThrowInput("an mlp detector needs 2 outputs (logits of safe, unsafe) but the network has {}", data.ActionDim());
    }
    if (data.squash != OutputSquash::kNone) {
      ThrowInput("an mlp detector's output must not be squashed (output squash '{}', expected 'none')",
                 OutputSquashName(data.squash));
    }
    if (data.activations.back() != Activation::kIdentity) {
      ThrowInput("an mlp detector's last layer must be linear (it is '{}')", ActivationName(data.activations.back()));
    }
    return data;
  }
  MlpPolicy policy_;
};

class ForestDetector final : public Detector {
 public:
  explicit ForestDetector(forest::RandomForest forest) : forest_(std::move(forest)) {
    if (forest_.NumTrees() < 1) ThrowInput("a forest detector needs a fitted forest (it has no trees)");
    if (forest_.NumClasses() != 2) {
      ThrowInput("a forest detector needs 2 classes (safe, unsafe) but the forest has {}", forest_.NumClasses());
    }
  }
  std::string Kind() const override { return "forest"; }
  int ObsDim() const override { return forest_.NumFeatures(); }
  double Margin(std::span<const double> obs) const override {
    std::array<double, 2> p{};
    forest_.PredictProba(obs, p);
    return p[kSafeLabel] - p[kUnsafeLabel];
  }
  std::string Describe() const override {
    return fmt::format("forest detector: {} trees, max depth {}, {} leaves, {} inputs, for env '{}'",
                       forest_.NumTrees(), forest_.MaxDepth(), forest_.NumLeaves(), forest_.NumFeatures(), env);
  }
  const forest::RandomForest& Forest() const { return forest_; }

 private:
  forest::RandomForest forest_;
};

nlohmann::json Number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace

namespace detail {

const MlpPolicyData* MlpDetectorData(const Detector& d) {
  const auto* m = dynamic_cast<const MlpDetector*>(&d);
  return m ? &m->Data() : nullptr;
}
const forest::RandomForest* ForestDetectorForest(const Detector& d) {
  const auto* f = dynamic_cast<const ForestDetector*>(&d);
  return f ? &f->Forest() : nullptr;
}

}  // namespace detail

Vec Detector::Margins(const RowMat& obs, int threads) const {
  if (obs.cols() != ObsDim()) {
    ThrowInput("detector margins: the observations have {} columns but the detector takes {}", obs.cols(), ObsDim());
  }
  const int64_t n = obs.rows();
  Vec m(n);
  const int64_t blocks = (n + kMarginBlock - 1) / kMarginBlock;
  ParallelFor(blocks, threads, [&](int, int64_t b) {
    const int64_t end = std::min(n, (b + 1) * kMarginBlock);
    for (int64_t i = b * kMarginBlock; i < end; ++i) {
      m[i] = Margin(std::span<const double>(obs.row(i).data(), static_cast<size_t>(obs.cols())));
    }
  });
  return m;
}

std::unique_ptr<Detector> MakeMlpDetector(MlpPolicyData net) { return std::make_unique<MlpDetector>(std::move(net)); }

std::unique_ptr<Detector> MakeForestDetector(forest::RandomForest forest) {
  return std::make_unique<ForestDetector>(std::move(forest));
}

std::unique_ptr<Detector> FitForestDetector(const DetectorDataset& train, const forest::ForestOptions& options,
                                            uint64_t seed) {
  const int64_t unsafe = train.UnsafeCount();
  if (unsafe == 0 || unsafe == train.Size()) {
    ThrowInput("the detector training data need both classes but have {} safe and {} unsafe rows",
               train.Size() - unsafe, unsafe);
  }
  forest::ForestOptions o = options;
  o.n_classes = 2;
  auto det = MakeForestDetector(forest::RandomForest::Fit(train.obs, train.labels, o, seed));
  det->env = train.env;
  det->obs_names = train.obs_names;
  return det;
}

DetectorMetrics EvaluateDetector(const Detector& detector, const DetectorDataset& data, double c, int threads) {
  if (!std::isfinite(c)) ThrowInput("detector threshold C = {} must be a finite number (e.g. --c 0)", c);
  const Vec m = detector.Margins(data.obs, threads);
  DetectorMetrics r;
  r.n = data.Size();
  r.threshold = c;
  for (int64_t i = 0; i < r.n; ++i) {
    const bool fires = m[i] <= c;
    const bool unsafe = data.labels[static_cast<size_t>(i)] == kUnsafeLabel;
    if (unsafe) {
      (fires ? r.tp : r.fn)++;
    } else {
      (fires ? r.fp : r.tn)++;
    }
  }
  r.accuracy = r.n > 0 ? static_cast<double>(r.tp + r.tn) / static_cast<double>(r.n) : 0.0;
  r.tpr = ClopperPearson(r.tp, r.tp + r.fn);
  r.fpr = ClopperPearson(r.fp, r.fp + r.tn);
  // ROC AUC of the score -m: P(score of an unsafe row > score of a safe row), ties counted
  // half, exactly: sort by score and walk the groups of equal scores.
  const int64_t pos = r.tp + r.fn, neg = r.fp + r.tn;
  if (pos == 0 || neg == 0) {
    r.auc = std::numeric_limits<double>::quiet_NaN();
    return r;
  }
  std::vector<int64_t> order(static_cast<size_t>(r.n));
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int64_t a, int64_t b) { return m[a] > m[b]; });  // -m ascending
  double wins = 0.0;  // in units of (unsafe, safe) pairs
  int64_t neg_below = 0;
  for (size_t g = 0; g < order.size();) {
    size_t h = g;
    int64_t gp = 0, gn = 0;
    while (h < order.size() && m[order[h]] == m[order[g]]) {
      (data.labels[static_cast<size_t>(order[h])] == kUnsafeLabel ? gp : gn)++;
      ++h;
    }
    wins += static_cast<double>(gp) * static_cast<double>(neg_below) +
            0.5 * static_cast<double>(gp) * static_cast<double>(gn);
    neg_below += gn;
    g = h;
  }
  r.auc = wins / (static_cast<double>(pos) * static_cast<double>(neg));
  return r;
}

std::string DetectorMetricsJson(const DetectorMetrics& m) {
  nlohmann::json j;
  j["n"] = m.n;
  j["tp"] = m.tp;
  j["fp"] = m.fp;
  j["tn"] = m.tn;
  j["fn"] = m.fn;
  j["accuracy"] = m.accuracy;
  j["tpr"] = RateJson(m.tpr);
  j["fpr"] = RateJson(m.fpr);
  j["auc"] = Number(m.auc);
  j["threshold"] = m.threshold;
  return j.dump(2) + "\n";
}

}  // namespace advshield

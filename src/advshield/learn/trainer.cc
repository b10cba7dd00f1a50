#include "advshield/learn/trainer.h"

#include <cstring>

namespace advshield::learn::detail {

torch::Tensor VecTensor(const std::vector<double>& v) {
  return torch::from_blob(const_cast<double*>(v.data()), {static_cast<int64_t>(v.size())}, torch::kFloat64).clone();
}
torch::Tensor EigenTensor(const Vec& v) {
  return torch::from_blob(const_cast<double*>(v.data()), {v.size()}, torch::kFloat64).clone();
}
Vec TensorVec(const torch::Tensor& t) {
  const torch::Tensor c = t.to(torch::kFloat64).contiguous();
  Vec v(c.numel());
  std::memcpy(v.data(), c.data_ptr<double>(), sizeof(double) * static_cast<size_t>(c.numel()));
  return v;
}
std::vector<double> TensorStd(const torch::Tensor& t) {
  const Vec v = TensorVec(t);
  return std::vector<double>(v.data(), v.data() + v.size());
}

torch::Tensor ReadTensor(torch::serialize::InputArchive& a, const std::string& key) {
  torch::Tensor t;
  a.read(key, t);
  return t;
}

void OrthogonalInit(MlpImpl& net, double out_gain) {
  torch::NoGradGuard ng;
  const auto& layers = net.Layers();
  for (size_t k = 0; k < layers.size(); ++k) {
    torch::nn::init::orthogonal_(layers[k]->weight, k + 1 == layers.size() ? out_gain : std::sqrt(2.0));
    layers[k]->bias.zero_();
  }
}

Activation ActOf(const HyperParams& hp) { return ParseActivation(hp.activation, "activation"); }

std::vector<torch::Tensor> Params(std::initializer_list<const torch::nn::Module*> modules) {
  std::vector<torch::Tensor> out;
  for (const auto* m : modules) {
    for (const auto& p : m->parameters()) out.push_back(p);
  }
  return out;
}

torch::Tensor RowsTensor(const std::vector<double>& data, int64_t rows, int64_t cols) {
  return torch::from_blob(const_cast<double*>(data.data()), {rows, cols}, torch::kFloat64).to(torch::kFloat32);
}

void SaveOptim(torch::serialize::OutputArchive& root, const std::string& key, const torch::optim::Optimizer& o) {
  torch::serialize::OutputArchive a;
  o.save(a);
  root.write(key, a);
}
void LoadOptim(torch::serialize::InputArchive& root, const std::string& key, torch::optim::Optimizer& o) {
  torch::serialize::InputArchive a;
  root.read(key, a);
  o.load(a);
}
}  // namespace advshield::learn::detail

// libFuzzer target: the HDF5 file readers (policy, attack set, detector dataset, forest and MLP
// detectors, ceiling) on mutated files. At start-up the target writes one valid file of each kind with the
// library's own writers (small, deterministic). Each input picks a file and mutates a copy of
// it, either at the dataset level (delete or retype attributes and datasets, reshape a
// dataset, overwrite its values with arbitrary numbers including NaN and infinities) or at the
// byte level (overwrite bytes of the datasets' stored data: any bit pattern, in place), and
// hands it to the reader. A reader must return or throw InputError; any other exception, a
// crash or a sanitizer report is a bug. Byte-level mutations of the file's *metadata* (object
// headers, B-trees) are not made: they crash libhdf5 1.10.8 itself (docs/reliability.md).
#include <fuzzer/FuzzedDataProvider.h>
#include <hdf5.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "advshield/attack/attack.h"
#include "advshield/ceiling/ceiling.h"
#include "advshield/core/error.h"
#include "advshield/envs/registry.h"
#include "advshield/policy/mlp_policy.h"
#include "advshield/policy/policy.h"
#include "advshield/shield/detector.h"
#include "advshield/spec/spec.h"

namespace {

namespace fs = std::filesystem;
using namespace advshield;

enum Kind { kPolicy, kAttackSet, kDetectorData, kDetector, kCeiling, kMlpDetector, kKinds };

struct Seeds {
  fs::path dir;
  std::vector<std::string> bytes;  // one valid file image per Kind
  // Per Kind: the byte ranges (offset, size) of its datasets' stored data.
  std::vector<std::vector<std::pair<size_t, size_t>>> data_ranges;
  std::unique_ptr<Env> env;
};

herr_t CollectRange(hid_t root, const char* name, const H5O_info_t* info, void* op) {
  if (info->type != H5O_TYPE_DATASET) return 0;
  const hid_t ds = H5Dopen2(root, name, H5P_DEFAULT);
  if (ds < 0) return 0;
  const haddr_t at = H5Dget_offset(ds);
  const hsize_t size = H5Dget_storage_size(ds);
  if (at != HADDR_UNDEF && size > 0) {
    static_cast<std::vector<std::pair<size_t, size_t>>*>(op)->emplace_back(static_cast<size_t>(at),
                                                                           static_cast<size_t>(size));
  }
  H5Dclose(ds);
  return 0;
}

// The stored-data ranges of the datasets of the file at `path` (contiguous ones only).
std::vector<std::pair<size_t, size_t>> DataRanges(const fs::path& path) {
  std::vector<std::pair<size_t, size_t>> ranges;
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) return ranges;
  H5Ovisit2(file, H5_INDEX_NAME, H5_ITER_NATIVE, CollectRange, &ranges, H5O_INFO_BASIC);
  H5Fclose(file);
  return ranges;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A two-layer network over the pendulum's 2 observations (normalised with mean 0, var 1):
// `hidden` activation, then an identity output layer.
MlpPolicyData SeedNet(std::vector<MatF> weights, std::vector<VecF> biases, Activation hidden, const std::string& env) {
  MlpPolicyData p;
  p.weights = std::move(weights);
  p.biases = std::move(biases);
  p.activations = {hidden, Activation::kIdentity};
  p.normalize_obs = true;
  p.obs_mean = Vec::Zero(2);
  p.obs_var = Vec::Ones(2);
  p.env = env;
  p.algorithm = "manual";
  return p;
}

// Valid files of every kind, written by the library's own writers on the pendulum env.
const Seeds& GetSeeds() {
  static const Seeds seeds = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    Seeds s;
    s.dir = fs::temp_directory_path() / ("advshield_readers_fuzz_" + std::to_string(getpid()));
    fs::create_directories(s.dir);
    static fs::path remove_at_exit;
    remove_at_exit = s.dir;
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(remove_at_exit, ec);
    });
    s.env = MakeEnv("pendulum");
    const EnvSpec& es = s.env->Spec();

    MlpPolicyData p = SeedNet({MatF::Constant(4, 2, 0.25F), MatF::Constant(1, 4, -0.5F)},
                              {VecF::Zero(4), VecF::Constant(1, 0.1F)}, Activation::kTanh, es.name);
    p.squash = OutputSquash::kTanh;
    p.action_low = es.action_bounds.low;
    p.action_high = es.action_bounds.high;
    const fs::path policy = s.dir / "seed.policy";
    SaveMlpPolicy(policy.string(), p);

    const auto lqr = ResolvePolicy("lqr", *s.env);
    const Spec spec = Spec::Parse(es.default_spec, es.variables);
    const NominalTrajectory nominal = MakeNominal(*s.env, *lqr, spec, 1);
    AttackOptions o;
    o.seed = 3;
    const AttackSet set = RandomAttack(*s.env, *lqr, spec, nominal, MakeBox(es, es.default_filter, 0.3), 40, o);
    const fs::path attack = s.dir / "seed_attack.h5";
    SaveAttackSet(set, attack.string());

    DetectorDataset data;
    data.env = es.name;
    data.obs_names = es.obs_names;
    data.obs = RowMat(12, 2);
    for (int i = 0; i < 12; ++i) {
      data.obs(i, 0) = 0.05 * i;
      data.obs(i, 1) = -0.02 * i;
      data.labels.push_back(i % 3 == 0 ? kUnsafeLabel : kSafeLabel);
    }
    const fs::path dataset = s.dir / "seed_data.h5";
    SaveDetectorDataset(data, dataset.string());
    forest::ForestOptions fo;
    fo.n_trees = 3;
    const fs::path detector = s.dir / "seed.det";
    SaveDetector(*FitForestDetector(data, fo, 5), detector.string());

    // An MLP detector: 2 inputs, one hidden layer, 2 logits (safe, unsafe), no squash.
    MlpPolicyData net = SeedNet({MatF::Constant(3, 2, 0.5F), MatF::Constant(2, 3, -0.25F)},
                                {VecF::Zero(3), VecF::Constant(2, 0.05F)}, Activation::kRelu, es.name);
    net.squash = OutputSquash::kNone;
    net.action_low = Vec::Constant(2, -1.0);
    net.action_high = Vec::Constant(2, 1.0);
    auto mlp = MakeMlpDetector(std::move(net));
    mlp->env = es.name;
    mlp->obs_names = es.obs_names;
    const fs::path mlp_detector = s.dir / "seed_mlp.det";
    SaveDetector(*mlp, mlp_detector.string());

    CeilingResult c;
    c.method = "sampling";
    c.env = es.name;
    c.policy = "lqr";
    c.spec = es.default_spec;
    c.unsafe_total = 2;
    for (int i = 0; i < 2; ++i) {
      CeilingState st;
      st.eval_index = i;
      st.k = 3 * i;
      st.window = 4;
      st.label = i == 0 ? RecoveryLabel::kRecoverable : RecoveryLabel::kUnknown;
      st.margin = 0.1;
      st.replay_robustness = i == 0 ? 0.1 : std::nan("");
      c.states.push_back(st);
      c.certificates.push_back(i == 0 ? RowMat::Constant(4, 1, 0.5) : RowMat());
    }
    const fs::path ceiling = s.dir / "seed_ceiling.h5";
    SaveCeiling(c, ceiling.string());

    for (const fs::path& f : {policy, attack, dataset, detector, ceiling, mlp_detector}) {
      s.bytes.push_back(Slurp(f));
      s.data_ranges.push_back(DataRanges(f));
    }
    return s;
  }();
  return seeds;
}

// Every attribute (object path, name) and dataset (path) of an open file.
struct Inventory {
  std::vector<std::pair<std::string, std::string>> attributes;
  std::vector<std::string> datasets;
};

herr_t CollectAttribute(hid_t, const char* name, const H5A_info_t*, void* op) {
  auto* out = static_cast<std::pair<Inventory*, std::string>*>(op);
  out->first->attributes.emplace_back(out->second, name);
  return 0;
}

herr_t CollectObject(hid_t root, const char* name, const H5O_info_t* info, void* op) {
  auto* inv = static_cast<Inventory*>(op);
  if (info->type == H5O_TYPE_DATASET) inv->datasets.emplace_back(name);
  const hid_t obj = H5Oopen(root, name, H5P_DEFAULT);
  if (obj < 0) return 0;
  std::pair<Inventory*, std::string> ctx(inv, name);
  hsize_t idx = 0;
  H5Aiterate2(obj, H5_INDEX_NAME, H5_ITER_NATIVE, &idx, CollectAttribute, &ctx);
  H5Oclose(obj);
  return 0;
}

double PickNumber(FuzzedDataProvider& in) {
  switch (in.ConsumeIntegralInRange(0, 5)) {
    case 0:
      return std::nan("");
    case 1:
      return std::numeric_limits<double>::infinity();
    case 2:
      return -std::numeric_limits<double>::infinity();
    case 3:
      return static_cast<double>(in.ConsumeIntegralInRange<int64_t>(-3, 1 << 20));
    case 4:
      return in.ConsumeFloatingPoint<double>();
    default:
      return in.ConsumeFloatingPointInRange<double>(-2.0, 2.0);
  }
}

// Writes a fresh attribute `name` on `obj`: an int64 or float64 scalar, a string, or a
// float64 vector, chosen and filled by `in`.
void WriteAttribute(hid_t obj, const std::string& name, FuzzedDataProvider& in) {
  const int type = in.ConsumeIntegralInRange(0, 3);
  if (type == 2) {
    const std::string text = in.ConsumeRandomLengthString(64);
    const hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, std::max<size_t>(1, text.size()));
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(obj, name.c_str(), t, space, H5P_DEFAULT, H5P_DEFAULT);
    if (a >= 0) {
      std::string padded = text;
      padded.resize(std::max<size_t>(1, text.size()), '\0');
      H5Awrite(a, t, padded.data());
      H5Aclose(a);
    }
    H5Sclose(space);
    H5Tclose(t);
    return;
  }
  const hsize_t n = type == 3 ? in.ConsumeIntegralInRange<hsize_t>(0, 6) : 1;
  const hid_t space = type == 3 ? H5Screate_simple(1, &n, nullptr) : H5Screate(H5S_SCALAR);
  const hid_t t = type == 0 ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE;
  const hid_t a = H5Acreate2(obj, name.c_str(), t, space, H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) {
    std::vector<double> d(std::max<hsize_t>(1, n));
    std::vector<int64_t> i(d.size());
    for (size_t k = 0; k < d.size(); ++k) {
      d[k] = PickNumber(in);
      i[k] = in.ConsumeIntegralInRange<int64_t>(-5, 1 << 16);
    }
    H5Awrite(a, t, type == 0 ? static_cast<const void*>(i.data()) : static_cast<const void*>(d.data()));
    H5Aclose(a);
  }
  H5Sclose(space);
}

// Applies up to four dataset-level mutations to the file at `path`.
void MutateDatasets(const std::string& path, FuzzedDataProvider& in) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (file < 0) return;
  for (int step = in.ConsumeIntegralInRange(1, 4); step > 0 && in.remaining_bytes() > 0; --step) {
    Inventory inv;
    H5Ovisit2(file, H5_INDEX_NAME, H5_ITER_NATIVE, CollectObject, &inv, H5O_INFO_BASIC);
    const int op = in.ConsumeIntegralInRange(0, 4);
    if (op <= 1 && !inv.attributes.empty()) {  // delete an attribute, or rewrite it with another type
      const auto& [obj_path, name] = inv.attributes[in.ConsumeIntegralInRange<size_t>(0, inv.attributes.size() - 1)];
      const hid_t obj = H5Oopen(file, obj_path.c_str(), H5P_DEFAULT);
      if (obj < 0) continue;
      H5Adelete(obj, name.c_str());
      if (op == 1) WriteAttribute(obj, name, in);
      H5Oclose(obj);
    } else if (op >= 2 && !inv.datasets.empty()) {
      const std::string& name = inv.datasets[in.ConsumeIntegralInRange<size_t>(0, inv.datasets.size() - 1)];
      if (op == 2) {  // delete it
        H5Ldelete(file, name.c_str(), H5P_DEFAULT);
        continue;
      }
      if (op == 3) {  // replace it by a float64 or int64 dataset of another shape
        H5Ldelete(file, name.c_str(), H5P_DEFAULT);
        const int rank = in.ConsumeIntegralInRange(1, 2);
        hsize_t dims[2] = {in.ConsumeIntegralInRange<hsize_t>(0, 9), in.ConsumeIntegralInRange<hsize_t>(0, 9)};
        const hid_t space = H5Screate_simple(rank, dims, nullptr);
        const bool integer = in.ConsumeBool();
        const hid_t t = integer ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE;
        const hid_t d = H5Dcreate2(file, name.c_str(), t, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        if (d >= 0) {
          const size_t count = rank == 1 ? dims[0] : dims[0] * dims[1];
          std::vector<double> v(std::max<size_t>(1, count));
          std::vector<int64_t> iv(v.size());
          for (size_t k = 0; k < v.size(); ++k) {
            v[k] = PickNumber(in);
            iv[k] = in.ConsumeIntegralInRange<int64_t>(-3, 1 << 20);
          }
          if (count > 0) {
            H5Dwrite(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                     integer ? static_cast<const void*>(iv.data()) : static_cast<const void*>(v.data()));
          }
          H5Dclose(d);
        }
        H5Sclose(space);
        continue;
      }
      // op 4: overwrite its values in place, converted from float64 (strings are left alone)
      const hid_t d = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
      if (d < 0) continue;
      const hid_t t = H5Dget_type(d);
      if (H5Tget_class(t) == H5T_FLOAT || H5Tget_class(t) == H5T_INTEGER) {
        const hid_t space = H5Dget_space(d);
        const hssize_t count = H5Sget_simple_extent_npoints(space);
        if (count > 0 && count < (1 << 20)) {
          std::vector<double> v(static_cast<size_t>(count));
          const bool integer = H5Tget_class(t) == H5T_INTEGER;
          for (double& x : v) {
            x = PickNumber(in);
            if (integer && !std::isfinite(x)) x = -1.0;  // a non-finite value has no integer image
            if (integer) x = std::clamp(x, -1e15, 1e15);
          }
          H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
        }
        H5Sclose(space);
      }
      H5Tclose(t);
      H5Dclose(d);
    }
  }
  H5Fclose(file);
}

void Read(Kind kind, const std::string& path, const Seeds& s) {
  switch (kind) {
    case kPolicy:
      ReadMlpPolicy(path);
      LoadMlpPolicy(path, *s.env);
      break;
    case kAttackSet:
      LoadAttackSet(path);
      break;
    case kDetectorData:
      LoadDetectorDataset(path);
      break;
    case kDetector:
      LoadDetector(path, &s.env->Spec());
      break;
    case kCeiling:
      LoadCeiling(path);
      break;
    case kMlpDetector: {
      const auto d = LoadDetector(path, &s.env->Spec());
      const double obs[2] = {0.1, -0.2};
      (void)d->Margin(obs);  // a detector that loads must also score
      break;
    }
    default:
      break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const Seeds& s = GetSeeds();
  FuzzedDataProvider in(data, size);
  const auto kind = static_cast<Kind>(in.ConsumeIntegralInRange(0, kKinds - 1));
  const bool byte_level = in.ConsumeIntegralInRange(0, 3) == 0;
  const std::string path = (s.dir / "input.h5").string();
  std::string image = s.bytes[kind];
  const auto& ranges = s.data_ranges[kind];
  if (byte_level && !ranges.empty()) {  // overwrite up to 8 runs of bytes of the stored data
    for (int runs = in.ConsumeIntegralInRange(1, 8); runs > 0 && in.remaining_bytes() > 0; --runs) {
      const auto& [begin, size] = ranges[in.ConsumeIntegralInRange<size_t>(0, ranges.size() - 1)];
      size_t at = begin + in.ConsumeIntegralInRange<size_t>(0, size - 1);
      for (const char c : in.ConsumeBytesAsString(in.ConsumeIntegralInRange(1, 16))) {
        if (at < begin + size && at < image.size()) image[at++] = c;
      }
    }
  }
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(image.data(), static_cast<std::streamsize>(image.size()));
  }
  if (!byte_level) MutateDatasets(path, in);
  try {
    Read(kind, path, s);
  } catch (const InputError&) {
    // the expected outcome for a bad file
  }
  return 0;
}

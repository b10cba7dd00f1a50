// Regression tests for the file-reader faults that fuzz/readers_fuzz.cc found (docs/reliability.md):
// each builds the bad file with the HDF5 C API from a valid one and expects an InputError that
// names the fault, where the reader used to overrun a buffer or convert NaN to an integer.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "../temp_dir.h"
#include "advshield/attack/attack.h"
#include "advshield/ceiling/ceiling.h"
#include "advshield/core/error.h"
#include "advshield/envs/registry.h"
#include "advshield/io/hdf5.h"
#include "advshield/policy/mlp_policy.h"
#include "advshield/spec/spec.h"

namespace advshield {
namespace {

/// Opens `path` read-write, applies `edit` to it and closes it.
void Edit(const std::string& path, const std::function<void(hid_t file)>& edit) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(f, 0) << path;
  edit(f);
  H5Fclose(f);
}

/// Replaces dataset `name` of `file` by a float64 one of shape `dims` holding `values`.
void ReplaceDataset(hid_t file, const std::string& name, const std::vector<hsize_t>& dims,
                    const std::vector<double>& values) {
  H5Ldelete(file, name.c_str(), H5P_DEFAULT);
  const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  const hid_t ds = H5Dcreate2(file, name.c_str(), H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (!values.empty()) H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
  H5Dclose(ds);
  H5Sclose(space);
}

void ExpectInputError(const std::function<void()>& read, const std::string& fragment) {
  try {
    read();
    ADD_FAILURE() << "no InputError; expected one mentioning '" << fragment << "'";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

MlpPolicyData TinyPolicy() {
  MlpPolicyData p;
  p.weights = {MatF::Constant(3, 2, 0.5F), MatF::Constant(1, 3, -0.25F)};
  p.biases = {VecF::Zero(3), VecF::Zero(1)};
  p.activations = {Activation::kTanh, Activation::kIdentity};
  p.obs_mean = Vec::Zero(2);
  p.obs_var = Vec::Ones(2);
  p.action_low = Vec::Constant(1, -2.0);
  p.action_high = Vec::Constant(1, 2.0);
  p.env = "pendulum";
  p.algorithm = "manual";
  return p;
}

TEST(CorruptFiles, PolicyWithAnArrayWhereAScalarIsExpected) {
  const testing::ScopedTempDir tmp("corrupt_policy");
  const std::string path = tmp.File("p.policy");
  SaveMlpPolicy(path, TinyPolicy());
  Edit(path, [](hid_t f) {  // num_layers as a 6-vector: it used to be read into one int64
    H5Adelete(f, "num_layers");
    const hsize_t n = 6;
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    const hid_t a = H5Acreate2(f, "num_layers", H5T_NATIVE_INT64, space, H5P_DEFAULT, H5P_DEFAULT);
    const int64_t v[6] = {2, 2, 2, 2, 2, 2};
    H5Awrite(a, H5T_NATIVE_INT64, v);
    H5Aclose(a);
    H5Sclose(space);
  });
  ExpectInputError([&] { ReadMlpPolicy(path); },
                   "attribute 'num_layers' in '" + path + "' holds 6 values where one is expected");
}

TEST(CorruptFiles, PolicyWithAnEmptyLayer) {
  const testing::ScopedTempDir tmp("corrupt_policy_empty");
  const std::string path = tmp.File("p.policy");
  SaveMlpPolicy(path, TinyPolicy());
  Edit(path, [](hid_t f) { ReplaceDataset(f, "layers/0/bias", {0}, {}); });
  EXPECT_THROW(ReadMlpPolicy(path), InputError);
}

TEST(CorruptFiles, DatasetsThatClaimMoreThanTheyStore) {
  const testing::ScopedTempDir tmp("corrupt_claims");
  const std::string path = tmp.File("f.h5");
  h5::WriteFileAtomic(path, [](const h5::Node& f) { f.Write("x", std::vector<double>{1.0, 2.0}, {2}); });
  Edit(path, [](hid_t f) {
    // A chunked dataset of 2^40 elements (HDF5 stores none until written) and a contiguous
    // one of 1000 whose storage was never allocated.
    const hsize_t huge = hsize_t{1} << 40, chunk = 1024, small = 1000;
    hid_t space = H5Screate_simple(1, &huge, nullptr);
    hid_t plist = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(plist, 1, &chunk);
    H5Dclose(H5Dcreate2(f, "chunked", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, plist, H5P_DEFAULT));
    H5Pclose(plist);
    H5Sclose(space);
    space = H5Screate_simple(1, &small, nullptr);
    plist = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_alloc_time(plist, H5D_ALLOC_TIME_LATE);
    H5Dclose(H5Dcreate2(f, "unstored", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, plist, H5P_DEFAULT));
    H5Pclose(plist);
    H5Sclose(space);
  });
  const h5::Node f = h5::OpenFile(path);
  EXPECT_EQ(f.ReadDoubles("x").size(), 2u);
  ExpectInputError([&] { f.ReadDoubles("chunked"); }, "claims 1099511627776 elements");
  ExpectInputError([&] { f.ReadDoubles("unstored"); }, "claims 1000 elements but stores 0 bytes");
}

TEST(CorruptFiles, CeilingWithNonIntegralCountsAndOffsets) {
  const testing::ScopedTempDir tmp("corrupt_ceiling");
  CeilingResult c;
  c.method = "sampling";
  c.env = "pendulum";
  c.policy = "lqr";
  c.spec = "x0 < 1";
  c.unsafe_total = 1;
  CeilingState st;
  st.window = 3;
  st.label = RecoveryLabel::kRecoverable;
  c.states.push_back(st);
  c.certificates.push_back(RowMat::Constant(3, 1, 0.5));
  const std::string good = tmp.File("good.h5");
  SaveCeiling(c, good);
  EXPECT_EQ(LoadCeiling(good).states.size(), 1u);
  const std::string nan_work = tmp.File("nan_work.h5");
  SaveCeiling(c, nan_work);
  Edit(nan_work, [](hid_t f) { ReplaceDataset(f, "work", {1}, {std::nan("")}); });
  ExpectInputError([&] { LoadCeiling(nan_work); }, "is not a count");
  const std::string far = tmp.File("far.h5");
  SaveCeiling(c, far);
  // Offsets 0, 3 -> 0.5, 3: not a row; and 0, 3 with a middle state pointing past the rows
  // used to copy out of range.
  Edit(far, [](hid_t f) { ReplaceDataset(f, "certificates/offsets", {2}, {0.0, 2.5}); });
  EXPECT_THROW(LoadCeiling(far), InputError);
}

TEST(CorruptFiles, AttackSetWithIndicesOutsideIt) {
  const testing::ScopedTempDir tmp("corrupt_attack");
  const auto env = MakeEnv("pendulum");
  const auto lqr = ResolvePolicy("lqr", *env);
  const Spec spec = Spec::Parse(env->Spec().default_spec, env->Spec().variables);
  const NominalTrajectory nominal = MakeNominal(*env, *lqr, spec, 1);
  AttackOptions o;
  o.seed = 3;
  const AttackSet set =
      RandomAttack(*env, *lqr, spec, nominal, MakeBox(env->Spec(), env->Spec().default_filter, 0.3), 30, o);
  const auto write = [&](const std::string& name, const std::function<void(hid_t)>& edit) {
    const std::string path = tmp.File(name);
    SaveAttackSet(set, path);
    Edit(path, edit);
    return path;
  };
  const std::string nan_interventions =
      write("a.h5", [&](hid_t f) { ReplaceDataset(f, "evals/interventions", {30}, std::vector<double>(30, NAN)); });
  ExpectInputError([&] { LoadAttackSet(nan_interventions); }, "interventions");
  const std::string bad_offsets = write("b.h5", [&](hid_t f) {
    std::vector<double> offs(set.unsafe_offsets.size(), 0.0);
    offs.back() = 1e9;  // past the rollout rows
    ReplaceDataset(f, "unsafe_rollouts/offsets", {offs.size()}, offs);
  });
  ExpectInputError([&] { LoadAttackSet(bad_offsets); }, "unsafe_rollouts/offsets");
  const std::string bad_filter = write("c.h5", [](hid_t f) {
    H5Adelete(f, "filter");
    const hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, 3);
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(f, "filter", t, space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, t, "[x,");
    H5Aclose(a);
    H5Sclose(space);
    H5Tclose(t);
  });
  ExpectInputError([&] { LoadAttackSet(bad_filter); }, "attribute 'filter' is not a JSON list");
}

}  // namespace
}  // namespace advshield

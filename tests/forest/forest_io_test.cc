#include <gtest/gtest.h>
#include <hdf5.h>

#include <filesystem>
#include <fstream>

#include "../temp_dir.h"
#include "advshield/core/error.h"
#include "advshield/core/rng.h"
#include "advshield/forest/forest.h"
#include "advshield/io/files.h"

namespace advshield::forest {
namespace {

namespace fs = std::filesystem;

class ForestFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    Rng rng(5);
    X_.resize(800, 4);
    y_.resize(800);
    for (int i = 0; i < 800; ++i) {
      for (int j = 0; j < 4; ++j) X_(i, j) = rng.Normal();
      y_[i] = X_(i, 0) * X_(i, 1) + 0.3 * X_(i, 2) > 0 ? 1 : 0;
    }
    ForestOptions o;
    o.n_trees = 12;
    o.class_weight = ClassWeight::kBalanced;
    o.min_samples_leaf = 2;
    rf_ = RandomForest::Fit(X_, y_, o, 42);
    rf_.SetMetadata(R"({"env": "pendulum", "inputs": ["theta", "omega"]})");
  }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  // Saves the forest and edits the file through `edit(file_id)`.
  std::string SavedAndEdited(const std::string& name, const std::function<void(hid_t)>& edit) const {
    const std::string path = Path(name);
    rf_.Save(path);
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    EXPECT_GE(f, 0);
    edit(f);
    H5Fclose(f);
    return path;
  }

  static void WriteIntAttr(hid_t f, const char* name, int64_t v) {
    const hid_t a = H5Aopen(f, name, H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_INT64, &v);
    H5Aclose(a);
  }

  static void ReplaceInt32Dataset(hid_t f, const char* name, const std::vector<int32_t>& v) {
    H5Ldelete(f, name, H5P_DEFAULT);
    const hsize_t dims[1] = {v.size()};
    const hid_t s = H5Screate_simple(1, dims, nullptr);
    const hid_t d = H5Dcreate2(f, name, H5T_NATIVE_INT32, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(d, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Dclose(d);
    H5Sclose(s);
  }

  static std::vector<int32_t> ReadInt32Dataset(hid_t f, const char* name) {
    const hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
    const hid_t s = H5Dget_space(d);
    std::vector<int32_t> v(H5Sget_simple_extent_npoints(s));
    H5Dread(d, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Sclose(s);
    H5Dclose(d);
    return v;
  }

  // Expects Load(path) to throw an InputError whose message contains `needle`.
  static void ExpectLoadError(const std::string& path, const std::string& needle) {
    try {
      RandomForest::Load(path);
      ADD_FAILURE() << "expected InputError for " << path;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  }

  testing::ScopedTempDir tmp_{"forest_io"};
  const fs::path& dir_ = tmp_.path();
  RowMat X_;
  std::vector<int> y_;
  RandomForest rf_;
};

TEST_F(ForestFileTest, SaveLoadRoundTripIsExact) {
  const std::string path = Path("rf.h5");
  rf_.Save(path);
  EXPECT_FALSE(fs::exists(TempPathFor(path)));
  const RandomForest back = RandomForest::Load(path);
  EXPECT_EQ(back.NumFeatures(), 4);
  EXPECT_EQ(back.NumClasses(), 2);
  EXPECT_EQ(back.NumTrees(), 12);
  EXPECT_EQ(back.NumNodes(), rf_.NumNodes());
  EXPECT_EQ(back.MaxDepth(), rf_.MaxDepth());
  EXPECT_EQ(back.Options().min_samples_leaf, 2);
  EXPECT_EQ(back.Options().class_weight, ClassWeight::kBalanced);
  EXPECT_EQ(back.Metadata(), rf_.Metadata());
  EXPECT_TRUE((back.FeatureImportances().array() == rf_.FeatureImportances().array()).all());
  Rng rng(9);
  RowMat Xt(2000, 4);
  for (int i = 0; i < Xt.rows(); ++i)
    for (int j = 0; j < 4; ++j) Xt(i, j) = rng.Normal();
  EXPECT_TRUE((back.PredictProba(Xt).array() == rf_.PredictProba(Xt).array()).all());
  // saving again over an existing file replaces it atomically
  back.Save(path);
  EXPECT_EQ(RandomForest::Load(path).NumNodes(), rf_.NumNodes());
}

TEST_F(ForestFileTest, MissingOrForeignFilesAreInputErrors) {
  ExpectLoadError(Path("absent.h5"), "does not exist");
  { std::ofstream(Path("text.h5")) << "not a forest\n"; }
  ExpectLoadError(Path("text.h5"), "not an HDF5 file");
  {
    const hid_t f = H5Fcreate(Path("other.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    H5Fclose(f);
  }
  ExpectLoadError(Path("other.h5"), "is not an advshield random forest");
}

TEST_F(ForestFileTest, VersionAndShapeMismatchesAreInputErrors) {
  ExpectLoadError(SavedAndEdited("v.h5", [](hid_t f) { WriteIntAttr(f, "version", 7); }),
                  "format version 7; this advshield reads version 1");
  ExpectLoadError(SavedAndEdited("d.h5", [](hid_t f) { WriteIntAttr(f, "n_features", 5); }),
                  "dataset 'importances' has shape 4 but 5 is expected");
  ExpectLoadError(SavedAndEdited("k.h5", [](hid_t f) { WriteIntAttr(f, "n_classes", 3); }),
                  "dataset 'leaf_value' has shape");
  ExpectLoadError(SavedAndEdited("m.h5", [](hid_t f) { H5Ldelete(f, "threshold", H5P_DEFAULT); }),
                  "dataset 'threshold' is missing");
  // a child pointing backwards would loop forever: rejected
  ExpectLoadError(SavedAndEdited("c.h5",
                                 [](hid_t f) {
                                   std::vector<int32_t> child = ReadInt32Dataset(f, "child");
                                   child[0] = 0;
                                   ReplaceInt32Dataset(f, "child", child);
                                 }),
                  "node 0 has right child 0 outside (1, ");
  ExpectLoadError(SavedAndEdited("f.h5",
                                 [](hid_t f) {
                                   std::vector<int32_t> feature = ReadInt32Dataset(f, "feature");
                                   feature[0] = 4;
                                   ReplaceInt32Dataset(f, "feature", feature);
                                 }),
                  "node 0 splits on feature 4 of 4");
}

TEST_F(ForestFileTest, UnwritablePathIsAnInputErrorAndLeavesNoFile) {
  const std::string path = Path("no/such/dir/rf.h5");
  try {
    rf_.Save(path);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot write forest file"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(path));
  EXPECT_THROW(RandomForest().Save(Path("empty.h5")), InputError);
}

}  // namespace
}  // namespace advshield::forest

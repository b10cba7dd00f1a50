// h5::WriteFileAtomic: the file appears whole or not at all.
#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "../temp_dir.h"
#include "advshield/io/files.h"
#include "advshield/io/hdf5.h"

namespace advshield {
namespace {

namespace fs = std::filesystem;

class Hdf5AtomicTest : public ::testing::Test {
 protected:
  void SetUp() override { path_ = (dir_ / "f.h5").string(); }
  testing::ScopedTempDir tmp_{"h5_atomic"};
  const fs::path& dir_ = tmp_.path();
  std::string path_;
};

TEST_F(Hdf5AtomicTest, WritesTheFileAndLeavesNoTemporary) {
  h5::WriteFileAtomic(path_, [](const h5::Node& f) {
    f.SetAttr("version", int64_t{7});
    f.Write("x", std::vector<double>{1.5, -2.0, 3.25}, {3});
  });
  EXPECT_FALSE(fs::exists(TempPathFor(path_)));
  const h5::Node f = h5::OpenFile(path_);
  EXPECT_EQ(f.GetInt("version"), 7);
  std::vector<uint64_t> dims;
  EXPECT_EQ(f.ReadDoubles("x", &dims), (std::vector<double>{1.5, -2.0, 3.25}));
  EXPECT_EQ(dims, (std::vector<uint64_t>{3}));
}

TEST_F(Hdf5AtomicTest, AFailedWriteKeepsTheOldFileAndRemovesTheTemporary) {
  h5::WriteFileAtomic(path_, [](const h5::Node& f) { f.SetAttr("version", int64_t{1}); });
  EXPECT_THROW(h5::WriteFileAtomic(path_,
                                   [](const h5::Node& f) {
                                     f.SetAttr("version", int64_t{2});
                                     throw std::runtime_error("disk full");
                                   }),
               std::runtime_error);
  EXPECT_FALSE(fs::exists(TempPathFor(path_)));
  EXPECT_EQ(h5::OpenFile(path_).GetInt("version"), 1);
}

}  // namespace
}  // namespace advshield

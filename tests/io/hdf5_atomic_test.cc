// h5::WriteFileAtomic: the file appears whole or not at all, and the same content gives the
// same bytes (no modification times in the file).
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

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

TEST_F(Hdf5AtomicTest, TheSameContentWrittenTwiceGivesTheSameBytes) {
  const auto write = [](const h5::Node& f) {
    f.SetAttr("version", int64_t{3});
    const h5::Node g = f.CreateGroup("group");
    g.Write("small", std::vector<double>{1.0, 2.0}, {2});
    g.Write("large", std::vector<double>(5000, 0.25), {1000, 5});  // chunked and compressed
  };
  const std::string second = (dir_ / "g.h5").string();
  h5::WriteFileAtomic(path_, write);
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // HDF5 times have 1-s resolution
  h5::WriteFileAtomic(second, write);
  EXPECT_EQ(ReadFile(path_), ReadFile(second));
}

}  // namespace
}  // namespace advshield

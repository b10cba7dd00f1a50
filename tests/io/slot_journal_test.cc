// SlotJournal: records survive a reopen with the same key, a record cut short or damaged by a
// kill ends what is kept (and the file is cut back to it), another key starts afresh.
#include "advshield/io/slot_journal.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "../temp_dir.h"
#include "advshield/io/files.h"

namespace advshield {
namespace {

namespace fs = std::filesystem;

TEST(SlotJournal, KeepsWholeRecordsOfItsKeyAndDropsACutOrDamagedTail) {
  testing::ScopedTempDir dir("slot_journal");
  const std::string path = dir.File("j.journal");
  const std::string binary("a\0b\nc", 5);  // bytes with a NUL and a newline
  {
    SlotJournal j(path, "key-1");
    EXPECT_EQ(j.Loaded(), 0);
    j.Record(7, "seven");
    j.Record(3, binary);
    j.Record(12, "");
  }
  const auto whole = static_cast<int64_t>(fs::file_size(path));
  {
    SlotJournal j(path, "key-1");
    ASSERT_EQ(j.Loaded(), 3);
    ASSERT_NE(j.Find(7), nullptr);
    EXPECT_EQ(*j.Find(7), "seven");
    EXPECT_EQ(*j.Find(3), binary);
    EXPECT_EQ(*j.Find(12), "");
    EXPECT_EQ(j.Find(4), nullptr);
  }
  // A kill in the middle of the last record (24 bytes: index, size, checksum): cut 5 bytes.
  fs::resize_file(path, static_cast<uintmax_t>(whole - 5));
  {
    SlotJournal j(path, "key-1");
    EXPECT_EQ(j.Loaded(), 2);
    EXPECT_EQ(j.Find(12), nullptr);
    EXPECT_EQ(static_cast<int64_t>(fs::file_size(path)), whole - 24);  // cut back to the last whole record
    j.Record(12, "again");                                             // appended after the good records
  }
  {
    SlotJournal j(path, "key-1");
    EXPECT_EQ(j.Loaded(), 3);
    EXPECT_EQ(*j.Find(12), "again");
  }
  // A flipped byte inside the second record's bytes fails its checksum: only the first is kept.
  std::string text = ReadFile(path);
  const size_t second = text.find(binary);
  ASSERT_NE(second, std::string::npos);
  text[second] = 'z';
  WriteFileAtomic(path, text);
  {
    SlotJournal j(path, "key-1");
    EXPECT_EQ(j.Loaded(), 1);
    EXPECT_EQ(*j.Find(7), "seven");
  }
  // Another key: nothing is reused, and the file holds the header alone.
  {
    SlotJournal j(path, "key-2");
    EXPECT_EQ(j.Loaded(), 0);
  }
  EXPECT_EQ(ReadFile(path), "advshield slot journal v1 key-2\n");
  SlotJournal j(path, "key-2");
  j.Remove();
  EXPECT_FALSE(fs::exists(path));
}

}  // namespace
}  // namespace advshield

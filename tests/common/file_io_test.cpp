#include "common/file_io.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "common/errors.h"

namespace hoverlab {
namespace {

TEST(Sha256Hex, MatchesPublishedTestVectors) {
  // FIPS 180-2 appendix B.1 and the empty message.
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(WriteFileAtomic, WritesWholeFileAndLeavesNoTemporary) {
  const auto dir = std::filesystem::temp_directory_path() / "hoverlab_file_io_test";
  std::filesystem::create_directories(dir);
  const auto path = (dir / "out.txt").string();
  WriteFileAtomic(path, "first");
  WriteFileAtomic(path, "second contents");
  EXPECT_EQ(ReadFile(path), "second contents");
  int entries = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) { (void)entry; ++entries; }
  EXPECT_EQ(entries, 1);
  std::filesystem::remove_all(dir);
}

TEST(WriteFileAtomic, FailsIntoMissingDirectoryWithoutCreatingAnything) {
  EXPECT_THROW(WriteFileAtomic("/nonexistent-dir-hoverlab/x.json", "x"), std::runtime_error);
}

TEST(ReadFile, MissingFileIsInputErrorNamingTheFile) {
  try {
    ReadFile("/nonexistent-hoverlab.toml");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "/nonexistent-hoverlab.toml");
  }
}

}  // namespace
}  // namespace hoverlab

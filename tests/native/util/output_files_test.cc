// Outputs complete or absent (util/output_files.h): a write that fails (a full disk, simulated
// with a file size limit), an uncommitted file or stage, and output folders that cannot be used.
#include "util/output_files.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "test_support.h"

namespace meshcap {
namespace {

namespace fs = std::filesystem;

TEST(WriteFileAtomically, ReplacesTheFileAndLeavesNoTemporary) {
  const fs::path dir = testing::ScratchDir("atomic_replace");
  testing::WriteText(dir / "run.json", "old");
  WriteFileAtomically(dir / "run.json", "new contents");
  EXPECT_EQ(testing::ReadFile(dir / "run.json"), "new contents");
  EXPECT_EQ(testing::ListFolder(dir), std::vector<std::string>{"run.json"});
}

TEST(WriteFileAtomically, AFailedWriteNamesTheFileAndKeepsThePreviousOne) {
  const fs::path dir = testing::ScratchDir("atomic_full");
  testing::WriteText(dir / "run.json", "previous run");
  std::string message;
  {
    testing::FileSizeLimit limit(1000);
    message = testing::InvalidArgumentMessage(
        [&] { WriteFileAtomically(dir / "run.json", std::string(100000, 'x')); });
  }
  EXPECT_NE(message.find((dir / "run.json").string()), std::string::npos) << message;
  EXPECT_NE(message.find("writing failed"), std::string::npos) << message;
  EXPECT_EQ(testing::ReadFile(dir / "run.json"), "previous run");
  EXPECT_EQ(testing::ListFolder(dir), std::vector<std::string>{"run.json"});  // no temporary left
}

TEST(AtomicFile, UncommittedLeavesThePreviousFile) {
  const fs::path dir = testing::ScratchDir("atomic_uncommitted");
  testing::WriteText(dir / "tracks.npz", "previous");
  {
    AtomicFile file(dir / "tracks.npz");
    file.stream() << "half of a new file";
  }
  EXPECT_EQ(testing::ReadFile(dir / "tracks.npz"), "previous");
  EXPECT_EQ(testing::ListFolder(dir), std::vector<std::string>{"tracks.npz"});
}

TEST(PrepareOutputFolder, CreatesTheFolderAndLeavesItEmpty) {
  const fs::path dir = testing::ScratchDir("prepare") / "a" / "b";
  PrepareOutputFolder(dir, "output folder");
  EXPECT_TRUE(fs::is_directory(dir));
  EXPECT_TRUE(testing::ListFolder(dir).empty());
}

TEST(PrepareOutputFolder, UnusableFoldersAreNamed) {
  const fs::path dir = testing::ScratchDir("prepare_bad");
  testing::WriteText(dir / "file", "x");
  auto message = [](const fs::path& path) {
    return testing::InvalidArgumentMessage([&] { PrepareOutputFolder(path, "cache folder"); });
  };
  EXPECT_EQ(message(""), "cache folder is an empty path: give a folder");
  EXPECT_EQ(message(dir / "file"),
            "cache folder '" + (dir / "file").string() + "' exists and is not a folder");
  const std::string below = message(dir / "file" / "sub");
  EXPECT_EQ(below.rfind("cache folder '" + (dir / "file" / "sub").string() +
                            "' cannot be created", 0), 0u) << below;
  // A folder that takes no byte (a full disk): found by the probe, before any work.
  std::string full;
  {
    testing::FileSizeLimit limit(0);
    full = message(dir / "full");
  }
  EXPECT_NE(full.find("'" + (dir / "full").string() + "' cannot be written"), std::string::npos)
      << full;
  EXPECT_TRUE(testing::ListFolder(dir / "full").empty());  // the probe is removed
}

TEST(StagedOutputs, UncommittedKeepsThePreviousOutputs) {
  const fs::path out = testing::ScratchDir("staged_uncommitted");
  testing::WriteText(out / "anim.pc2", "previous anim");
  {
    StagedOutputs stage(out);
    testing::WriteText(stage.dir() / "anim.pc2", "new anim");
    EXPECT_EQ(stage.Named((stage.dir() / "anim.pc2").string() + ": writing failed"),
              (out / "anim.pc2").string() + ": writing failed");
  }
  EXPECT_EQ(testing::ReadFile(out / "anim.pc2"), "previous anim");
  EXPECT_EQ(testing::ListFolder(out), std::vector<std::string>{"anim.pc2"});
}

TEST(StagedOutputs, CommitMovesEveryFileIntoPlace) {
  const fs::path out = testing::ScratchDir("staged_commit");
  testing::WriteText(out / "anim.pc2", "previous anim");
  testing::WriteText(out / "notes.txt", "the user's");
  {
    StagedOutputs stage(out);
    testing::WriteText(stage.dir() / "anim.pc2", "new anim");
    testing::WriteText(stage.dir() / "run.json", "new run");
    stage.Commit({"anim.pc2", "run.json"});
  }
  EXPECT_EQ(testing::ReadFile(out / "anim.pc2"), "new anim");
  EXPECT_EQ(testing::ReadFile(out / "run.json"), "new run");
  EXPECT_EQ(testing::ListFolder(out), (std::vector<std::string>{"anim.pc2", "notes.txt", "run.json"}));
}

}  // namespace
}  // namespace meshcap

// Outputs complete or absent (util/output_files.h): a write that fails (a full disk, simulated
// with a file size limit), an uncommitted file or stage, output folders that cannot be used, a
// commit that fails midway, and what a killed process left behind.
#include "util/output_files.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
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

TEST(WriteFileAtomically, KeepsASymbolicLinkAndThePermissions) {
  const fs::path dir = testing::ScratchDir("atomic_link");
  fs::create_directories(dir / "shared");
  testing::WriteText(dir / "shared" / "calibration.json", "old");
  fs::permissions(dir / "shared" / "calibration.json", fs::perms::owner_read |
                  fs::perms::owner_write | fs::perms::group_read);  // 0640
  fs::create_symlink("shared/calibration.json", dir / "calibration.json");
  WriteFileAtomically(dir / "calibration.json", "new");
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(dir / "calibration.json")));
  EXPECT_EQ(testing::ReadFile(dir / "shared" / "calibration.json"), "new");
  EXPECT_EQ(fs::status(dir / "shared" / "calibration.json").permissions(),
            fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  EXPECT_EQ(testing::ListFolder(dir / "shared"), std::vector<std::string>{"calibration.json"});
  // A link to a file not there yet (dangling) creates that file.
  fs::create_symlink("shared/later.json", dir / "later.json");
  WriteFileAtomically(dir / "later.json", "made");
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(dir / "later.json")));
  EXPECT_EQ(testing::ReadFile(dir / "shared" / "later.json"), "made");
}

TEST(WriteFileAtomically, AFailedWriteThroughALinkNamesTheLinkAndItsTarget) {
  const fs::path dir = testing::ScratchDir("atomic_link_full");
  fs::create_directories(dir / "shared");
  testing::WriteText(dir / "shared" / "calibration.json", "previous");
  fs::create_symlink("shared/calibration.json", dir / "calibration.json");
  std::string message;
  {
    testing::FileSizeLimit limit(1000);
    message = testing::InvalidArgumentMessage(
        [&] { WriteFileAtomically(dir / "calibration.json", std::string(100000, 'x')); });
  }
  EXPECT_EQ(message.rfind((dir / "calibration.json").string() + " (a link to " +
                              (dir / "shared" / "calibration.json").string() + "): writing failed",
                          0),
            0u)
      << message;
  EXPECT_EQ(testing::ReadFile(dir / "shared" / "calibration.json"), "previous");
}

TEST(WriteFileAtomically, RefusesALoopOfLinksAndLeavesIt) {
  const fs::path dir = testing::ScratchDir("atomic_link_loop");
  fs::create_symlink("b.json", dir / "a.json");
  fs::create_symlink("a.json", dir / "b.json");
  try {
    WriteFileAtomically(dir / "a.json", "new");
    FAIL() << "a loop of links was written through";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("a.json: cannot write (too many levels of symbolic"),
              std::string::npos) << e.what();
  }
  // Replacing one link of the loop with a file used to break the loop without a word.
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(dir / "a.json")));
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(dir / "b.json")));
  EXPECT_EQ(testing::ListFolder(dir), (std::vector<std::string>{"a.json", "b.json"}));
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

TEST(StagedOutputs, CommitMovesAsidePreviousOutputsItSupersedes) {
  const fs::path out = testing::ScratchDir("staged_superseded");
  testing::WriteText(out / "anim.pc2", "previous anim");
  testing::WriteText(out / "eval.json", "previous eval");
  {
    StagedOutputs stage(out);
    testing::WriteText(stage.dir() / "anim.pc2", "new anim");
    stage.Commit({"anim.pc2"}, {"eval.json", "report.html"});
  }
  EXPECT_EQ(testing::ReadFile(out / "anim.pc2"), "new anim");
  EXPECT_EQ(testing::ListFolder(out), std::vector<std::string>{"anim.pc2"});
}

// A target that cannot be replaced (a folder where report.html goes) fails after the files
// before it were moved in: the previous set comes back whole, the new file without a previous
// version is taken out again, the superseded one is back, and nothing is left over.
TEST(StagedOutputs, ACommitFailingMidwayPutsThePreviousSetBack) {
  const fs::path out = testing::ScratchDir("staged_midway");
  testing::WriteText(out / "anim.pc2", "previous anim");
  testing::WriteText(out / "run.json", "previous run");
  testing::WriteText(out / "eval.json", "previous eval");
  testing::WriteText(out / "report.html" / "user.txt", "a folder in the way");
  std::string message;
  {
    StagedOutputs stage(out);
    for (const char* name : {"anim.pc2", "tracks.npz", "report.html", "run.json"})
      testing::WriteText(stage.dir() / name, std::string("new ") + name);
    message = testing::InvalidArgumentMessage(
        [&] { stage.Commit({"anim.pc2", "tracks.npz", "report.html", "run.json"}, {"eval.json"}); });
  }
  EXPECT_EQ(message.rfind((out / "report.html").string() +
                              ": cannot move the new file into place (", 0), 0u) << message;
  EXPECT_NE(message.find("the previous outputs are kept"), std::string::npos) << message;
  EXPECT_EQ(testing::ListFolder(out),
            (std::vector<std::string>{"anim.pc2", "eval.json", "report.html", "run.json"}));
  EXPECT_EQ(testing::ReadFile(out / "anim.pc2"), "previous anim");
  EXPECT_EQ(testing::ReadFile(out / "run.json"), "previous run");
  EXPECT_EQ(testing::ReadFile(out / "eval.json"), "previous eval");
  EXPECT_EQ(testing::ReadFile(out / "report.html" / "user.txt"), "a folder in the way");
}

// Silhouettes' camera folders: each new folder replaces the previous one whole, so none of the
// previous files in it (frames the new set does not have) is left among the new ones.
TEST(StagedOutputs, CommitReplacesFoldersWhole) {
  const fs::path out = testing::ScratchDir("staged_folders");
  testing::WriteText(out / "cam0" / "000000.png", "previous 0");
  testing::WriteText(out / "cam0" / "000001.png", "previous 1");
  testing::WriteText(out / "notes.txt", "the user's");
  {
    StagedOutputs stage(out);
    testing::WriteText(stage.dir() / "cam0" / "000000.png", "new 0");
    testing::WriteText(stage.dir() / "cam1" / "000000.png", "new 0");
    stage.Commit({"cam0", "cam1"});
  }
  EXPECT_EQ(testing::ListFolder(out), (std::vector<std::string>{"cam0", "cam1", "notes.txt"}));
  EXPECT_EQ(testing::ListFolder(out / "cam0"), std::vector<std::string>{"000000.png"});
  EXPECT_EQ(testing::ReadFile(out / "cam0" / "000000.png"), "new 0");
  EXPECT_EQ(testing::ReadFile(out / "cam1" / "000000.png"), "new 0");
}

// A file where a new folder goes is not replaced: the folders moved in before it go back out,
// the previous ones come back.
TEST(StagedOutputs, AFileWhereAFolderGoesPutsThePreviousFoldersBack) {
  const fs::path out = testing::ScratchDir("staged_folder_file");
  testing::WriteText(out / "cam0" / "000000.png", "previous 0");
  testing::WriteText(out / "cam1", "a file in the way");
  std::string message;
  {
    StagedOutputs stage(out);
    testing::WriteText(stage.dir() / "cam0" / "000000.png", "new 0");
    testing::WriteText(stage.dir() / "cam1" / "000000.png", "new 0");
    message = testing::InvalidArgumentMessage([&] { stage.Commit({"cam0", "cam1"}); });
  }
  const std::string expected = (out / "cam1").string() + ": cannot move the new file into place (";
  EXPECT_EQ(message.rfind(expected, 0), 0u) << message;
  EXPECT_EQ(testing::ListFolder(out), (std::vector<std::string>{"cam0", "cam1"}));
  EXPECT_EQ(testing::ReadFile(out / "cam0" / "000000.png"), "previous 0");
  EXPECT_EQ(testing::ReadFile(out / "cam1"), "a file in the way");
}

TEST(StagedOutputs, ACommitRefusesAMissingNewFileBeforeTouchingAnything) {
  const fs::path out = testing::ScratchDir("staged_missing");
  testing::WriteText(out / "anim.pc2", "previous anim");
  {
    StagedOutputs stage(out);
    testing::WriteText(stage.dir() / "anim.pc2", "new anim");
    EXPECT_EQ(testing::InvalidArgumentMessage([&] { stage.Commit({"anim.pc2", "run.json"}); }),
              (out / "run.json").string() + ": the new file was not written");
  }
  EXPECT_EQ(testing::ReadFile(out / "anim.pc2"), "previous anim");
  EXPECT_EQ(testing::ListFolder(out), std::vector<std::string>{"anim.pc2"});
}

// The pid of a process that has ended (and been reaped).
pid_t EndedProcess() {
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);
  return child;
}

TEST(RemoveAbandonedOutputs, RemovesWhatAnEndedProcessLeftAndKeepsTheRest) {
  const fs::path out = testing::ScratchDir("abandoned");
  const std::string dead = std::to_string(EndedProcess());
  const std::string live = std::to_string(getppid());  // running: the test's parent
  const std::string self = std::to_string(getpid());
  const std::vector<std::string> kept = {
      "." + std::string("anim.pc2.") + live + ".3.tmp", ".meshcap_partial." + live + ".1",
      ".meshcap_partial." + self + ".7", ".notes.txt", ".x.tmp", "anim.pc2",
      "anim.pc2." + dead + ".1.tmp"};  // not hidden: not a name of ours
  for (const std::string& name : kept)
    if (name.find("partial") != std::string::npos)
      fs::create_directories(out / name);
    else
      testing::WriteText(out / name, "kept");
  testing::WriteText(out / (".meshcap_partial." + dead + ".1") / (".anim.pc2." + dead + ".2.tmp"),
                     std::string(3000, 'x'));
  testing::WriteText(out / (".run.json." + dead + ".4.tmp"), "half");
  testing::WriteText(out / (".meshcap_probe." + dead + ".5"), "probe");

  const std::vector<std::string> notes = PrepareOutputFolder(out, "output folder");
  std::vector<std::string> expected = kept;
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(testing::ListFolder(out), expected);
  ASSERT_EQ(notes.size(), 3u);
  const std::string stage = (out / (".meshcap_partial." + dead + ".1")).string();
  bool named = false;
  for (const std::string& note : notes)
    named = named || note == "removed " + stage + " (2.9 KiB), left by meshcap process " + dead +
                                 ", which no longer runs";
  EXPECT_TRUE(named) << notes[0] << "\n" << notes[1] << "\n" << notes[2];
  EXPECT_TRUE(RemoveAbandonedOutputs(out).empty());
  EXPECT_TRUE(RemoveAbandonedOutputs(out / "missing").empty());
}

// The folder of one output file (hull -o, calib convert) may be anyone's: only that file's
// temporaries and meshcap's probes are removed there.
TEST(RemoveAbandonedOutputs, BesideOneFileOnlyItsOwnTemporaries) {
  const fs::path out = testing::ScratchDir("abandoned_one_file");
  const std::string dead = std::to_string(EndedProcess());
  const std::vector<std::string> kept = {".other.txt." + dead + ".0.tmp",
                                         ".hull.ply.bak." + dead + ".0.tmp", "hull.ply"};
  for (const std::string& name : kept) testing::WriteText(out / name, "kept");
  testing::WriteText(out / (".meshcap_partial." + dead + ".1") / "x", "a stage");
  testing::WriteText(out / (".hull.ply." + dead + ".3.tmp"), "half");
  testing::WriteText(out / (".meshcap_probe." + dead + ".5"), "probe");

  const std::vector<std::string> notes = PrepareOutputFolder(out, "output folder", "hull.ply");
  std::vector<std::string> expected = kept;
  expected.push_back(".meshcap_partial." + dead + ".1");
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(testing::ListFolder(out), expected);
  EXPECT_EQ(notes.size(), 2u);
  // Without a name the whole folder is cleaned, as run's OUT is.
  EXPECT_EQ(RemoveAbandonedOutputs(out).size(), 3u);
}

// A process killed while it replaced the outputs: its stage holds the list of the commit, some
// previous files moved aside and some new ones moved in. The previous set comes back.
TEST(RemoveAbandonedOutputs, UndoesACommitThatAKilledProcessLeftHalfDone) {
  const fs::path out = testing::ScratchDir("abandoned_commit");
  const std::string dead = std::to_string(EndedProcess());
  const fs::path stage = out / (".meshcap_partial." + dead + ".1");
  testing::WriteText(stage / ".meshcap_commit", "+anim.pc2\n+tracks.npz\n+run.json\n-eval.json\n");
  testing::WriteText(stage / ".meshcap_previous" / "anim.pc2", "previous anim");
  testing::WriteText(stage / ".meshcap_previous" / "run.json", "previous run");
  testing::WriteText(stage / ".meshcap_previous" / "eval.json", "previous eval");
  testing::WriteText(out / "anim.pc2", "new anim");      // moved in
  testing::WriteText(out / "tracks.npz", "new tracks");  // moved in, had no previous version
  testing::WriteText(stage / "run.json", "new run");     // not yet
  const std::vector<std::string> notes = RemoveAbandonedOutputs(out);
  EXPECT_EQ(testing::ListFolder(out), (std::vector<std::string>{"anim.pc2", "eval.json", "run.json"}));
  EXPECT_EQ(testing::ReadFile(out / "anim.pc2"), "previous anim");
  EXPECT_EQ(testing::ReadFile(out / "run.json"), "previous run");
  EXPECT_EQ(testing::ReadFile(out / "eval.json"), "previous eval");
  ASSERT_EQ(notes.size(), 2u);
  EXPECT_EQ(notes[0], "put back the previous outputs that process " + dead +
                          " was replacing when it was stopped");
}

}  // namespace
}  // namespace meshcap

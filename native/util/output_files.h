// Output files that are complete or absent (README, Command line): every output is written under
// a temporary name in its own folder and renamed into place only when all of it was written
// (flushed, the stream still good), so a failure, a full disk or a cancellation never leaves a
// truncated file and never touches the previous one. A failed write throws
// std::invalid_argument naming the file (the output folder is the caller's input).
#pragma once

#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace meshcap {

// One output file: write to stream(), then Commit(). Destroyed uncommitted (an exception, a
// cancellation), it removes its temporary and leaves `path` as it was. A `path` that is a
// symbolic link stays one: the file it names is replaced; a replaced file keeps its permissions.
// path() is the file written (the link's target).
class AtomicFile;
// The file writing `path` replaces: `path`, or the file its symbolic link(s) name. Throws
// std::invalid_argument for a loop of links.
std::filesystem::path WriteTarget(const std::filesystem::path& path);
class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path path, bool binary = true);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ofstream& stream() { return out_; }
  const std::filesystem::path& path() const { return path_; }
  // Flushes and closes the temporary, checking every write, and renames it to path().
  void Commit();
  // Removes the temporary; path() stays as it was. Commit() or Discard() end the file.
  void Discard();

 private:
  [[noreturn]] void Fail(const std::string& what);
  std::filesystem::path path_, temp_;
  std::string shown_;  // for messages: the path given, and the file its link names
  std::ofstream out_;
  bool open_ = false;
};

// The whole of `bytes` to `path`, complete or not at all.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes);

// What a meshcap process that no longer runs left in `dir` (killed, a second Ctrl-C): its
// hidden temporaries `.<name>.<pid>.<n>.tmp`, probes `.meshcap_probe.<pid>.<n>` and stage
// folders `.meshcap_partial.<pid>.<n>` (StagedOutputs), found by the pid in their name: one whose
// process is gone (kill(pid, 0) fails with ESRCH) is removed; a stage folder that was being
// committed first puts the previous outputs back (StagedOutputs::Commit). Returns one sentence
// per item saying what was done (empty when nothing was left); never throws, and does nothing
// when `dir` is not a folder. A process of another pid namespace writing into the same folder
// would look gone: do not share an output folder across containers. With `only_name` (the
// folder of a single output file, which may be anyone's), only that file's temporaries
// `.<only_name>.<pid>.<n>.tmp` and the probes are removed: no other name, no stage folder.
std::vector<std::string> RemoveAbandonedOutputs(
    const std::filesystem::path& dir, const std::optional<std::string>& only_name = std::nullopt);

// The folder a command writes into, checked before any computation: `dir` is created when
// missing, what a meshcap process that no longer runs left there is removed
// (RemoveAbandonedOutputs, whose sentences are returned) and a probe file written and removed
// in it. Throws std::invalid_argument naming `what` ("output folder", "cache folder") and the
// path when it is empty, is a file, cannot be created or cannot be written. `only_name` is
// RemoveAbandonedOutputs' (the folder of one output file: only that file's temporaries).
std::vector<std::string> PrepareOutputFolder(
    const std::filesystem::path& dir, const std::string& what,
    const std::optional<std::string>& only_name = std::nullopt);

// A set of outputs that replace the previous set together: they are written into a hidden
// folder inside `out_dir` (dir()), and Commit() moves them into `out_dir`, each replacing its
// previous version. Destroyed before Commit() (a failed or cancelled run), the folder and all
// in it are removed and `out_dir` keeps the previous outputs.
class StagedOutputs {
 public:
  explicit StagedOutputs(const std::filesystem::path& out_dir);
  ~StagedOutputs();
  StagedOutputs(const StagedOutputs&) = delete;
  StagedOutputs& operator=(const StagedOutputs&) = delete;

  const std::filesystem::path& dir() const { return stage_; }
  // `message` (of an error writing into dir()) naming the files where they are going: dir()
  // replaced by out_dir.
  std::string Named(const std::string& message) const;
  // Replaces the previous outputs of out_dir by the files `names` of dir(), as nearly all at once
  // as renames allow: a list of the names is written into dir() first, then every previous
  // output (`names` and `superseded`, files of a previous set that this one does not replace
  // but that describe it, such as a previous run's eval.json) is moved aside into dir(), then
  // the new files are moved in. When a move fails (a folder where a file goes), the ones done
  // are undone and std::invalid_argument names the file: out_dir holds the previous set again.
  // A process killed in the middle leaves dir() with its list, and the next
  // RemoveAbandonedOutputs of out_dir undoes it the same way. Names are plain names of files
  // or of folders (silhouettes' camera folders): a folder replaces the previous folder of that
  // name as a whole, so no previous file inside it is left among the new ones.
  void Commit(const std::vector<std::string>& names,
              const std::vector<std::string>& superseded = {});

 private:
  std::filesystem::path out_dir_, stage_;
  bool keep_ = false;  // a failed undo: left for RemoveAbandonedOutputs
};

}  // namespace meshcap

#include "util/output_files.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <iomanip>
#include <sstream>
#include <system_error>

#include "util/error.h"

namespace meshcap {

namespace fs = std::filesystem;

namespace {

// Unique within the process (several outputs, several threads) and across processes (the pid).
std::string UniqueSuffix() {
  static std::atomic<unsigned> counter{0};
  return Concat(getpid(), ".", counter++);
}

// Why a write failed, when errno tells: a stream keeps no error code, and errno may have been
// set since by anything else, so only the errors a write or rename gives are named.
std::string ErrnoText(int error) {
  switch (error) {
    case ENOSPC: case EDQUOT: case EFBIG: case EIO: case EROFS: case EACCES: case EPERM:
    case ENOENT: case ENOTDIR: case EISDIR: case EXDEV:
      return Concat(" (", std::strerror(error), ")");
    default:
      return "";
  }
}

// In a stage folder: the list of a commit under way ("+name" replaced, "-name" superseded) and
// the folder the previous outputs are moved aside into.
constexpr char kCommitList[] = ".meshcap_commit";
constexpr char kPrevious[] = ".meshcap_previous";
constexpr char kStagePrefix[] = ".meshcap_partial.";
constexpr char kProbePrefix[] = ".meshcap_probe.";

bool Exists(const fs::path& path) {
  std::error_code ignored;
  return fs::exists(fs::symlink_status(path, ignored));
}

// Undoes the commit that `stage`'s list records, wherever it stopped: each new file moved in goes
// back into the stage, each previous one moved aside back into `out_dir`. Running it again
// changes nothing. Returns "" when done, else the first file that could not be put back.
std::string UndoCommit(const fs::path& stage, const fs::path& out_dir) {
  std::ifstream list(stage / kCommitList);
  const fs::path previous = stage / kPrevious;
  std::string line, failed;
  auto move = [&](const fs::path& from, const fs::path& to) {
    std::error_code error;
    fs::rename(from, to, error);
    if (error && failed.empty()) failed = Concat(to.string(), " (", error.message(), ")");
    return !error;
  };
  while (std::getline(list, line)) {
    if (line.size() < 2 || (line[0] != '+' && line[0] != '-')) continue;
    const std::string name = line.substr(1);
    // A new file is missing from the stage only once it was moved into out_dir.
    if (line[0] == '+' && !Exists(stage / name) && Exists(out_dir / name) &&
        !move(out_dir / name, stage / name))
      continue;
    if (Exists(previous / name)) move(previous / name, out_dir / name);
  }
  return failed;
}

bool AllDigits(std::string_view text) {
  return !text.empty() && text.size() < 10 &&
         text.find_first_not_of("0123456789") == std::string_view::npos;
}

// The pid in the name of a file or folder UniqueSuffix() named, 0 for any other name; `output`
// is set to the name of the file a temporary was for ("" for a stage or a probe).
pid_t OwnerPid(const std::string& name, bool* stage, std::string_view* output) {
  std::string_view rest = name;
  *output = {};
  *stage = rest.rfind(kStagePrefix, 0) == 0;
  if (*stage) {
    rest.remove_prefix(sizeof(kStagePrefix) - 1);
  } else if (rest.rfind(kProbePrefix, 0) == 0) {
    rest.remove_prefix(sizeof(kProbePrefix) - 1);
  } else {
    // .<name>.<pid>.<n>.tmp
    constexpr std::string_view tmp = ".tmp";
    if (rest.size() < 7 || rest[0] != '.' || rest.substr(rest.size() - tmp.size()) != tmp)
      return 0;
    rest = rest.substr(1, rest.size() - 1 - tmp.size());
    const size_t n = rest.rfind('.');
    if (n == std::string_view::npos || n == 0) return 0;
    const size_t pid = rest.rfind('.', n - 1);
    if (pid == std::string_view::npos || pid == 0) return 0;  // the name must not be empty
    *output = rest.substr(0, pid);
    rest.remove_prefix(pid + 1);
  }
  const size_t dot = rest.find('.');
  if (dot == std::string_view::npos || !AllDigits(rest.substr(0, dot)) ||
      !AllDigits(rest.substr(dot + 1)))
    return 0;
  return static_cast<pid_t>(std::stol(std::string(rest.substr(0, dot))));
}

bool Running(pid_t pid) { return pid == getpid() || kill(pid, 0) == 0 || errno != ESRCH; }

std::string SizeText(const fs::path& path) {
  std::error_code error;
  uintmax_t bytes = 0;
  if (fs::is_directory(fs::symlink_status(path, error))) {
    for (auto it = fs::recursive_directory_iterator(path, error);
         !error && it != fs::recursive_directory_iterator(); it.increment(error))
      if (it->is_regular_file(error)) bytes += it->file_size(error);
  } else {
    bytes = fs::file_size(path, error);
  }
  std::ostringstream text;
  text << std::fixed << std::setprecision(1);
  if (bytes >= 1024 * 1024) text << bytes / (1024.0 * 1024.0) << " MiB";
  else text << bytes / 1024.0 << " KiB";
  return text.str();
}

}  // namespace

std::vector<std::string> RemoveAbandonedOutputs(const fs::path& dir,
                                                const std::optional<std::string>& only_name) {
  std::vector<std::string> notes;
  std::error_code error;
  if (dir.empty() || !fs::is_directory(dir, error)) return notes;
  std::vector<std::pair<fs::path, pid_t>> found;
  bool stage = false;
  std::string_view output;
  for (auto it = fs::directory_iterator(dir, error); !error && it != fs::directory_iterator();
       it.increment(error)) {
    const std::string name = it->path().filename().string();
    const pid_t pid = OwnerPid(name, &stage, &output);
    // Beside one output file only its own temporaries and meshcap's probes: the folder may be
    // anyone's, and another program's `.x.<n>.<n>.tmp` is not ours.
    if (only_name && (stage || (!output.empty() && output != *only_name))) continue;
    if (pid > 0 && !Running(pid)) found.emplace_back(it->path(), pid);
  }
  for (const auto& [path, pid] : found) {
    const std::string left = Concat(", left by meshcap process ", pid, ", which no longer runs");
    OwnerPid(path.filename().string(), &stage, &output);
    if (stage && Exists(path / kCommitList)) {
      // Killed while replacing the outputs: the previous ones go back first.
      const std::string failed = UndoCommit(path, dir);
      if (!failed.empty()) {
        notes.push_back(Concat("cannot put back the previous outputs in ", path.string(), left,
                               " while it replaced them: ", failed, "; left as it is"));
        continue;
      }
      notes.push_back(Concat("put back the previous outputs that process ", pid,
                             " was replacing when it was stopped"));
    }
    const std::string size = SizeText(path);
    fs::remove_all(path, error);
    if (error)
      notes.push_back(Concat("cannot remove ", path.string(), left, ": ", error.message()));
    else
      notes.push_back(Concat("removed ", path.string(), " (", size, ")", left));
  }
  return notes;
}

// Where writing `path` lands: through a symbolic link (kept a link, as an editor keeps it) to the
// file it names, followed however many links deep.
fs::path WriteTarget(const fs::path& path) {
  fs::path target = path;
  std::error_code error;
  for (int depth = 0; depth < 40 && fs::is_symlink(fs::symlink_status(target, error)); ++depth) {
    const fs::path link = fs::read_symlink(target, error);
    if (error) break;
    target = link.is_absolute() ? link : target.parent_path() / link;
  }
  // As open() would refuse it; replacing a link of the loop would silently break it.
  if (fs::is_symlink(fs::symlink_status(target, error)))
    ThrowInvalid(path.string(), ": cannot write (too many levels of symbolic links)");
  return target;
}

AtomicFile::AtomicFile(fs::path path, bool binary) : path_(WriteTarget(path)) {
  // The user knows the path they gave; the target says where the bytes go.
  shown_ = path_ == path ? path.string() : Concat(path.string(), " (a link to ", path_.string(), ")");
  // Hidden, beside the file: the rename stays inside one file system.
  temp_ = path_.parent_path() / Concat(".", path_.filename().string(), ".", UniqueSuffix(), ".tmp");
  errno = 0;
  out_.open(temp_, binary ? std::ios::binary | std::ios::out : std::ios::out);
  if (!out_) ThrowInvalid(shown_, ": cannot write", ErrnoText(errno));
  open_ = true;
}

AtomicFile::~AtomicFile() { Discard(); }

void AtomicFile::Discard() {
  if (!open_) return;
  open_ = false;
  out_.close();
  std::error_code ignored;
  fs::remove(temp_, ignored);
}

void AtomicFile::Fail(const std::string& what) {
  const int error = errno;
  Discard();
  ThrowInvalid(shown_, ": ", what, ErrnoText(error));
}

void AtomicFile::Commit() {
  if (!open_) ThrowInvalid(shown_, ": already written or discarded");
  out_.flush();
  if (!out_.good()) Fail("writing failed");
  out_.close();
  if (out_.fail()) Fail("writing failed");
  std::error_code error;
  // A replaced file keeps its permissions (a shared calibration, a read-only-for-others mesh).
  const fs::file_status previous = fs::status(path_, error);
  if (!error && fs::is_regular_file(previous))
    fs::permissions(temp_, previous.permissions(), error);
  fs::rename(temp_, path_, error);
  if (error) {
    errno = error.value();
    Fail("cannot replace it");
  }
  open_ = false;
}

void WriteFileAtomically(const fs::path& path, std::string_view bytes) {
  AtomicFile file(path);
  file.stream().write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  file.Commit();
}

std::vector<std::string> PrepareOutputFolder(const fs::path& dir, const std::string& what,
                                             const std::optional<std::string>& only_name) {
  if (dir.empty()) ThrowInvalid(what, " is an empty path: give a folder");
  std::error_code error;
  const fs::file_status status = fs::status(dir, error);
  if (fs::exists(status) && !fs::is_directory(status))
    ThrowInvalid(what, " '", dir.string(), "' exists and is not a folder");
  if (!fs::exists(status)) {
    fs::create_directories(dir, error);
    if (error || !fs::is_directory(dir))
      ThrowInvalid(what, " '", dir.string(), "' cannot be created (",
                   error ? error.message() : "a part of the path is not a folder", ")");
  }
  std::vector<std::string> notes = RemoveAbandonedOutputs(dir, only_name);
  // A probe of a few bytes, flushed and checked as every output is.
  const fs::path probe = dir / Concat(".meshcap_probe.", UniqueSuffix());
  errno = 0;
  std::ofstream out(probe, std::ios::binary);
  bool written = static_cast<bool>(out);
  if (written) {
    out << "meshcap write probe\n";
    out.flush();
    written = out.good();
    out.close();
    written = written && !out.fail();
  }
  const int why = errno;
  fs::remove(probe, error);
  if (!written) ThrowInvalid(what, " '", dir.string(), "' cannot be written", ErrnoText(why));
  if (error)
    ThrowInvalid(what, " '", dir.string(), "': cannot remove a file from it (", error.message(),
                 ")");
  return notes;
}

StagedOutputs::StagedOutputs(const fs::path& out_dir) : out_dir_(out_dir) {
  stage_ = out_dir_ / Concat(".meshcap_partial.", UniqueSuffix());
  std::error_code error;
  fs::create_directory(stage_, error);
  if (error)
    ThrowInvalid(out_dir_.string(), ": cannot create the folder for the new outputs (",
                 error.message(), ")");
}

StagedOutputs::~StagedOutputs() {
  std::error_code ignored;
  if (!stage_.empty() && !keep_) fs::remove_all(stage_, ignored);
}

std::string StagedOutputs::Named(const std::string& message) const {
  if (stage_.empty()) return message;
  const std::string from = stage_.string(), to = out_dir_.string();
  std::string named = message;
  for (size_t at = named.find(from); at != std::string::npos; at = named.find(from, at + to.size()))
    named.replace(at, from.size(), to);
  return named;
}

void StagedOutputs::Commit(const std::vector<std::string>& names,
                           const std::vector<std::string>& superseded) {
  if (stage_.empty()) ThrowInvalid(out_dir_.string(), ": these outputs were already committed");
  std::vector<std::string> previous = names;  // every file of out_dir the new set replaces
  std::string list;
  for (const std::string& name : names) list += "+" + name + "\n";
  for (const std::string& name : superseded)
    if (std::find(names.begin(), names.end(), name) == names.end()) {
      previous.push_back(name);
      list += "-" + name + "\n";
    }
  for (const std::string& name : previous)
    if (name.empty() || name == "." || name == ".." || name.find('/') != std::string::npos ||
        name.find('\n') != std::string::npos || name.rfind(".meshcap_", 0) == 0)
      ThrowInvalid(out_dir_.string(), ": '", name, "' is not the name of an output file");
  // What can be checked is checked before out_dir is touched.
  for (const std::string& name : names)
    if (!Exists(stage_ / name))
      ThrowInvalid((out_dir_ / name).string(), ": the new file was not written");

  // From here a process killed midway leaves the list, which RemoveAbandonedOutputs undoes.
  WriteFileAtomically(stage_ / kCommitList, list);
  const fs::path aside = stage_ / kPrevious;
  std::error_code error;
  auto fail = [&](const fs::path& file, const std::string& what) {
    const std::string message = Concat(file.string(), ": ", what, " (", error.message(), ")");
    const std::string failed = UndoCommit(stage_, out_dir_);
    std::error_code ignored;
    if (failed.empty()) {
      fs::remove(stage_ / kCommitList, ignored);
      ThrowInvalid(message, "; the previous outputs are kept");
    }
    keep_ = true;  // the next RemoveAbandonedOutputs of out_dir tries again
    ThrowInvalid(message, "; putting the previous outputs back failed too at ", failed,
                 ": they are in ", aside.string());
  };
  fs::create_directory(aside, error);
  if (error) fail(aside, "cannot create the folder for the previous outputs");
  for (const std::string& name : previous) {
    const fs::file_status status = fs::symlink_status(out_dir_ / name, error);
    // Only a previous output of the new one's kind (a superseded one: a file) goes aside: a
    // folder where a file goes is not ours, nor a file where a folder goes; replacing either
    // fails below.
    std::error_code absent;
    const bool folder = fs::is_directory(fs::symlink_status(stage_ / name, absent));
    if (!fs::exists(status) || fs::is_directory(status) != folder) continue;
    fs::rename(out_dir_ / name, aside / name, error);
    if (error) fail(out_dir_ / name, "cannot move the previous file aside");
  }
  for (const std::string& name : names) {
    fs::rename(stage_ / name, out_dir_ / name, error);
    if (error) fail(out_dir_ / name, "cannot move the new file into place");
  }
  // All in place: without its list the stage is only what to delete (the previous outputs).
  fs::remove(stage_ / kCommitList, error);
  std::error_code ignored;
  fs::remove_all(stage_, ignored);
  stage_.clear();
}

}  // namespace meshcap

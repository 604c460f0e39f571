#include "util/output_files.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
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

}  // namespace

AtomicFile::AtomicFile(fs::path path, bool binary) : path_(std::move(path)) {
  // Hidden, beside the file: the rename stays inside one file system.
  temp_ = path_.parent_path() / Concat(".", path_.filename().string(), ".", UniqueSuffix(), ".tmp");
  errno = 0;
  out_.open(temp_, binary ? std::ios::binary | std::ios::out : std::ios::out);
  if (!out_) ThrowInvalid(path_.string(), ": cannot write", ErrnoText(errno));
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
  ThrowInvalid(path_.string(), ": ", what, ErrnoText(error));
}

void AtomicFile::Commit() {
  if (!open_) ThrowInvalid(path_.string(), ": already written or discarded");
  out_.flush();
  if (!out_.good()) Fail("writing failed");
  out_.close();
  if (out_.fail()) Fail("writing failed");
  std::error_code error;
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

void PrepareOutputFolder(const fs::path& dir, const std::string& what) {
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
  if (!stage_.empty()) fs::remove_all(stage_, ignored);
}

std::string StagedOutputs::Named(const std::string& message) const {
  if (stage_.empty()) return message;
  const std::string from = stage_.string(), to = out_dir_.string();
  std::string named = message;
  for (size_t at = named.find(from); at != std::string::npos; at = named.find(from, at + to.size()))
    named.replace(at, from.size(), to);
  return named;
}

void StagedOutputs::Commit(const std::vector<std::string>& names) {
  for (const std::string& name : names) {
    std::error_code error;
    fs::rename(stage_ / name, out_dir_ / name, error);
    if (error)
      ThrowInvalid((out_dir_ / name).string(), ": cannot move the new file into place (",
                   error.message(), ")");
  }
  std::error_code ignored;
  fs::remove_all(stage_, ignored);
  stage_.clear();
}

}  // namespace meshcap

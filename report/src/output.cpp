// Output folders with staged writes: see report/include/fjtune/report/output.hpp.
#include "fjtune/report/output.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <system_error>

#include "fjtune/error.hpp"

namespace fs = std::filesystem;

namespace fjtune::report {

namespace {

// Staging folders of an earlier fjtune version lived inside DIR; they do not make it non-empty.
bool is_staging(const fs::path& p) { return p.filename().string().rfind(".partial-", 0) == 0; }

bool no_space(int error) { return error == ENOSPC || error == EDQUOT || error == EIO || error == EFBIG; }

// The pid a ".NAME.partial-<pid>" or ".NAME.old-<pid>" entry belongs to, or 0.
long owner_pid(const std::string& entry, const std::string& prefix) {
  if (entry.rfind(prefix, 0) != 0) return 0;
  const std::string digits = entry.substr(prefix.size());
  if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos || digits.size() > 9) return 0;
  return std::stol(digits);
}

bool process_alive(long pid) { return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM; }

// The folder as the user named it (messages and "wrote" lines show it so), "run/" as "run"; a
// symbolic link to a folder is replaced by the folder it points to, not by a folder.
fs::path normalised(const fs::path& dir) {
  fs::path p = dir.lexically_normal();
  if (p.filename().empty() && p.has_parent_path()) p = p.parent_path();
  std::error_code ec;
  if (fs::is_symlink(p, ec)) p = fs::canonical(p, ec);
  return p;
}

fs::path parent_of(const fs::path& dir) { return dir.has_parent_path() ? dir.parent_path() : fs::path("."); }

}  // namespace

void write_file_atomically(const fs::path& path, const std::string& content) {
  write_file_atomically(path, [&](std::ostream& out) { out << content; });
}

void write_file_atomically(const fs::path& path, const std::function<void(std::ostream&)>& produce) {
  const fs::path tmp = path.string() + fmt::format(".tmp-{}", ::getpid());
  errno = 0;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      const int error = errno;
      if (no_space(error)) throw IoError(fmt::format("{}: cannot write the file: {}", path.string(), std::strerror(error)));
      throw InputError(fmt::format("{}: cannot create the file (no permission?)", path.string()));
    }
    produce(out);
    out.flush();
    out.close();
    if (!out) {
      const int error = errno;
      std::error_code ec;
      fs::remove(tmp, ec);
      throw IoError(fmt::format("{}: cannot write the file: {}", path.string(),
                                error ? std::strerror(error) : "write error (disk full?)"));
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw IoError(fmt::format("{}: cannot rename into place: {}", path.string(), ec.message()));
}

OutputFolder::OutputFolder(fs::path dir, bool force, const std::string& replaceable_marker)
    : dir_(normalised(dir)) {
  std::error_code ec;
  const fs::path cwd = fs::current_path(ec), absolute = fs::absolute(dir_, ec).lexically_normal();
  if (dir_.empty() || dir_ == "." || dir_ == ".." ||
      (!ec && std::mismatch(absolute.begin(), absolute.end(), cwd.begin(), cwd.end()).first == absolute.end()))
    throw InputError(fmt::format("{}: the output folder is the current folder or holds it; choose a sub-folder with --out",
                                 dir.string()));
  const fs::path parent = parent_of(dir_);
  fs::create_directories(parent, ec);
  if (ec || !fs::is_directory(parent))
    throw InputError(fmt::format("{}: cannot create the output folder: {}", dir.string(),
                                 ec ? ec.message() : "its parent is not a folder"));
  lock_path_ = parent / fmt::format(".{}.lock", dir_.filename().string());
  lock();
  try {
    if (fs::exists(dir_, ec)) {
      if (!fs::is_directory(dir_, ec))
        throw InputError(fmt::format("{}: exists and is not a folder", dir.string()));
      bool empty = true;
      for (const auto& entry : fs::directory_iterator(dir_, ec))
        if (!is_staging(entry.path())) empty = false;
      const bool replaceable = !replaceable_marker.empty() && fs::exists(dir_ / replaceable_marker, ec);
      if (!empty && !force && !replaceable)
        throw InputError(fmt::format("{}: the output folder exists and is not empty; choose another "
                                     "with --out or replace it with --force", dir.string()));
    }
    remove_stale_staging();
    staging_ = parent / fmt::format(".{}.partial-{}", dir_.filename().string(), ::getpid());
    fs::remove_all(staging_, ec);
    fs::create_directory(staging_, ec);
    if (ec && no_space(ec.value()))
      throw IoError(fmt::format("{}: cannot create the staging folder: {}", dir.string(), ec.message()));
    if (ec || ::access(staging_.c_str(), W_OK) != 0)
      throw InputError(fmt::format("{}: the output folder is not writable", dir.string()));
  } catch (...) {
    abandon();
    throw;
  }
}

// flock on PARENT/.NAME.lock, the holder's PID in it. The lock file is removed by its holder;
// a run that finds the file replaced under it (the holder removed it meanwhile) tries again.
void OutputFolder::lock() {
  for (int attempt = 0; attempt < 20; ++attempt) {
    const int fd = ::open(lock_path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      if (no_space(errno)) throw IoError(fmt::format("{}: cannot create the lock: {}", lock_path_.string(), std::strerror(errno)));
      throw InputError(fmt::format("{}: the output folder is not writable", dir_.string()));
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      char buffer[32] = {};
      const ssize_t n = ::pread(fd, buffer, sizeof buffer - 1, 0);
      ::close(fd);
      const std::string pid = n > 0 ? std::string(buffer, static_cast<std::size_t>(n)) : std::string("?");
      throw InputError(fmt::format("{}: another fjtune run (PID {}) is writing into this output folder; wait for it "
                                   "to end or choose another --out", dir_.string(), pid));
    }
    struct stat held {}, now {};
    if (::fstat(fd, &held) == 0 && ::stat(lock_path_.c_str(), &now) == 0 && held.st_ino == now.st_ino &&
        held.st_dev == now.st_dev) {
      const std::string pid = std::to_string(::getpid());
      if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
        // The PID is only for the message of a second run; the lock holds without it.
      }
      lock_fd_ = fd;
      return;
    }
    ::close(fd);  // removed or replaced by its previous holder: lock the new one
  }
  throw InputError(fmt::format("{}: cannot lock the output folder", dir_.string()));
}

void OutputFolder::remove_stale_staging() const {
  std::error_code ec;
  const std::string name = dir_.filename().string();
  for (const auto& entry : fs::directory_iterator(parent_of(dir_), ec)) {
    const std::string e = entry.path().filename().string();
    long pid = owner_pid(e, "." + name + ".partial-");
    if (!pid) pid = owner_pid(e, "." + name + ".old-");
    if (pid && pid != ::getpid() && !process_alive(pid)) fs::remove_all(entry.path(), ec);
  }
}

OutputFolder::~OutputFolder() { abandon(); }

void OutputFolder::abandon() noexcept {
  std::error_code ec;
  if (!staging_.empty()) fs::remove_all(staging_, ec);
  if (lock_fd_ >= 0) {
    ::unlink(lock_path_.c_str());  // while holding it: a waiting run then locks a new file
    ::close(lock_fd_);
    lock_fd_ = -1;
  }
}

fs::path OutputFolder::staged(const std::string& name) const {
  const fs::path p = staging_ / name;
  std::error_code ec;
  fs::create_directories(p.parent_path(), ec);
  if (ec) throw IoError(fmt::format("{}: cannot create the folder: {}", p.parent_path().string(), ec.message()));
  return p;
}

void OutputFolder::write(const std::string& name, const std::string& content) const {
  write_file_atomically(staged(name), content);
}

void OutputFolder::write(const std::string& name, const std::function<void(std::ostream&)>& produce) const {
  write_file_atomically(staged(name), produce);
}

void OutputFolder::commit() {
  std::error_code ec;
  if (!fs::exists(dir_, ec)) {
    if (::rename(staging_.c_str(), dir_.c_str()) != 0)
      throw IoError(fmt::format("{}: cannot move the result into place: {}", dir_.string(), std::strerror(errno)));
  } else if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, dir_.c_str(), RENAME_EXCHANGE) != 0) {
    if (errno != EINVAL && errno != ENOSYS)
      throw IoError(fmt::format("{}: cannot move the result into place: {}", dir_.string(), std::strerror(errno)));
    // A file system without exchange: two renames, the earlier folder kept until the second.
    const fs::path old = parent_of(dir_) / fmt::format(".{}.old-{}", dir_.filename().string(), ::getpid());
    fs::remove_all(old, ec);
    if (::rename(dir_.c_str(), old.c_str()) != 0)
      throw IoError(fmt::format("{}: cannot move the earlier result aside: {}", dir_.string(), std::strerror(errno)));
    if (::rename(staging_.c_str(), dir_.c_str()) != 0) {
      const int error = errno;
      ::rename(old.c_str(), dir_.c_str());
      throw IoError(fmt::format("{}: cannot move the result into place: {}", dir_.string(), std::strerror(error)));
    }
    fs::rename(old, staging_, ec);
  }
  committed_ = true;
  abandon();  // staging now holds the earlier folder, if any: removed
}

}  // namespace fjtune::report

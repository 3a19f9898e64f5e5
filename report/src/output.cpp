// Output folders with staged writes: see report/include/fjtune/report/output.hpp.
#include "fjtune/report/output.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>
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

const char* const kManifestHeader = "# fjtune output folder: the files and folders its run wrote, one a line. "
                                    "fjtune --force replaces this folder only while it holds nothing else.";

// The manifest's entries, or nullopt when `dir` has none (or it is not fjtune's).
std::optional<std::set<std::string>> read_manifest(const fs::path& dir) {
  std::ifstream in(dir / kManifestName);
  if (!in) return std::nullopt;
  std::string line;
  if (!std::getline(in, line) || line != kManifestHeader) return std::nullopt;
  std::set<std::string> entries;
  while (std::getline(in, line))
    if (!line.empty()) entries.insert(line);
  return entries;
}

// A folder an earlier fjtune version wrote (before manifests): its config.toml has fjtune's header.
bool legacy_fjtune_folder(const fs::path& dir) {
  std::ifstream in(dir / "config.toml");
  std::string line;
  return in && std::getline(in, line) && line.rfind("# Resolved configuration written by fjtune", 0) == 0;
}

bool legacy_fjtune_kind(const fs::path& p) {
  static const std::set<std::string> kinds{".svg", ".csv", ".json", ".md", ".html", ".toml", ".gp", ".log"};
  return kinds.count(p.extension().string()) > 0;
}

// Every file and folder under `root`, relative, folders with a trailing '/', sorted.
std::vector<std::string> listing(const fs::path& root) {
  std::vector<std::string> out;
  for (auto it = fs::recursive_directory_iterator(root); it != fs::recursive_directory_iterator(); ++it) {
    const std::string rel = it->path().lexically_relative(root).generic_string();
    const bool folder = it->is_directory() && !it->is_symlink();
    out.push_back(folder ? rel + "/" : rel);
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string listed(const std::vector<std::string>& entries) {
  std::string s;
  const std::size_t shown = std::min<std::size_t>(entries.size(), 10);
  for (std::size_t i = 0; i < shown; ++i) s += (i ? ", " : "") + entries[i];
  if (entries.size() > shown) s += fmt::format(" and {} more", entries.size() - shown);
  return s;
}

}  // namespace

std::vector<std::string> foreign_entries(const fs::path& dir) {
  std::vector<std::string> foreign;
  const std::optional<std::set<std::string>> manifest = read_manifest(dir);
  const bool legacy = !manifest && legacy_fjtune_folder(dir);
  std::error_code ec;
  auto it = fs::recursive_directory_iterator(dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot read the output folder: {}", dir.string(), ec.message()));
  for (; it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (ec) throw InputError(fmt::format("{}: cannot read the output folder: {}", dir.string(), ec.message()));
    const fs::path& p = it->path();
    const std::string rel = p.lexically_relative(dir).generic_string();
    const bool folder = it->is_directory(ec) && !it->is_symlink(ec);
    const std::string name = folder ? rel + "/" : rel;
    bool ours = false;
    if (it.depth() == 0 && (is_staging(p) || rel == kManifestName)) ours = true;  // an old version's staging; the manifest
    else if (manifest) ours = manifest->count(name) > 0;
    else if (legacy) ours = p.filename().string().front() != '.' && (folder || (it->is_regular_file(ec) && legacy_fjtune_kind(p)));
    if (!ours) {
      foreign.push_back(name);
      if (folder) it.disable_recursion_pending();  // the folder is named, not its contents
    }
  }
  std::sort(foreign.begin(), foreign.end());
  return foreign;
}

bool is_mount_point(const fs::path& dir) {
  struct stat self {}, up {};
  if (::stat(dir.c_str(), &self) != 0 || !S_ISDIR(self.st_mode)) return false;
  if (::stat((dir / "..").c_str(), &up) != 0) return false;
  if (self.st_dev != up.st_dev) return true;
#ifdef STATX_ATTR_MOUNT_ROOT
  struct statx x {};
  if (::statx(AT_FDCWD, dir.c_str(), AT_SYMLINK_NOFOLLOW, STATX_BASIC_STATS, &x) == 0 &&
      (x.stx_attributes_mask & STATX_ATTR_MOUNT_ROOT))
    return (x.stx_attributes & STATX_ATTR_MOUNT_ROOT) != 0;  // a bind mount of the same file system
#endif
  return false;
}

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
  // A run is committed by renaming its staged folder onto DIR: a mount point cannot be renamed
  // (EBUSY), so it is refused before any work, whatever its parent allows.
  if (fs::is_directory(dir_, ec) && is_mount_point(dir_))
    throw InputError(fmt::format("{}: the output folder is a mount point (a file system or a bind mount is mounted "
                                 "there); fjtune puts a result in place by renaming a folder onto it, which a mount "
                                 "point cannot take: choose a folder inside it, e.g. --out {}",
                                 dir.string(), (dir_ / "run").string()));
  lock_path_ = parent / fmt::format(".{}.lock", dir_.filename().string());
  lock();
  try {
    if (fs::exists(dir_, ec)) {
      if (!fs::is_directory(dir_, ec))
        throw InputError(fmt::format("{}: exists and is not a folder", dir.string()));
      bool empty = true;
      for (const auto& entry : fs::directory_iterator(dir_, ec))
        if (!is_staging(entry.path())) empty = false;
      if (!empty) {
        const std::vector<std::string> foreign = foreign_entries(dir_);
        const bool fjtunes = read_manifest(dir_) || legacy_fjtune_folder(dir_);
        if (!foreign.empty() && !fjtunes)
          throw InputError(fmt::format("{}: the output folder exists and holds files fjtune did not write ({}); fjtune "
                                       "never replaces them, --force included: choose another folder with --out",
                                       dir.string(), listed(foreign)));
        if (!foreign.empty())
          throw InputError(fmt::format("{}: the output folder of an earlier fjtune run also holds files fjtune did not "
                                       "write ({}); fjtune never removes them, --force included: move them out or "
                                       "choose another folder with --out",
                                       dir.string(), listed(foreign)));
        const bool replaceable = !replaceable_marker.empty() && fs::exists(dir_ / replaceable_marker, ec);
        if (!force && !replaceable)
          throw InputError(fmt::format("{}: the output folder exists and is not empty; choose another "
                                       "with --out or replace it with --force", dir.string()));
        replaces_earlier_ = true;
      }
    }
    remove_stale_staging();
    staging_ = parent / fmt::format(".{}.partial-{}", dir_.filename().string(), ::getpid());
    fs::remove_all(staging_, ec);
    fs::create_directory(staging_, ec);
    if (ec && no_space(ec.value()))
      throw IoError(fmt::format("{}: cannot create the staging folder: {}", dir.string(), ec.message()));
    if (ec || ::access(staging_.c_str(), W_OK) != 0)
      throw InputError(fmt::format("{}: cannot create the staging folder {} beside it: {}", dir.string(), staging_.string(),
                                   ec ? ec.message() : std::string(std::strerror(errno))));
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
      const int error = errno;
      if (no_space(error)) throw IoError(fmt::format("{}: cannot create the lock: {}", lock_path_.string(), std::strerror(error)));
      throw InputError(fmt::format("{}: the output folder is not writable: its lock {} cannot be created in the folder "
                                   "around it: {}", dir_.string(), lock_path_.string(), std::strerror(error)));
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
  {
    std::string manifest = std::string(kManifestHeader) + "\n";
    for (const std::string& entry : listing(staging_)) manifest += entry + "\n";
    manifest += std::string(kManifestName) + "\n";
    write_file_atomically(staging_ / kManifestName, manifest);
  }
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
  // staging now holds the earlier folder, if any: removed, unless something fjtune did not write
  // was put into it while this run computed.
  if (fs::is_directory(staging_, ec)) {
    std::vector<std::string> foreign;
    try {
      foreign = foreign_entries(staging_);
    } catch (const InputError&) {
      foreign = {"(unreadable)"};
    }
    if (!foreign.empty()) {
      const fs::path kept = parent_of(dir_) / fmt::format("{}.earlier-{}", dir_.filename().string(), ::getpid());
      if (::rename(staging_.c_str(), kept.c_str()) == 0) {
        std::fprintf(stderr, "fjtune: warning: %s held files fjtune did not write (%s), put there during the run: "
                     "the earlier folder is kept whole as %s\n", dir_.c_str(), listed(foreign).c_str(), kept.c_str());
        staging_.clear();
      }
    }
  }
  abandon();
}

bool OutputFolder::commit_interrupted() {
  if (replaces_earlier_) {
    abandon();
    return false;
  }
  commit();
  return true;
}

}  // namespace fjtune::report

#pragma once
// Output folders that never hold a half-written file, never mix two runs and never replace an
// earlier result by accident. The files of a run are written into a staging folder beside DIR
// (PARENT/.NAME.partial-<pid>), and commit() puts the whole folder in place in one rename
// (exchanged with an earlier DIR, whose files are then removed): a reader sees the old folder or
// the new one, never a mix, and a run that stops before commit() leaves DIR as it was.
// While an OutputFolder lives it holds a lock (PARENT/.NAME.lock, flock, holding its PID): a
// second run into the same folder is refused, naming the first's PID. Staging folders of runs
// that were killed are removed by the next run into the same folder.
// commit() records every file and folder of the run in DIR/.fjtune-files (the manifest): what an
// earlier fjtune run wrote is what --force, or a study re-run, may replace; nothing else is ever
// removed (foreign_entries()).
#include <filesystem>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

namespace fjtune::report {

// The name of the manifest commit() writes into every output folder.
inline constexpr const char* kManifestName = ".fjtune-files";

// The entries of the existing folder `dir` that fjtune did not write, as paths relative to it
// (a folder with a trailing '/'), sorted: the one rule of what fjtune may replace. With a
// manifest, every entry it does not list (a user's file added later, a sub-folder); without one,
// in a folder of an earlier fjtune version (its config.toml begins with fjtune's header), every
// hidden entry and every file that is not one of fjtune's kinds (.svg .csv .json .md .html .toml
// .gp .log); in any other folder, every entry.
std::vector<std::string> foreign_entries(const std::filesystem::path& dir);

// True when `dir` is the root of a mounted file system (a tmpfs, a container volume, a bind
// mount): it cannot be renamed, so an output folder there could never be committed.
bool is_mount_point(const std::filesystem::path& dir);

class OutputFolder {
 public:
  // Refuses (InputError) a DIR that exists and is not empty unless `force`, or unless it holds
  // `replaceable_marker` (a file an earlier run of the same command wrote); a DIR holding any
  // entry fjtune did not write (foreign_entries), --force or not, listing them; a DIR that is a
  // mount point; and a DIR another run holds. Creates the staging folder now, so that an
  // unwritable place is reported before any work.
  OutputFolder(std::filesystem::path dir, bool force, const std::string& replaceable_marker = "");
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  const std::filesystem::path& dir() const { return dir_; }
  const std::filesystem::path& staging() const { return staging_; }
  // Where to write `name` (a relative path, sub-folders allowed) before commit().
  std::filesystem::path staged(const std::string& name) const;
  // Writes `name` into staging; IoError when the system fails the write (disk full).
  void write(const std::string& name, const std::string& content) const;
  // The same with the content streamed by `produce` (a large CSV is never held whole).
  void write(const std::string& name, const std::function<void(std::ostream&)>& produce) const;
  // Writes the manifest, then puts the staged folder in place of DIR at once (an earlier DIR's
  // files are removed; if entries fjtune did not write appeared in it during the run, the earlier
  // folder is kept whole beside it, as PARENT/NAME.earlier-<pid>, and a warning says so).
  // IoError when the system refuses the rename.
  void commit();
  // Whether DIR held an earlier folder when this run started.
  bool replaces_earlier() const { return replaces_earlier_; }
  // The commit of an interrupted run: an interrupted run never replaces an earlier folder. Commits
  // (true) when DIR held none; otherwise abandons the staged files and leaves DIR exactly as it
  // was (false).
  bool commit_interrupted();
  // Removes the staging folder and releases the lock now (before a prompt exit).
  void abandon() noexcept;

 private:
  void lock();
  void remove_stale_staging() const;

  std::filesystem::path dir_;
  std::filesystem::path staging_;
  std::filesystem::path lock_path_;
  int lock_fd_ = -1;
  bool committed_ = false;
  bool replaces_earlier_ = false;
};

// Writes `content` to `path` through a temporary name and a rename; IoError on a failed write.
void write_file_atomically(const std::filesystem::path& path, const std::string& content);
void write_file_atomically(const std::filesystem::path& path, const std::function<void(std::ostream&)>& produce);

}  // namespace fjtune::report

#pragma once
// Output folders that never hold a half-written file, never mix two runs and never replace an
// earlier result by accident. The files of a run are written into a staging folder beside DIR
// (PARENT/.NAME.partial-<pid>), and commit() puts the whole folder in place in one rename
// (exchanged with an earlier DIR, whose files are then removed): a reader sees the old folder or
// the new one, never a mix, and a run that stops before commit() leaves DIR as it was.
// While an OutputFolder lives it holds a lock (PARENT/.NAME.lock, flock, holding its PID): a
// second run into the same folder is refused, naming the first's PID. Staging folders of runs
// that were killed are removed by the next run into the same folder.
#include <filesystem>
#include <functional>
#include <ostream>
#include <string>

namespace fjtune::report {

class OutputFolder {
 public:
  // Refuses (InputError) a DIR that exists and is not empty unless `force`, or unless it holds
  // `replaceable_marker` (a file an earlier run of the same command wrote), and a DIR another
  // run holds. Creates the staging folder now, so that an unwritable place is reported before
  // any work.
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
  // Puts the staged folder in place of DIR at once (an earlier DIR's files are removed).
  // IoError when the system refuses the rename.
  void commit();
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
};

// Writes `content` to `path` through a temporary name and a rename; IoError on a failed write.
void write_file_atomically(const std::filesystem::path& path, const std::string& content);
void write_file_atomically(const std::filesystem::path& path, const std::function<void(std::ostream&)>& produce);

}  // namespace fjtune::report

#pragma once
// Output folders that never hold a half-written file and never replace an earlier result by
// accident. Files are written into a staging folder inside DIR, then renamed into place by
// commit(); a run that stops before commit() leaves DIR as it was.
#include <filesystem>
#include <string>

namespace fjtune::report {

class OutputFolder {
 public:
  // Refuses (InputError) a DIR that exists and is not empty unless `force`, or unless it holds
  // `replaceable_marker` (a file an earlier run of the same command wrote). Creates DIR and the
  // staging folder now, so that an unwritable place is reported before any work.
  OutputFolder(std::filesystem::path dir, bool force, const std::string& replaceable_marker = "");
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  const std::filesystem::path& dir() const { return dir_; }
  const std::filesystem::path& staging() const { return staging_; }
  // Where to write `name` (a relative path, sub-folders allowed) before commit().
  std::filesystem::path staged(const std::string& name) const;
  void write(const std::string& name, const std::string& content) const;
  // Moves every staged file into DIR (replacing files of the same name) and removes staging.
  void commit();

 private:
  std::filesystem::path dir_;
  std::filesystem::path staging_;
  bool created_dir_ = false;
  bool committed_ = false;
};

// Writes `content` to `path` through a temporary name and a rename.
void write_file_atomically(const std::filesystem::path& path, const std::string& content);

}  // namespace fjtune::report

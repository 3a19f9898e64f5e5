// Output folders with staged writes: see report/include/fjtune/report/output.hpp.
#include "fjtune/report/output.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <fstream>
#include <system_error>

#include "fjtune/error.hpp"

namespace fs = std::filesystem;

namespace fjtune::report {

namespace {
bool is_staging(const fs::path& p) { return p.filename().string().rfind(".partial-", 0) == 0; }
}  // namespace

void write_file_atomically(const fs::path& path, const std::string& content) {
  const fs::path tmp = path.string() + fmt::format(".tmp-{}", ::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << content;
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw InputError(fmt::format("{}: cannot write the file (disk full or no permission?)", path.string()));
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw InputError(fmt::format("{}: cannot rename into place: {}", path.string(), ec.message()));
}

OutputFolder::OutputFolder(fs::path dir, bool force, const std::string& replaceable_marker)
    : dir_(std::move(dir)) {
  std::error_code ec;
  if (fs::exists(dir_, ec)) {
    if (!fs::is_directory(dir_, ec))
      throw InputError(fmt::format("{}: exists and is not a folder", dir_.string()));
    bool empty = true;
    for (const auto& entry : fs::directory_iterator(dir_, ec))
      if (!is_staging(entry.path())) empty = false;
    const bool replaceable = !replaceable_marker.empty() && fs::exists(dir_ / replaceable_marker, ec);
    if (!empty && !force && !replaceable)
      throw InputError(fmt::format("{}: the output folder exists and is not empty; choose another "
                                   "with --out or replace it with --force", dir_.string()));
  } else {
    fs::create_directories(dir_, ec);
    if (ec) throw InputError(fmt::format("{}: cannot create the output folder: {}", dir_.string(), ec.message()));
    created_dir_ = true;
  }
  staging_ = dir_ / fmt::format(".partial-{}", ::getpid());
  fs::remove_all(staging_, ec);
  fs::create_directories(staging_, ec);
  if (ec || ::access(staging_.c_str(), W_OK) != 0)
    throw InputError(fmt::format("{}: the output folder is not writable", dir_.string()));
}

OutputFolder::~OutputFolder() {
  std::error_code ec;
  fs::remove_all(staging_, ec);
  if (!committed_ && created_dir_) fs::remove(dir_, ec);  // only if still empty
}

fs::path OutputFolder::staged(const std::string& name) const {
  const fs::path p = staging_ / name;
  fs::create_directories(p.parent_path());
  return p;
}

void OutputFolder::write(const std::string& name, const std::string& content) const {
  write_file_atomically(staged(name), content);
}

void OutputFolder::commit() {
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(staging_); it != fs::recursive_directory_iterator(); ++it) {
    if (!it->is_regular_file()) continue;
    const fs::path target = dir_ / fs::relative(it->path(), staging_);
    fs::create_directories(target.parent_path(), ec);
    fs::rename(it->path(), target, ec);
    if (ec) throw InputError(fmt::format("{}: cannot move the result into place: {}", target.string(), ec.message()));
  }
  fs::remove_all(staging_, ec);
  committed_ = true;
}

}  // namespace fjtune::report

// Input files by content: see inputs.hpp.
#include "inputs.hpp"

#include <fmt/format.h>
#include <sys/stat.h>

#include <cstring>
#include <fstream>
#include <span>
#include <sstream>

#include "fjtune/error.hpp"

namespace fjtune::cli {

std::uint64_t file_digest(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot read the file", path));
  std::uint64_t h = 14695981039346656037ull;
  std::vector<char> buffer(1 << 16);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const std::streamsize n = in.gcount();
    for (std::streamsize i = 0; i < n; ++i) {
      h ^= static_cast<unsigned char>(buffer[static_cast<std::size_t>(i)]);
      h *= 1099511628211ull;
    }
  }
  if (in.bad()) throw InputError(fmt::format("{}: cannot read the file", path));
  return h;
}

namespace {

bool same_bytes(const std::string& a, const std::string& b) {
  std::ifstream x(a, std::ios::binary), y(b, std::ios::binary);
  std::vector<char> bx(1 << 16), by(1 << 16);
  while (x && y) {
    x.read(bx.data(), static_cast<std::streamsize>(bx.size()));
    y.read(by.data(), static_cast<std::streamsize>(by.size()));
    if (x.gcount() != y.gcount() || std::memcmp(bx.data(), by.data(), static_cast<std::size_t>(x.gcount())) != 0) return false;
  }
  return !x && !y && !x.bad() && !y.bad();
}

bool same_file(const std::string& a, const std::string& b) {
  struct stat sa {}, sb {};
  return ::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

}  // namespace

void refuse_identical_logs(const std::vector<std::string>& logs, const std::vector<std::string>& held_out) {
  struct Log {
    std::string option, path;
    std::uint64_t digest;
  };
  std::vector<Log> all;
  for (const std::string& p : logs) all.push_back({"--log", p, file_digest(p)});
  for (const std::string& p : held_out) all.push_back({"--validate", p, file_digest(p)});
  for (std::size_t j = 1; j < all.size(); ++j) {
    for (std::size_t i = 0; i < j && i < logs.size(); ++i) {  // fitted against fitted, and against held-out
      const Log &a = all[i], &b = all[j];
      const bool same = same_file(a.path, b.path);
      if (!same && (a.digest != b.digest || !same_bytes(a.path, b.path))) continue;
      const std::string what = same ? "the same file" : "byte-identical files";
      if (b.option == "--log")
        throw InputError(fmt::format("--log {} and --log {}: {}; a log given twice counts every sample twice and would "
                                     "shrink every standard error by sqrt(2): give each experiment once",
                                     a.path, b.path, what));
      throw InputError(fmt::format("--log {} and --validate {}: {}; a held-out log must be another experiment than the "
                                   "fitted ones",
                                   a.path, b.path, what));
    }
  }
}

namespace {

// A TOML value as to_toml writes it, without its trailing "# [unit] meaning" comment.
std::string without_comment(const std::string& v) {
  std::size_t end = v.size();
  if (!v.empty() && v[0] == '"') {
    const std::size_t close = v.find('"', 1);
    end = close == std::string::npos ? v.size() : close + 1;
  } else if (const std::size_t hash = v.find('#'); hash != std::string::npos) {
    end = hash;
  }
  while (end > 0 && (v[end - 1] == ' ' || v[end - 1] == '\t')) --end;
  return v.substr(0, end);
}

}  // namespace

RankInputs::RankInputs(const Config& config, const std::optional<std::string>& config_file) {
  // Every key of the resolved configuration, as to_toml writes it: "[section]" then "key = value"
  // lines (a value may continue on the next lines).
  std::istringstream in(to_toml(config));
  std::string line, section;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (line[0] == '[' && line.find(" = ") == std::string::npos) {
      section = line.substr(1, line.find(']') == std::string::npos ? std::string::npos : line.find(']') - 1);
      continue;
    }
    const std::size_t eq = line.find(" = ");
    if (eq != std::string::npos) {
      const std::string key = (section.empty() ? "" : section + ".") + line.substr(0, eq);
      if (key.size() >= 8 && key.compare(key.size() - 8, 8, ".threads") == 0) continue;  // results do not depend on it
      entries.push_back({key, without_comment(line.substr(eq + 3)), ""});
    } else if (!entries.empty()) {
      entries.back().value += "\n" + line;
    }
  }
  if (config_file) file("--config", *config_file);
}

void RankInputs::file(const std::string& role, const std::string& path) {
  entries.push_back({role, fmt::format("{:016x}", file_digest(path)), path});
}

namespace {

// name \x1f value \x1f shown \x1e, for every entry.
std::string serialise(const RankInputs& r) {
  std::string s;
  for (const RankInputs::Entry& e : r.entries) s += e.name + '\x1f' + e.value + '\x1f' + e.shown + '\x1e';
  return s;
}

std::vector<RankInputs::Entry> parse(const std::string& s) {
  std::vector<RankInputs::Entry> out;
  std::size_t pos = 0;
  while (pos < s.size()) {
    const std::size_t end = s.find('\x1e', pos);
    const std::string record = s.substr(pos, end - pos);
    const std::size_t a = record.find('\x1f'), b = record.find('\x1f', a + 1);
    out.push_back({record.substr(0, a), record.substr(a + 1, b - a - 1), record.substr(b + 1)});
    pos = end + 1;
  }
  return out;
}

std::string one_line(std::string v) {
  for (char& c : v)
    if (c == '\n') c = ' ';
  return v.size() > 60 ? v.substr(0, 57) + "..." : v;
}

}  // namespace

void agree_across_ranks(const Ranks* ranks, const RankInputs& mine) {
  if (!ranks) return;
  const std::string text = serialise(mine);
  const std::uint64_t size = text.size();
  std::byte size_bytes[sizeof size];
  std::memcpy(size_bytes, &size, sizeof size);
  const std::vector<std::byte> sizes = ranks->all_gather(std::span<const std::byte>(size_bytes, sizeof size));
  const std::vector<std::byte> all =
      ranks->all_gather(std::span<const std::byte>(reinterpret_cast<const std::byte*>(text.data()), text.size()));
  std::vector<std::vector<RankInputs::Entry>> per_rank;
  std::size_t offset = 0;
  for (int r = 0; r < ranks->size(); ++r) {
    std::uint64_t n = 0;
    std::memcpy(&n, sizes.data() + static_cast<std::size_t>(r) * sizeof n, sizeof n);
    per_rank.push_back(parse(std::string(reinterpret_cast<const char*>(all.data()) + offset, n)));
    offset += n;
  }
  const std::vector<RankInputs::Entry>& first = per_rank.front();
  const auto find = [](const std::vector<RankInputs::Entry>& v, const std::string& name) -> const RankInputs::Entry* {
    for (const RankInputs::Entry& e : v)
      if (e.name == name) return &e;
    return nullptr;
  };
  const std::string rule = "every rank must run with the same configuration and read the same files (a stale copy on one node?)";
  for (int r = 1; r < ranks->size(); ++r) {
    const std::vector<RankInputs::Entry>& other = per_rank[static_cast<std::size_t>(r)];
    const auto refuse = [&](const RankInputs::Entry* zero, const RankInputs::Entry* theirs, const std::string& name) {
      const bool is_file = (zero && !zero->shown.empty()) || (theirs && !theirs->shown.empty());
      if (is_file)
        throw InputError(fmt::format(
            "MPI rank {} of {} read a different {} from rank 0: {} there, {} on rank 0 ({} there, {} on rank 0); {}", r,
            ranks->size(), name, theirs ? theirs->shown : "none", zero ? zero->shown : "none",
            theirs ? "content " + theirs->value : "no file", zero ? "content " + zero->value : "no file", rule));
      throw InputError(fmt::format("MPI rank {} of {} resolved a different configuration from rank 0: {} = {} there, {} on "
                                   "rank 0; {}",
                                   r, ranks->size(), name, theirs ? one_line(theirs->value) : "(absent)",
                                   zero ? one_line(zero->value) : "(absent)", rule));
    };
    // Configuration keys and options first (the message names the key), then the files.
    for (const bool files : {false, true}) {
      for (const RankInputs::Entry& e : first) {
        if (e.shown.empty() == files) continue;
        const RankInputs::Entry* theirs = find(other, e.name);
        if (!theirs || theirs->value != e.value) refuse(&e, theirs, e.name);
      }
      for (const RankInputs::Entry& e : other)
        if (e.shown.empty() != files && !find(first, e.name)) refuse(nullptr, &e, e.name);
    }
  }
}

}  // namespace fjtune::cli

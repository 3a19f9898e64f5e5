#pragma once
// The input files a command reads, by content (issue 26): the same log given twice to identify,
// and MPI ranks that resolved different configurations or read different files, are refused.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "fjtune/config.hpp"
#include "fjtune/ranks.hpp"

namespace fjtune::cli {

// A 64-bit FNV-1a digest of the file's bytes; InputError naming the file when it cannot be read.
std::uint64_t file_digest(const std::string& path);

// identify's logs: the same file (or a byte-identical copy) given twice among the fitted logs
// (--log) would count every sample twice and divide each standard error by sqrt(2); a held-out
// log (--validate) identical to a fitted one is no validation. Refused (InputError) naming both.
void refuse_identical_logs(const std::vector<std::string>& logs, const std::vector<std::string>& held_out);

// What one rank ran with: every key of its resolved configuration (its threads aside: the results
// do not depend on them), the command's own options, and the digest of every input file it read.
struct RankInputs {
  struct Entry {
    std::string name;   // a config key, an option ("--controllers") or a file's role ("--config")
    std::string value;  // what is compared: the key's TOML value, the option, the file's digest
    std::string shown;  // a file's path, for the message
  };
  std::vector<Entry> entries;
  RankInputs(const Config& config, const std::optional<std::string>& config_file);
  void option(const std::string& name, const std::string& value) { entries.push_back({name, value, ""}); }
  void file(const std::string& role, const std::string& path);
};

// Under mpirun (ranks not null; collective: every rank calls it at the same point): every rank
// gathers every rank's inputs, and when any rank's differ from rank 0's, every rank throws
// InputError naming the first such rank and the key, option or file. One process: nothing.
void agree_across_ranks(const Ranks* ranks, const RankInputs& mine);

}  // namespace fjtune::cli

#pragma once
// The exception types of fjtune.
// InputError: bad user input (a config, a log, a command-line value); its message names where
// (file:line or key), the rule, and what was found. The command exits with status 2.
// IoError: the machine failed the run (a full disk, a write error, an unwritable stream); its
// message names the file and the system's reason. The command exits with status 3 and commits
// nothing. Broken invariants are asserts; failed runs are statuses in result structs.
#include <stdexcept>
#include <string>

namespace fjtune {

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

class IoError : public std::runtime_error {
 public:
  explicit IoError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace fjtune

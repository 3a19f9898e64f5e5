#pragma once
// The one exception type for bad user input (a config, a log, a command-line value).
// Its message names where (file:line or key), the rule, and what was found.
// Broken invariants are asserts; failed runs are statuses in result structs, not exceptions.
#include <stdexcept>
#include <string>

namespace fjtune {

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace fjtune

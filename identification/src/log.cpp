// The strict, streaming log reader: see include/fjtune/identification/log.hpp.
#include "fjtune/identification/log.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <string_view>

#include "fjtune/error.hpp"

namespace fjtune::identification {
namespace {

constexpr std::array<std::string_view, 6> kColumns{"t", "V", "I", "theta", "Omega", "q"};
constexpr std::size_t kRequired = 5;  // all but q

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// Splits on commas into `fields` (reused, no allocation once warm).
void split(std::string_view line, std::vector<std::string_view>& fields) {
  fields.clear();
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) return;
    start = comma + 1;
  }
}

// Half a unit of the last digit printed in a decimal number ("0.0003" -> 5e-5, "2e-4" -> 5e-5,
// "0.00030000000000000003" -> 5e-21): how far the printed value may be from the true one.
double rounding_of(std::string_view s) {
  const std::size_t e = s.find_first_of("eE");
  const std::string_view mantissa = s.substr(0, e);
  int exponent = 0;
  if (e != std::string_view::npos) std::from_chars(s.data() + e + 1 + (s[e + 1] == '+'), s.data() + s.size(), exponent);
  const std::size_t dot = mantissa.find('.');
  const int decimals = dot == std::string_view::npos ? 0 : static_cast<int>(mantissa.size() - dot - 1);
  return 0.5 * std::pow(10.0, exponent - decimals);
}

class Reader {
 public:
  explicit Reader(std::string name) : name_(std::move(name)) {}

  [[noreturn]] void fail(long line, const std::string& rule) const {
    throw InputError(fmt::format("{}:{}: {}", name_, line, rule));
  }

  void header(std::string_view line) {
    split(line, fields_);
    index_.fill(std::nullopt);
    for (std::size_t i = 0; i < fields_.size(); ++i) {
      for (std::size_t c = 0; c < kColumns.size(); ++c) {
        if (fields_[i] != kColumns[c]) continue;
        if (index_[c]) fail(1, fmt::format("column '{}' appears twice", kColumns[c]));
        index_[c] = i;
      }
    }
    for (std::size_t c = 0; c < kRequired; ++c)
      if (!index_[c])
        fail(1, fmt::format("missing column '{}' (a log needs t, V, I, theta, Omega and may have q; found: {})",
                            kColumns[c], fmt::join(fields_, ", ")));
    width_ = fields_.size();
  }

  double number(long line, std::size_t column) const {
    const std::string_view s = fields_[*index_[column]];
    double value = 0.0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
    if (s.empty() || ec != std::errc() || end != s.data() + s.size())
      fail(line, fmt::format("column '{}': '{}' is not a number", kColumns[column], s));
    if (!std::isfinite(value)) fail(line, fmt::format("column '{}': {} is not finite", kColumns[column], s));
    return value;
  }

  void row(long line, std::string_view text, ExperimentLog& log) {
    split(text, fields_);
    if (fields_.size() != width_)
      fail(line, fmt::format("expected {} fields as in the header, found {}", width_, fields_.size()));
    const double t = number(line, 0);
    check_time(line, t, fields_[*index_[0]]);
    log.V.push_back(number(line, 1));
    log.I.push_back(number(line, 2));
    log.theta.push_back(number(line, 3));
    log.Omega.push_back(number(line, 4));
    if (index_[5]) log.q.push_back(number(line, 5));
  }

  void check_time(long line, double t, std::string_view printed) {
    const double rounding = rounding_of(printed) + 4.0 * std::numeric_limits<double>::epsilon() * std::abs(t);
    if (count_ == 0) {
      t0_ = t;
    } else if (t <= t_last_) {
      fail(line, fmt::format("t must increase strictly: {} follows {}", printed, t_last_));
    } else if (count_ == 1) {
      step_ = t - t_last_;
      step_rounding_ = rounding + rounding_last_;
    } else {
      const double step = t - t_last_;
      const double tolerance = step_rounding_ + rounding + rounding_last_;
      if (std::abs(step - step_) > tolerance)
        fail(line, fmt::format("t must be uniform: the step {:.6g} s differs from the first step {:.6g} s by more "
                               "than the rounding of the printed times ({:.2g} s)", step, step_, tolerance));
    }
    t_last_ = t;
    rounding_last_ = rounding;
    ++count_;
  }

  double t0() const { return t0_; }
  double t_last() const { return t_last_; }
  std::size_t count() const { return count_; }

 private:
  std::string name_;
  std::vector<std::string_view> fields_;
  std::array<std::optional<std::size_t>, kColumns.size()> index_{};
  std::size_t width_ = 0;
  std::size_t count_ = 0;
  double t0_ = 0.0, t_last_ = 0.0, rounding_last_ = 0.0, step_ = 0.0, step_rounding_ = 0.0;
};

}  // namespace

ExperimentLog read_log(std::istream& in, const std::string& name) {
  ExperimentLog log;
  log.source = name;
  Reader reader(name);
  std::string text;
  long line = 0;
  long blank_line = 0;  // the first blank line seen; only trailing blank lines are allowed
  while (std::getline(in, text)) {
    ++line;
    if (trim(text).empty()) {
      if (line == 1) reader.fail(1, "the header row is empty (expected t, V, I, theta, Omega[, q])");
      if (!blank_line) blank_line = line;
      continue;
    }
    if (blank_line) reader.fail(blank_line, "blank line inside the data");
    if (line == 1) {
      reader.header(text);
    } else {
      reader.row(line, text, log);
    }
  }
  if (in.bad()) reader.fail(line, "read error");
  if (line == 0) reader.fail(1, "the file is empty (expected a header row t, V, I, theta, Omega[, q])");
  if (log.size() < kMinLogSamples)
    reader.fail(line, fmt::format("the log holds {} samples; identification needs at least {}", log.size(),
                                  kMinLogSamples));
  log.t0 = reader.t0();
  log.Ts = (reader.t_last() - reader.t0()) / static_cast<double>(log.size() - 1);
  return log;
}

ExperimentLog read_log(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("{}: cannot open the log for reading", path));
  return read_log(in, path);
}

}  // namespace fjtune::identification

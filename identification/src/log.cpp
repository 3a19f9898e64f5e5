// The strict, streaming log reader: see include/fjtune/identification/log.hpp.
#include "fjtune/identification/log.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <string_view>
#include <utility>

#include "fjtune/error.hpp"
#include "fjtune/plant.hpp"

namespace fjtune::identification {
namespace {

constexpr std::array<std::string_view, 6> kColumns{"t", "V", "I", "theta", "Omega", "q"};
constexpr std::size_t kRequired = 5;  // all but q
constexpr double kPi = std::numbers::pi;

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

// What a printed decimal number says about its own precision: half a unit of its last digit
// ("0.0003" -> 5e-5, "2e-4" -> 5e-5, "0" -> 0.5), the decimal places that unit corresponds to
// ("1e-05" -> 5) and its significant digits ("0.00030" -> 2, "0" -> 0).
struct Printed {
  double rounding = 0.0;
  int decimals = 0;
  int significant = 0;
};

Printed printed_precision(std::string_view s) {
  const std::size_t e = s.find_first_of("eE");
  std::string_view mantissa = s.substr(0, e);
  int exponent = 0;
  if (e != std::string_view::npos && e + 1 < s.size())
    std::from_chars(s.data() + e + 1 + (s[e + 1] == '+'), s.data() + s.size(), exponent);
  if (!mantissa.empty() && (mantissa.front() == '-' || mantissa.front() == '+')) mantissa.remove_prefix(1);
  const std::size_t dot = mantissa.find('.');
  const int decimals = dot == std::string_view::npos ? 0 : static_cast<int>(mantissa.size() - dot - 1);
  int significant = 0;
  bool leading = true;
  for (const char c : mantissa) {
    if (c < '0' || c > '9') continue;
    if (c != '0') leading = false;
    if (!leading) ++significant;
  }
  return {0.5 * std::pow(10.0, exponent - decimals), decimals - exponent, significant};
}

// At most 40 characters of a field, for messages (a 300 MB field is not echoed whole).
std::string shown(std::string_view s) {
  if (s.size() <= 40) return std::string(s);
  return fmt::format("{}... ({} characters)", s.substr(0, 40), s.size());
}

// What each fjtune column measures (the kind its --columns unit must be of), by kColumns index.
constexpr std::array<std::string_view, 6> kKinds{"time", "voltage", "current", "angle", "speed", "angle"};

// The fjtune column a name is: (c, j) with j the arm's joint (0 unsuffixed), or nullopt.
std::optional<std::pair<std::size_t, int>> fjtune_column(std::string_view name) {
  for (std::size_t c = 0; c < kColumns.size(); ++c) {
    if (name == kColumns[c]) return std::pair<std::size_t, int>{c, 0};
    if (c == 0 || name.size() <= kColumns[c].size() + 1 || name.substr(0, kColumns[c].size()) != kColumns[c] ||
        name[kColumns[c].size()] != '_')
      continue;
    const std::string_view suffix = name.substr(kColumns[c].size() + 1);
    int n = 0;
    const auto [end, ec] = std::from_chars(suffix.data(), suffix.data() + suffix.size(), n);
    if (suffix.front() < '1' || suffix.front() > '9' || ec != std::errc() || end != suffix.data() + suffix.size() ||
        n > kMaxJoints)
      continue;
    return std::pair<std::size_t, int>{c, n - 1};
  }
  return std::nullopt;
}

class Reader {
 public:
  Reader(std::string name, const ColumnMap& map) : name_(std::move(name)), map_(map) {}

  [[noreturn]] void fail(long line, const std::string& rule) const {
    throw InputError(fmt::format("{}:{}: {}", name_, line, rule));
  }

  void header(std::string_view line) {
    if (line.rfind("\xEF\xBB\xBF", 0) == 0)
      fail(1, "the file starts with a UTF-8 byte-order mark; save it without one (plain UTF-8 or ASCII)");
    split(line, fields_);
    for (auto& joint : index_) joint.fill(std::nullopt);
    for (auto& joint : factor_) joint.fill(1.0);
    bool unsuffixed = false, suffixed = false;
    // --columns: the file's column of each mapped fjtune name (a file column of fjtune's name that
    // the map sends elsewhere is then an extra column).
    for (const ColumnSource& m : map_.columns)
      if (std::find(fields_.begin(), fields_.end(), std::string_view(m.column)) == fields_.end())
        fail(1, fmt::format("--columns {}={}: the header has no column '{}' (found: {})", m.name, m.column,
                            shown(m.column), found_columns()));
    for (std::size_t i = 0; i < fields_.size(); ++i) {
      if (!fields_[i].empty() && fields_[i].front() == '"')
        fail(1, fmt::format("column {}: quoted fields ({}) are not supported; write the names without quotes",
                            i + 1, shown(fields_[i])));
      std::string_view field = fields_[i];
      const ColumnSource* mapped = nullptr;
      for (const ColumnSource& m : map_.columns)
        if (m.column == field) mapped = &m;
      if (mapped) {
        field = mapped->name;
      } else if (std::any_of(map_.columns.begin(), map_.columns.end(), [&](const ColumnSource& m) { return m.name == field; })) {
        continue;  // fjtune's name, but --columns reads that column from another
      }
      const auto [c, j] = column_of(field);
      if (c == kColumns.size()) continue;  // an extra column
      auto& slot = index_[static_cast<std::size_t>(j)][c];
      if (slot) fail(1, fmt::format("column '{}' appears twice", shown(field)));
      slot = i;
      if (mapped) {
        factor_[static_cast<std::size_t>(j)][c] = mapped->factor;
        file_name_[static_cast<std::size_t>(j)][c] = mapped->column;
      }
      if (c == 0) continue;
      (field == kColumns[c] ? unsuffixed : suffixed) = true;
      if (field != kColumns[c]) joints_ = std::max(joints_, j + 1);
    }
    if (unsuffixed && suffixed)
      fail(1, "both unsuffixed (a single joint's) and suffixed (an arm's, V_1 .. V_n) signal columns: a log is one "
              "or the other (docs/model.md section 8)");
    const auto missing = [&](std::size_t c, int j) {
      const std::string arm = suffixed ? fmt::format(" for each of its {} joints, suffixed _1 .. _{}", joints_, joints_) : "";
      fail(1, fmt::format("missing column '{}' (a log needs t, V, I, theta, Omega and may have q{}{}; found: {})",
                          name_of(c, j), arm, map_.empty() ? "" : ", by name or by --columns", found_columns()));
    };
    if (!index_[0][0]) missing(0, 0);
    for (int j = 0; j < joints_; ++j)
      for (std::size_t c = 1; c < kRequired; ++c)
        if (!index_[static_cast<std::size_t>(j)][c]) missing(c, j);
    has_q_ = index_[0][5].has_value();
    for (int j = 1; j < joints_; ++j)
      if (index_[static_cast<std::size_t>(j)][5].has_value() != has_q_)
        fail(1, fmt::format("column '{}' is {} but '{}' is {}: log the link angle q for every joint or for none",
                            name_of(5, 0), has_q_ ? "present" : "missing", name_of(5, j), has_q_ ? "missing" : "present"));
    width_ = fields_.size();
  }

  int joints() const { return joints_; }

  double number(long line, std::size_t column, int joint = 0) const {
    const std::string_view s = fields_[*index_[static_cast<std::size_t>(joint)][column]];
    const std::string& file_name = file_name_[static_cast<std::size_t>(joint)][column];
    // 'I', or 'iq' (I) when --columns reads I from the file's column iq (formatted on failure only)
    const auto label = [&] {
      return file_name.empty() ? fmt::format("'{}'", name_of(column, joint))
                               : fmt::format("'{}' ({})", shown(file_name), name_of(column, joint));
    };
    double value = 0.0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
    if (ec == std::errc::result_out_of_range && end == s.data() + s.size())
      fail(line, fmt::format("column {}: {} is out of the range of a double", label(), shown(s)));
    if (s.empty() || ec != std::errc() || end != s.data() + s.size()) {
      const char* why = s.empty()                ? " (the field is empty)"
                        : s.front() == '+'       ? " (write it without the leading '+')"
                        : s.front() == '"'       ? " (quoted fields are not supported)"
                                                 : "";
      fail(line, fmt::format("column {}: '{}' is not a number{}", label(), shown(s), why));
    }
    if (!std::isfinite(value)) fail(line, fmt::format("column {}: {} is not finite", label(), shown(s)));
    return value * factor_[static_cast<std::size_t>(joint)][column];
  }

  void row(long line, std::string_view text, ExperimentLog& log) {
    split(text, fields_);
    if (fields_.size() != width_)
      fail(line, fmt::format("expected {} fields as in the header, found {}", width_, fields_.size()));
    const double t = number(line, 0);
    add_time(line, t, fields_[*index_[0][0]]);
    for (int j = 0; j < joints_; ++j) {
      log.V.push_back(number(line, 1, j));
      log.I.push_back(number(line, 2, j));
      log.theta.push_back(number(line, 3, j));
      log.Omega.push_back(number(line, 4, j));
      if (has_q_) log.q.push_back(number(line, 5, j));
    }
  }

  // Strictly increasing is checked as the rows come; uniformity needs the whole column (finish_time).
  void add_time(long line, double t, std::string_view printed) {
    if (!t_.empty() && t <= t_.back())
      fail(line, fmt::format("t must increase strictly: {} follows {}", shown(printed), t_.back()));
    const Printed p = printed_precision(printed);
    t_.push_back(t);
    rounding_.push_back(p.rounding * factor_[0][0]);
    if (t != 0.0) {
      max_decimals_ = std::max(max_decimals_, p.decimals);
      max_significant_ = std::max(max_significant_, p.significant);
    }
  }

  // Uniform up to the rounding of the printed times. A printer that drops trailing zeros
  // ("0", "0.1", "1.0" among "0.1234") prints those times more exactly than their digits say:
  // a time's rounding is at most what the column's finest format (most decimals, most
  // significant digits) would give at its magnitude, so that no stamp, the first or any
  // other, widens the tolerance to a whole step (a missing row, a rate change or jitter pass).
  // Every step is compared with the first (or, when the first steps disagree with each other,
  // the first is refused against the first step that the next one confirms), and every time with the grid t0 + k Ts
  // through the first and last rows (a slow drift of the rate). Two steps agree when they
  // differ by at most the rounding of the four times that make them, plus 1e-9 of a step.
  void finish_time() const {
    const std::size_t n = t_.size();
    if (n < 2) return;
    const double eps = std::numeric_limits<double>::epsilon();
    const auto rounding = [&](std::size_t k) {
      const double by_decimals = 0.5 * std::pow(10.0, -max_decimals_) * factor_[0][0];
      const double by_digits = 0.5 * std::abs(t_[k]) * std::pow(10.0, 1 - max_significant_);
      return std::min(rounding_[k], std::max(by_decimals, by_digits)) + 8.0 * eps * std::abs(t_[k]);
    };
    const auto step = [&](std::size_t k) { return t_[k] - t_[k - 1]; };  // k >= 1: the step into row k
    const auto tolerance = [&](std::size_t a, std::size_t b) {
      return rounding(a) + rounding(a - 1) + rounding(b) + rounding(b - 1) + 1e-9 * step(b);
    };
    const auto agree = [&](std::size_t a, std::size_t b) { return std::abs(step(a) - step(b)) <= tolerance(a, b); };
    // Step k refused against step `ref`: the rule, the numbers and what the rows around it suggest.
    const auto refuse = [&](std::size_t k, std::size_t ref, const char* whence) {
      const double s = step(k), expected = step(ref);
      const double m = std::round(s / expected);
      std::string why;
      if (m >= 2 && m < 1e9 && std::abs(s - m * expected) <= tolerance(k, ref) + (m - 1) * (rounding(ref) + rounding(ref - 1)) &&
          (k + 1 >= n || agree(k + 1, ref)))
        why = m == 2 ? "a missing row?" : fmt::format("{:.0f} missing rows?", m - 1);
      else if (k + 1 < n && agree(k + 1, k))
        why = fmt::format("a change of rate? (the step after it is {:.6g} s too)", step(k + 1));
      else
        why = "jitter? (a time off its row's slot by more than its printed rounding)";
      fail(line_of(k), fmt::format("t must be uniform: time step {:.6g} s (t = {} after {}), expected {:.6g} s ({}), a "
                                   "difference beyond the rounding of the printed times ({:.2g} s); {}",
                                   s, t_[k], t_[k - 1], expected, whence, tolerance(k, ref), why));
    };
    // The first step that its successor confirms; the ones before it (the first, at least) disagree.
    std::size_t settled = 1;
    while (settled + 1 < n && !agree(settled, settled + 1)) ++settled;
    if (settled > 1 && settled + 1 < n) refuse(1, settled, "the steps after it");
    for (std::size_t k = 2; k < n; ++k)
      if (!agree(k, 1)) refuse(k, 1, "the rows before it");
    const double Ts = (t_[n - 1] - t_[0]) / static_cast<double>(n - 1);
    for (std::size_t k = 1; k + 1 < n; ++k) {
      const double a = static_cast<double>(k) / static_cast<double>(n - 1);
      const double off = t_[k] - (t_[0] + static_cast<double>(k) * Ts);
      const double grid_tolerance = rounding(k) + (1 - a) * rounding(0) + a * rounding(n - 1) + 1e-9 * Ts +
                                    8.0 * eps * std::abs(t_[k]);
      if (std::abs(off) > grid_tolerance)
        fail(line_of(k), fmt::format("t must be uniform: {} s is {:.3g} s off the uniform grid t0 + k Ts through the "
                                     "first and last rows (Ts = {:.6g} s), more than the rounding of the printed "
                                     "times ({:.2g} s): the rate drifts", t_[k], off, Ts, grid_tolerance));
    }
  }

  double t0() const { return t_.empty() ? 0.0 : t_.front(); }
  double t_last() const { return t_.empty() ? 0.0 : t_.back(); }

 private:
  static long line_of(std::size_t k) { return static_cast<long>(k) + 2; }

  std::string name_;
  // Column c of joint j: "theta" (single joint, j = 0) or "theta_2" (an arm, j = 1); t is joint 0's.
  std::string name_of(std::size_t c, int j) const {
    return c == 0 || (joints_ == 1 && !arm_) ? std::string(kColumns[c]) : fmt::format("{}_{}", kColumns[c], j + 1);
  }
  // Which column a header field names: (c, j), or (kColumns.size(), 0) for an extra column.
  // "V_2" is joint 2's V; a suffix 1 .. kMaxJoints written plainly (no sign, no leading zero).
  std::pair<std::size_t, int> column_of(std::string_view field) {
    for (std::size_t c = 0; c < kColumns.size(); ++c) {
      if (field == kColumns[c]) return {c, 0};
      if (c == 0 || field.size() <= kColumns[c].size() + 1 || field.substr(0, kColumns[c].size()) != kColumns[c] ||
          field[kColumns[c].size()] != '_')
        continue;
      const std::string_view suffix = field.substr(kColumns[c].size() + 1);
      int n = 0;
      const auto [end, ec] = std::from_chars(suffix.data(), suffix.data() + suffix.size(), n);
      if (suffix.front() < '1' || suffix.front() > '9') continue;  // no sign, no leading zero (fuzzer: "theta_-05")
      if (ec != std::errc() || end != suffix.data() + suffix.size()) continue;
      if (n > kMaxJoints)
        fail(1, fmt::format("column '{}': joint {}, but an arm has at most {} joints (docs/model.md section 8)", shown(field), n,
                            kMaxJoints));
      arm_ = true;
      return {c, n - 1};
    }
    return {kColumns.size(), 0};
  }

  // The header's columns, at most 20, for messages.
  std::string found_columns() const {
    std::string found;
    for (std::size_t i = 0; i < fields_.size() && i < 20; ++i) found += (i ? ", " : "") + shown(fields_[i]);
    if (fields_.size() > 20) found += fmt::format(", ... ({} columns)", fields_.size());
    return found;
  }

  const ColumnMap& map_;
  std::vector<std::string_view> fields_;
  std::array<std::array<std::optional<std::size_t>, kColumns.size()>, kMaxJoints> index_{};
  std::array<std::array<double, kColumns.size()>, kMaxJoints> factor_{};       // --columns' unit factors
  std::array<std::array<std::string, kColumns.size()>, kMaxJoints> file_name_{};  // --columns' file column
  int joints_ = 1;
  bool arm_ = false, has_q_ = false;
  std::size_t width_ = 0;
  std::vector<double> t_, rounding_;  // every time and its printed rounding (16 bytes a row)
  int max_decimals_ = -400, max_significant_ = 0;
};

}  // namespace

ExperimentLog read_log(std::istream& in, const std::string& name, const ColumnMap& map) {
  ExperimentLog log;
  log.source = name;
  log.columns = map.columns;
  Reader reader(name, map);
  std::string text;
  long line = 0;
  long blank_line = 0;  // the first blank line seen; only trailing blank lines are allowed
  while (std::getline(in, text)) {
    ++line;
    const std::size_t cr = text.find('\r');
    if (cr != std::string::npos && cr + 1 < text.size())
      reader.fail(line, "a carriage return inside the line: the file has CR-only (old Mac) line endings; "
                        "convert them to LF or CRLF");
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
  reader.finish_time();
  if (log.size() < kMinLogSamples)
    reader.fail(line, fmt::format("the log holds {} samples; identification needs at least {}", log.size(),
                                  kMinLogSamples));
  log.joints = reader.joints();
  log.t0 = reader.t0();
  log.Ts = (reader.t_last() - reader.t0()) / static_cast<double>(log.size() - 1);
  return log;
}

ExperimentLog ExperimentLog::joint(int j) const {
  ExperimentLog out;
  out.source = source;
  out.t0 = t0;
  out.Ts = Ts;
  const std::size_t n = size(), stride = static_cast<std::size_t>(joints), at = static_cast<std::size_t>(j);
  const std::array<std::pair<const std::vector<double>*, std::vector<double>*>, 5> channels{
      {{&V, &out.V}, {&I, &out.I}, {&theta, &out.theta}, {&Omega, &out.Omega}, {&q, &out.q}}};
  for (const auto& [from, to] : channels) {
    if (from->empty()) continue;
    to->reserve(n);
    for (std::size_t k = 0; k < n; ++k) to->push_back((*from)[k * stride + at]);
  }
  return out;
}

const std::vector<UnitInfo>& known_units() {
  static const std::vector<UnitInfo> units{
      {"s", "time", 1.0},          {"ms", "time", 1e-3},          {"us", "time", 1e-6},
      {"V", "voltage", 1.0},       {"mV", "voltage", 1e-3},
      {"A", "current", 1.0},       {"mA", "current", 1e-3},
      {"rad", "angle", 1.0},       {"mrad", "angle", 1e-3},       {"deg", "angle", kPi / 180.0},
      {"rev", "angle", 2.0 * kPi}, {"counts", "angle", 0.0},  // 2 pi / counts per revolution
      {"rad/s", "speed", 1.0},     {"rpm", "speed", 2.0 * kPi / 60.0}, {"deg/s", "speed", kPi / 180.0},
      {"rev/s", "speed", 2.0 * kPi}};
  return units;
}

ColumnMap parse_columns(const std::string& text, double counts_per_rev, const std::string& option) {
  ColumnMap map;
  std::vector<std::string_view> entries;
  split(text, entries);
  for (const std::string_view entry : entries) {
    const auto refuse = [&](const std::string& rule) {
      throw InputError(fmt::format("{} {}: '{}': {}", option, shown(text), shown(entry), rule));
    };
    const std::size_t eq = entry.find('=');
    if (eq == std::string_view::npos) refuse("expected NAME=COLUMN[:UNIT], e.g. I=iq:mA");
    ColumnSource m;
    m.name = std::string(trim(entry.substr(0, eq)));
    std::string_view column = trim(entry.substr(eq + 1));
    const std::size_t colon = column.rfind(':');
    if (colon != std::string_view::npos) {
      m.unit = std::string(trim(column.substr(colon + 1)));
      column = trim(column.substr(0, colon));
    }
    m.column = std::string(column);
    const auto which = fjtune_column(m.name);
    if (!which)
      refuse(fmt::format("'{}' is not one of fjtune's columns (t, V, I, theta, Omega, q; an arm's suffixed _1 .. _{}, "
                         "e.g. V_1)", shown(m.name), kMaxJoints));
    if (m.column.empty()) refuse("the file's column name is empty");
    for (const ColumnSource& other : map.columns) {
      if (other.name == m.name) refuse(fmt::format("'{}' is mapped twice", m.name));
      if (other.column == m.column)
        refuse(fmt::format("the file's column '{}' is already read as {}", shown(m.column), other.name));
    }
    const std::string_view kind = kKinds[which->first];
    if (!m.unit.empty()) {
      std::string units;
      const UnitInfo* unit = nullptr;
      for (const UnitInfo& u : known_units()) {
        if (u.kind != kind) continue;
        units += fmt::format("{}{}", units.empty() ? "" : ", ", u.name);
        if (m.unit == u.name) unit = &u;
      }
      if (kind == "angle") units += ", counts/N";
      double cpr = 0.0;
      if (kind == "angle" && m.unit.rfind("counts/", 0) == 0) {
        const std::string_view n = std::string_view(m.unit).substr(7);
        const auto [end, ec] = std::from_chars(n.data(), n.data() + n.size(), cpr);
        if (ec != std::errc() || end != n.data() + n.size() || !(cpr > 0) || !std::isfinite(cpr))
          refuse(fmt::format("'{}': the counts per revolution after 'counts/' must be a number > 0", shown(m.unit)));
      } else if (!unit) {
        bool other_kind = false;
        for (const UnitInfo& u : known_units()) other_kind = other_kind || m.unit == u.name;
        if (m.unit.rfind("counts/", 0) == 0) other_kind = true;
        refuse(fmt::format("unit '{}' {}; {} is a{} {}: use one of {}", shown(m.unit),
                           other_kind ? "is of another kind" : "is unknown", m.name, kind == "angle" ? "n" : "", kind, units));
      } else if (m.unit == "counts") {
        if (!(counts_per_rev > 0))
          refuse("'counts' needs the counts per revolution: write counts/N (e.g. counts/4096) or give --counts-per-rev");
        cpr = counts_per_rev;
      }
      m.factor = cpr > 0 ? 2.0 * kPi / cpr : unit->factor;
    }
    map.columns.push_back(m);
  }
  return map;
}

ExperimentLog read_log(const std::string& path, const ColumnMap& map) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(fmt::format("{}: is a folder, not a log file", path));
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("{}: cannot open the log for reading", path));
  return read_log(in, path, map);
}

}  // namespace fjtune::identification

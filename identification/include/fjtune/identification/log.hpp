#pragma once
// An experiment's log (docs/model.md section 7): CSV with a header row, columns by name in any order,
// extra columns ignored: t (s, strictly increasing, uniform up to the rounding of the printed
// timestamps), V (the voltage applied from this sample to the next), I, theta, Omega, optional q.
// An arm's log (docs/model.md section 8) has those columns once per joint, suffixed _1 .. _n
// (V_1, I_1, theta_1, Omega_1[, q_1], V_2, ...): the number of joints is read from the columns,
// and q is logged for every joint or for none.
//
// The reader streams the file line by line and keeps only the needed columns as doubles; a log
// that breaks a rule is refused with an InputError naming the file, the line and the rule.
//
// A log from another tool (issue 10): a ColumnMap (`--columns t=time_s,I=iq:mA,q=enc:counts/4096`)
// says which of the file's columns is each of fjtune's and in which unit; the values are converted
// to SI as they are read (value = factor × the file's number), and the time rule is applied to the
// converted times with the printed rounding converted alike.
#include <cstddef>
#include <istream>
#include <string>
#include <vector>

namespace fjtune::identification {

// One fjtune column read from a column of another name or unit (--columns).
struct ColumnSource {
  std::string name;     // fjtune's: t, V, I, theta, Omega, q (an arm's V_1, I_2, ...)
  std::string column;   // the file's header name
  std::string unit;     // as written after ':' ("" when none: SI)
  double factor = 1.0;  // SI value = factor × the file's number
};
struct ColumnMap {
  std::vector<ColumnSource> columns;
  bool empty() const { return columns.empty(); }
};

// A unit --columns knows: its name, what it measures (time, voltage, current, angle, speed) and
// its factor to SI; `counts` (an angle) needs counts per revolution, from `counts/N` or the option.
struct UnitInfo {
  const char* name;
  const char* kind;
  double factor;
};
const std::vector<UnitInfo>& known_units();

// Parses `name=column[:unit],...`; counts_per_rev (0: not given) is what a bare `counts` means.
// Refused (InputError naming `option`, the entry and the rule): an unknown fjtune name, a name or
// a file column given twice, a unit unknown or of another kind than the name's (deg for I),
// `counts` without counts per revolution, an empty column name.
ColumnMap parse_columns(const std::string& text, double counts_per_rev, const std::string& option = "--columns");

struct ExperimentLog {
  std::string source;  // file name, for messages
  double t0 = 0.0;     // s, time of the first sample
  double Ts = 0.0;     // s, the sample step (mean over the log)
  int joints = 1;      // 1 for a single joint's log (unsuffixed columns), n for an arm's
  // Sample k of joint j at k * joints + j (a single joint: at k). q empty when not logged.
  std::vector<double> V, I, theta, Omega, q;
  std::vector<ColumnSource> columns;  // the --columns it was read with (empty: fjtune's names, SI)

  std::size_t size() const { return V.size() / static_cast<std::size_t>(joints); }
  bool has_q() const { return !q.empty(); }
  // Joint j's signals as a single joint's log (the same source, t0 and Ts).
  ExperimentLog joint(int j) const;
  // File line of sample k (the header is line 1; blank lines are refused).
  long line_of(std::size_t k) const { return static_cast<long>(k) + 2; }
};

// Fewest samples a log must hold to be identified from.
inline constexpr std::size_t kMinLogSamples = 200;

ExperimentLog read_log(const std::string& path, const ColumnMap& map = {});
ExperimentLog read_log(std::istream& in, const std::string& name, const ColumnMap& map = {});

}  // namespace fjtune::identification

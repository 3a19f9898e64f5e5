#pragma once
// An experiment's log (MODEL.md section 7): CSV with a header row, columns by name in any order,
// extra columns ignored: t (s, strictly increasing, uniform up to the rounding of the printed
// timestamps), V (the voltage applied from this sample to the next), I, theta, Omega, optional q.
//
// The reader streams the file line by line and keeps only the needed columns as doubles; a log
// that breaks a rule is refused with an InputError naming the file, the line and the rule.
#include <cstddef>
#include <istream>
#include <string>
#include <vector>

namespace fjtune::identification {

struct ExperimentLog {
  std::string source;  // file name, for messages
  double t0 = 0.0;     // s, time of the first sample
  double Ts = 0.0;     // s, the sample step (mean over the log)
  std::vector<double> V, I, theta, Omega, q;  // q empty when the log has no q column

  std::size_t size() const { return V.size(); }
  bool has_q() const { return !q.empty(); }
  // File line of sample k (the header is line 1; blank lines are refused).
  long line_of(std::size_t k) const { return static_cast<long>(k) + 2; }
};

// Fewest samples a log must hold to be identified from.
inline constexpr std::size_t kMinLogSamples = 200;

ExperimentLog read_log(const std::string& path);
ExperimentLog read_log(std::istream& in, const std::string& name);

}  // namespace fjtune::identification

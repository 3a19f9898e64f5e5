#pragma once
// An experiment's log (MODEL.md section 7): CSV with a header row, columns by name in any order,
// extra columns ignored: t (s, strictly increasing, uniform up to the rounding of the printed
// timestamps), V (the voltage applied from this sample to the next), I, theta, Omega, optional q.
// An arm's log (MODEL.md section 8) has those columns once per joint, suffixed _1 .. _n
// (V_1, I_1, theta_1, Omega_1[, q_1], V_2, ...): the number of joints is read from the columns,
// and q is logged for every joint or for none.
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
  int joints = 1;      // 1 for a single joint's log (unsuffixed columns), n for an arm's
  // Sample k of joint j at k * joints + j (a single joint: at k). q empty when not logged.
  std::vector<double> V, I, theta, Omega, q;

  std::size_t size() const { return V.size() / static_cast<std::size_t>(joints); }
  bool has_q() const { return !q.empty(); }
  // Joint j's signals as a single joint's log (the same source, t0 and Ts).
  ExperimentLog joint(int j) const;
  // File line of sample k (the header is line 1; blank lines are refused).
  long line_of(std::size_t k) const { return static_cast<long>(k) + 2; }
};

// Fewest samples a log must hold to be identified from.
inline constexpr std::size_t kMinLogSamples = 200;

ExperimentLog read_log(const std::string& path);
ExperimentLog read_log(std::istream& in, const std::string& name);

}  // namespace fjtune::identification

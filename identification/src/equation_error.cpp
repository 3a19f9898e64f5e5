// Options and the equation-error estimate: see include/fjtune/identification/identify.hpp.
//
// Each equation of docs/model.md section 1 is integrated over windows of W samples, which turns the
// derivatives into differences of logged signals and averages the noise (V is held between
// samples, so its integral is exact):
//   winding:  L (I[k+W] - I[k]) + R ∫I + KE (theta[k+W] - theta[k]) = ∫V
//   motor:    Jm (Omega[k+W] - Omega[k]) + f (theta[k+W] - theta[k]) + (K / (eta N)) ∫(theta/N - q) = Kt ∫I
//   link:     J1 (w[k+W] - w[k]) = K ∫(theta/N - q) - m1 g l1 ∫sin q          (w from differences of q)
// Without q the motor equation takes the rigid joint (q = theta/N):
//   (Jm + J1 / (eta N²)) ΔOmega + f Δtheta + (m1 g l1 / (eta N)) ∫sin(theta/N) = Kt ∫I.
// Each is a linear least-squares problem (column-scaled, Householder QR).
#include <fmt/format.h>

#include <Eigen/Dense>
#include <cmath>
#include <optional>
#include <sstream>

#include "fjtune/error.hpp"
#include "fjtune/identification/identify.hpp"

namespace fjtune::identification {

std::string to_string(Loss loss) {
  switch (loss) {
    case Loss::None: return "none";
    case Loss::Huber: return "huber";
    case Loss::Cauchy: return "cauchy";
  }
  return "?";
}

namespace {
double& member(PlantParams<double>& p, std::string_view name) { return p.*kParamInfo[param_index(name)].member; }
}  // namespace

std::array<bool, kParamInfo.size()> IdentifyOptions::default_free() {
  std::array<bool, kParamInfo.size()> free{};
  for (const char* name : {"R", "L", "KE", "Jm", "f", "K", "m1"}) free[param_index(name)] = true;
  return free;
}

namespace {

// The names of a comma-separated --free/--fix list, trimmed of spaces, empty ones skipped.
std::vector<std::string> list_names(const std::string& list) {
  std::vector<std::string> names;
  std::stringstream in(list);
  std::string name;
  while (std::getline(in, name, ',')) {
    const auto b = name.find_first_not_of(' '), e = name.find_last_not_of(' ');
    if (b != std::string::npos) names.push_back(name.substr(b, e - b + 1));
  }
  return names;
}

// Every parameter's name, for the messages: "R, L, Jm, ...".
std::string known_names() {
  std::string known;
  for (const ParamInfo& p : kParamInfo) known += (known.empty() ? "" : ", ") + std::string(p.name);
  return known + ", current_offset, current_gain, current_delay";
}

}  // namespace

std::string take_current_sensor_terms(const std::string& list, CurrentSensorFit& fit) {
  std::string rest;
  for (const std::string& name : list_names(list)) {
    if (name == "current_offset") fit.offset = true;
    else if (name == "current_gain") fit.gain = true;
    else if (name == "current_delay") fit.search_delay = true;
    else rest += (rest.empty() ? "" : ",") + name;
  }
  return rest;
}

std::array<bool, kParamInfo.size()> parse_free_list(const std::string& list, const std::string& option,
                                                    std::array<bool, kParamInfo.size()> base, bool value) {
  for (const std::string& name : list_names(list)) {
    const std::size_t i = param_index(name);
    if (i == kParamInfo.size()) {
      const std::string known = known_names();
      throw InputError(fmt::format("{} {}: unknown parameter '{}' (one of {})", option, list, name, known));
    }
    base[i] = value;
  }
  return base;
}

void IdentifyOptions::validate(const PlantParams<double>& nominal) const {
  validate(std::vector<PlantParams<double>>{nominal});
}

void IdentifyOptions::validate(const std::vector<PlantParams<double>>& nominal) const {
  const int joints = static_cast<int>(nominal.size());
  if (joints < 1 || joints > kMaxIdentifyJoints)
    throw InputError(fmt::format("identify: {} joints; identification is built for 1 to {} joints (kMaxIdentifyJoints)",
                                 joints, kMaxIdentifyJoints));
  if (!joint_free.empty() && static_cast<int>(joint_free.size()) != joints)
    throw InputError(fmt::format("identify: free sets for {} joints, but the model has {}", joint_free.size(), joints));
  bool any = false;
  for (int j = 0; j < joints; ++j) {
    const FreeSet& f = free_of(j);
    for (std::size_t i = 0; i < kParamInfo.size(); ++i) {
      if (!f[i]) continue;
      any = true;
      const std::string name = parameter_name(static_cast<std::size_t>(j) * kParamInfo.size() + i, joints);
      if (kParamInfo[i].has(kShared))
        throw InputError(fmt::format("--free {}: the gear ratio is known exactly (docs/model.md section 3) and is never identified", name));
      if (kParamInfo[i].has(kArmOnly) && joints == 1)
        throw InputError(fmt::format("--free {}: a link length has no effect on a single joint", name));
      if (kParamInfo[i].has(kArmOnly) && j == joints - 1)
        throw InputError(fmt::format("--free {}: the last link's length reaches no further joint and has no effect "
                                     "(docs/model.md section 8)", name));
      const double v = nominal[static_cast<std::size_t>(j)].*kParamInfo[i].member;
      // A parameter that may be 0 is searched from 0 on a linear scale; one that must be > 0 from
      // its nominal value on a log scale (output_error.cpp).
      if (!(v > 0) && !(v == 0 && kParamInfo[i].rule == ParamRule::NonNegative))
        throw InputError(fmt::format("--free {}: its nominal value is {}, and a free parameter must start > 0 "
                                     "(set nominal.{} to a positive guess)", name, v, kParamInfo[i].name));
    }
  }
  if (current.offset || current.gain || current.search_delay) any = true;
  if (current.any() && joints > 1)
    throw InputError("--free current_offset/current_gain/current_delay: the current sensor's terms are identified for a "
                     "single joint only");
  if (current.delay < 0 || current.delay > SensorOptions::kMaxCurrentDelay)
    throw InputError(fmt::format("--current-delay {}: must be in [0, {}] samples", current.delay, SensorOptions::kMaxCurrentDelay));
  if (current.search_delay && (current.max_delay < 1 || current.max_delay > SensorOptions::kMaxCurrentDelay))
    throw InputError(fmt::format("--max-current-delay {}: must be in [1, {}] samples", current.max_delay,
                                 SensorOptions::kMaxCurrentDelay));
  if (!any) throw InputError("--free/--fix: no parameter is left free; there is nothing to identify");
  if (substeps < 0 || substeps > 64) throw InputError(fmt::format("--substeps {}: must be in [0, 64] (0: automatic)", substeps));
  if (segment_samples < 20) throw InputError(fmt::format("--segment {}: a segment needs at least 20 samples", segment_samples));
  if (!(loss_scale > 0)) throw InputError(fmt::format("--loss-scale {}: must be > 0", loss_scale));
  if (windows < 1) throw InputError(fmt::format("--windows {}: must be at least 1", windows));
  if (max_samples < 0 || (max_samples > 0 && max_samples < windows * segment_samples))
    throw InputError(fmt::format("--max-samples {}: must be 0 (the whole log always) or at least --windows x --segment = {} "
                                 "(each window holds at least one segment)", max_samples, windows * segment_samples));
  if (!(adequacy.max_floor_ratio > 0) || adequacy.lags < 1 || !(adequacy.significance > 0 && adequacy.significance < 1))
    throw InputError(fmt::format("the adequacy rule (floor ratio {}, {} lags, significance {}) needs a ratio > 0, at "
                                 "least 1 lag and a significance in (0, 1)",
                                 adequacy.max_floor_ratio, adequacy.lags, adequacy.significance));
  if (max_iterations < 1) throw InputError(fmt::format("--max-iterations {}: must be >= 1", max_iterations));
}

std::string parameter_name(std::size_t index, int joints) {
  const std::string base(kParamInfo[index % kParamInfo.size()].name);
  return joints == 1 ? base : fmt::format("{}_{}", base, index / kParamInfo.size() + 1);
}

std::vector<FreeSet> parse_joint_free_list(const std::string& list, const std::string& option, std::vector<FreeSet> base,
                                           bool value) {
  const int joints = static_cast<int>(base.size());
  for (const std::string& name : list_names(list)) {
    // No parameter name holds '_': "m1_2" is m1 of joint 2.
    const std::size_t underscore = name.rfind('_');
    const std::string bare = underscore == std::string::npos ? name : name.substr(0, underscore);
    const std::size_t i = param_index(bare);
    if (i == kParamInfo.size()) {
      const std::string known = known_names();
      throw InputError(fmt::format("{} {}: unknown parameter '{}' (one of {}{})", option, list, bare, known,
                                   joints > 1 ? fmt::format(", suffixed _1 .. _{} for one joint", joints) : ""));
    }
    if (underscore == std::string::npos) {
      for (FreeSet& f : base) f[i] = value;  // every joint's
      continue;
    }
    const std::string suffix = name.substr(underscore + 1);
    const bool digits = !suffix.empty() && suffix.size() <= 2 && suffix.find_first_not_of("0123456789") == std::string::npos;
    const int j = digits ? std::stoi(suffix) : 0;
    if (joints == 1)
      throw InputError(fmt::format("{} {}: '{}' names a joint, but the model is a single joint (plant.joints = 1): "
                                   "write '{}'", option, list, name, bare));
    if (!digits || j < 1 || j > joints)
      throw InputError(fmt::format("{} {}: '{}' names joint {}, but the arm has {} joints (suffixes _1 .. _{}, "
                                   "docs/model.md section 8)", option, list, name, suffix, joints, joints));
    base[static_cast<std::size_t>(j - 1)][i] = value;
  }
  return base;
}

namespace {

// Least squares A x = b with columns scaled to unit norm; empty when A is rank deficient.
std::optional<Eigen::VectorXd> solve(const Eigen::MatrixXd& A, const Eigen::VectorXd& b) {
  if (A.rows() < 2 * A.cols()) return std::nullopt;
  Eigen::VectorXd scale = A.colwise().norm().transpose();
  for (Eigen::Index j = 0; j < scale.size(); ++j) {
    if (!(scale[j] > 0) || !std::isfinite(scale[j])) return std::nullopt;
  }
  const Eigen::MatrixXd As = A * scale.cwiseInverse().asDiagonal();
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(As);
  qr.setThreshold(1e-9);
  if (qr.rank() < As.cols()) return std::nullopt;
  Eigen::VectorXd x = qr.solve(b).cwiseQuotient(scale);
  if (!x.allFinite()) return std::nullopt;
  return x;
}

// Trapezoidal integral of f over samples [k, k + W].
template <class F>
double integral(F f, std::size_t k, std::size_t W, double Ts) {
  double s = 0.5 * (f(k) + f(k + W));
  for (std::size_t j = k + 1; j < k + W; ++j) s += f(j);
  return s * Ts;
}

}  // namespace

EquationErrorEstimate equation_error(const ExperimentLog& log, const PlantParams<double>& nominal,
                                     const IdentifyOptions& options) {
  EquationErrorEstimate out;
  out.params = nominal;
  const double Ts = log.Ts, N = nominal.N;
  const std::size_t n = log.size();
  auto accept = [&](std::string_view name, double value, const char* equation) {
    const std::size_t i = param_index(name);
    if (!options.free[i]) return;
    const double nom = nominal.*kParamInfo[i].member;
    // A parameter searched from 0 (Coulomb friction) has no scale to compare with: >= 0 will do.
    const bool plausible = nom == 0.0 ? std::isfinite(value) && value >= 0 : value > 0 && value <= 5 * nom && value >= nom / 5;
    if (!plausible) {
      out.notes.push_back(fmt::format("equation error ({}): {} = {:.4g} is implausible against nominal {:.4g}; "
                                      "the fit starts from nominal", equation, name, value, nom));
      return;
    }
    member(out.params, name) = value;
    out.estimated[i] = true;
  };
  const bool kt_tied = !options.free[param_with(kTiedToKE)];

  // Winding: [ΔI, ∫I, Δtheta] [L R KE]' = ∫V (V held: the sum is exact).
  const std::size_t W = 10;
  const std::size_t rows = n > W ? (n - 1) / W : 0;
  {
    Eigen::MatrixXd A(rows, 3);
    Eigen::VectorXd b(rows);
    for (std::size_t r = 0; r < rows; ++r) {
      const std::size_t k = r * W;
      A(r, 0) = log.I[k + W] - log.I[k];
      A(r, 1) = integral([&](std::size_t j) { return log.I[j]; }, k, W, Ts);
      A(r, 2) = log.theta[k + W] - log.theta[k];
      double v = 0;
      for (std::size_t j = k; j < k + W; ++j) v += log.V[j];
      b[r] = v * Ts;
    }
    if (const auto x = solve(A, b)) {
      accept("L", (*x)[0], "winding");
      accept("R", (*x)[1], "winding");
      accept("KE", (*x)[2], "winding");
    } else {
      out.notes.push_back("equation error (winding): the log does not excite R, L and KE separately");
    }
  }
  const double Kt = kt_tied ? out.params.KE : nominal.Kt;
  if (kt_tied) out.params.Kt = out.params.KE;

  // Motor (and link) over longer windows: the mechanical signals are slower.
  const std::size_t Wm = 50;
  const std::size_t mrows = n > Wm + 2 ? (n - 2) / Wm : 0;
  const double gl = kGravity * nominal.l1;
  // With Tc free, the motor equation gets its Coulomb column Tc ∫tanh(Omega/omega_c) (Stribeck's
  // excess, nearly collinear with it over a log, starts from its nominal value).
  const bool coulomb = options.free[param_index("Tc")];
  const int mc = coulomb ? 4 : 3;
  const auto coulomb_integral = [&](std::size_t k) {
    return integral([&](std::size_t j) { return std::tanh(log.Omega[j] / nominal.omega_c); }, k, Wm, Ts);
  };
  if (log.has_q()) {
    Eigen::MatrixXd A(mrows, mc), B(mrows, 2);
    Eigen::VectorXd b(mrows), c(mrows);
    auto stretch = [&](std::size_t j) { return log.theta[j] / N - log.q[j]; };
    auto w = [&](std::size_t j) { return (log.q[j + 1] - log.q[j - 1]) / (2 * Ts); };
    for (std::size_t r = 0; r < mrows; ++r) {
      const std::size_t k = 1 + r * Wm;
      const double s = integral(stretch, k, Wm, Ts);
      A(r, 0) = log.Omega[k + Wm] - log.Omega[k];
      A(r, 1) = log.theta[k + Wm] - log.theta[k];
      A(r, 2) = s;
      if (coulomb) A(r, 3) = coulomb_integral(k);
      b[r] = Kt * integral([&](std::size_t j) { return log.I[j]; }, k, Wm, Ts);
      B(r, 0) = s;
      B(r, 1) = -gl * integral([&](std::size_t j) { return std::sin(log.q[j]); }, k, Wm, Ts);
      c[r] = nominal.J1 * (w(k + Wm) - w(k));
    }
    const auto motor = solve(A, b);
    const auto link = solve(B, c);
    if (motor) {
      accept("Jm", (*motor)[0], "motor");
      accept("f", (*motor)[1], "motor");
      if (coulomb) accept("Tc", (*motor)[3], "motor");
    }
    if (link) {
      accept("K", (*link)[0], "link");
      accept("m1", (*link)[1], "link");
      if (motor) accept("eta", out.params.K / ((*motor)[2] * N), "motor and link");
    }
    if (!motor || !link) out.notes.push_back("equation error (motor, link): the log does not excite them separately");
  } else {
    Eigen::MatrixXd A(mrows, mc);
    Eigen::VectorXd b(mrows);
    for (std::size_t r = 0; r < mrows; ++r) {
      const std::size_t k = r * Wm;
      A(r, 0) = log.Omega[k + Wm] - log.Omega[k];
      A(r, 1) = log.theta[k + Wm] - log.theta[k];
      A(r, 2) = integral([&](std::size_t j) { return std::sin(log.theta[j] / N); }, k, Wm, Ts);
      if (coulomb) A(r, 3) = coulomb_integral(k);
      b[r] = Kt * integral([&](std::size_t j) { return log.I[j]; }, k, Wm, Ts);
    }
    if (const auto x = solve(A, b)) {
      const double eta = nominal.eta;
      accept("Jm", (*x)[0] - nominal.J1 / (eta * N * N), "motor, rigid joint");
      accept("f", (*x)[1], "motor, rigid joint");
      accept("m1", (*x)[2] * eta * N / gl, "motor, rigid joint");
      if (coulomb) accept("Tc", (*x)[3], "motor, rigid joint");
    } else {
      out.notes.push_back("equation error (motor): the log does not excite Jm, f and the load separately");
    }
  }
  return out;
}

}  // namespace fjtune::identification

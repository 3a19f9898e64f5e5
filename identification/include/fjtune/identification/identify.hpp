#pragma once
// Parameter identification from an experiment's log (issue 4).
//
//   log (V, I, theta, Omega[, q]) ──► equation error (Eigen, linear LS on windowed integrals)
//        │                                  │ starting values for the free parameters
//        └──────────────────────────► output error (Ceres): the logged V drives the plant model
//                                     of docs/model.md section 1 (plant_derivative on ceres::Jet, RK4 at
//                                     the log's step), residuals on I, Omega, theta (and q)
//                                     divided by each channel's noise level, multiple shooting
//                                     over segments (segment start states are unknowns, tied by
//                                     continuity residuals) ──► covariance, diagnostics
//
// Parameters are searched as z = log(p / p_nominal), so they stay positive and z's standard
// error is p's relative one. The (eta, K, J1, m1) scaling leaves every logged signal unchanged
// and (Kt, Jm, f, 1/eta) likewise when Kt is free: such sets are reported, not "identified".
//
// An arm (docs/model.md section 8; a log with columns V_1 .. V_n) is the same method over
// ArmPlant<n> (n = 1 .. kMaxIdentifyJoints): one z per joint and parameter (joint j's parameter
// i at j * kParamCount + i, named "R_2", "m1_2"), per-joint channels and encoder offsets, the
// arm's coupled dynamics in every segment. A planar arm's links are seen only through their base
// parameters (e.g. m_1 lc_1 + m_2 a_1, not m_1 and lc_1): free link parameters that the data do
// not separate are reported as combinations by the same covariance analysis. The equation-error
// start is single-joint: an arm's fit starts from the nominal values.
#include <array>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fjtune/identification/log.hpp"
#include "fjtune/params.hpp"
#include "fjtune/sensors.hpp"

namespace fjtune::identification {

enum class Loss { None, Huber, Cauchy };
std::string to_string(Loss loss);

// Joints an arm's identification is compiled for (the residual model is templated on the count).
inline constexpr int kMaxIdentifyJoints = 3;

using FreeSet = std::array<bool, kParamInfo.size()>;

// The verdict on the model (docs/commands.md, "Is the model adequate?"). A fit always finds the
// parameters that explain the log best; whether the model explains the log at all is judged per
// channel from what the fit cannot tune: the residual level against a noise floor estimated from
// the raw log before the fit, and whether the residuals are white.
struct AdequacyRule {
  double max_floor_ratio = 1.5;  // residual RMS / noise floor above this: well above the noise (56 % unexplained)
  int lags = 20;                 // autocorrelation lags 1 .. lags of the whiteness test
  double significance = 0.01;    // of the Ljung-Box test
};

// A channel's noise floor from its raw samples alone (no model): on an encoder's lattice
// (every change a whole number of one step), the rounding error's step / sqrt(12), or more
// when the samples scatter over several steps; otherwise white noise on a smooth signal,
// 1.4826 × the MAD of the second differences / sqrt(6) (the second difference of white noise of
// standard deviation s has standard deviation s sqrt(6)). `method` says which.
struct NoiseFloor {
  double value = 0.0;
  std::string method;
};
NoiseFloor noise_floor(const std::vector<double>& y);

// Normalised autocorrelation of r at lags 1 .. lags (r's mean removed), and the Ljung-Box
// statistic Q = n (n + 2) Σ_k rho_k² / (n - k), chi-square with `lags` degrees of freedom for
// white residuals; white when Q is below the chi-square quantile at 1 - significance.
struct Whiteness {
  std::vector<double> autocorrelation;  // lags 1 .. lags
  double ljung_box = 0.0, threshold = 0.0;
  bool white = true;
};
Whiteness whiteness(const std::vector<double>& r, int lags, double significance);
// The p-quantile of the chi-square distribution with `dof` degrees of freedom (0 < p < 1).
double chi_square_quantile(double p, int dof);

struct ChannelAdequacy {
  NoiseFloor noise_floor;            // estimated from the raw log before the fit
  double floor_ratio = 0.0;          // residual RMS / noise floor
  double unexplained_fraction = 0.0; // of the residual variance, beyond the noise floor: max(0, 1 - floor² / rms²)
  Whiteness whiteness;
  bool adequate = true;              // not (floor_ratio > rule.max_floor_ratio and not white)
};

// One channel's verdict from its noise floor and its residuals (model - measured).
ChannelAdequacy assess_channel(const NoiseFloor& floor, const std::vector<double>& residuals, const AdequacyRule& rule);

// The current sensor's terms of docs/model.md section 9 (I_m = gain I(t - delay Ts) + offset) in
// the fit: the offset and the gain are unknowns when free (from 0 A and 1), the delay a whole
// number of samples, either given or found by search over 0 .. max_delay (one fit each; the
// lowest cost wins). A single joint only.
struct CurrentSensorFit {
  bool offset = false;
  bool gain = false;
  bool search_delay = false;
  int delay = 0;       // the delay when it is not searched, samples
  int max_delay = 5;   // the search's range, samples
  bool any() const { return offset || gain || search_delay || delay != 0; }
};

struct IdentifyOptions {
  // Free parameters, in kParamInfo's order. Default: R, L, KE, Jm, f, K, m1. An arm: every
  // joint's free set, unless joint_free gives them joint by joint.
  std::array<bool, kParamInfo.size()> free = default_free();
  std::vector<FreeSet> joint_free;  // an arm's free sets, base outwards (--free R_1,K_2); empty: `free` each
  long segment_samples = 500;      // samples per shooting segment (at least 20)
  Loss loss = Loss::None;          // robust loss on each sample's residual, against outliers
  double loss_scale = 3.0;         // where the robust loss bends, in noise standard deviations
  int max_iterations = 200;        // Levenberg-Marquardt iterations per pass
  bool encoder_offsets = true;     // estimate constant zero offsets of theta and q (nuisance; absorbs
                                   // an encoder's mean rounding error, step / 2 when it truncates)
  bool equation_error_start = true;  // start the output-error fit from the equation-error values
  double continuity_weight = 100.0;  // weight of a segment-joint gap, per noise standard deviation
  AdequacyRule adequacy;             // the thresholds of the verdict on the model
  CurrentSensorFit current;          // the current sensor's gain, offset and delay (default: ideal)
  // RK4 steps per log sample in the fit's model (1: the log's step). A free Coulomb or Stribeck
  // term is stiff inside its smoothing band (slope (Tc + Tst) / omega_c against Jm): 0 chooses
  // 4 when one is free, else 1.
  int substeps = 0;
  // Long logs (docs/commands.md, "Long logs"): a log of more than max_samples rows is fit on
  // `windows` windows of equal length spread evenly over it (max_samples rows together), each
  // window its own chain of shooting segments from its own start state; 0: always the whole log.
  long max_samples = 200000;
  int windows = 20;
  std::function<bool()> should_stop;  // polled every iteration (Ctrl-C): the fit ends as USER_FAILURE
  // Called after every Levenberg-Marquardt iteration with the pass (0, 1, ...), the iteration
  // within it and the cost, for a progress line.
  std::function<void(int, int, double)> on_iteration;

  static std::array<bool, kParamInfo.size()> default_free();
  // Refuses (InputError) what cannot be identified: N free, a free parameter whose nominal
  // value is 0 unless its rule allows 0 (then it is searched from 0 on a linear scale), no free
  // parameter, a segment shorter than 20 samples, a bad loss scale, current-sensor terms on an
  // arm or a delay outside [0, SensorOptions::kMaxCurrentDelay], max_samples below 0 or under
  // windows × segment_samples, windows below 1.
  void validate(const PlantParams<double>& nominal) const;
  // The same for a chain of nominal.size() joints; also refuses the last link's length a_n
  // (it reaches no further joint) and more joints than kMaxIdentifyJoints.
  void validate(const std::vector<PlantParams<double>>& nominal) const;
  // Joint j's free set.
  const FreeSet& free_of(int j) const { return joint_free.empty() ? free : joint_free[static_cast<std::size_t>(j)]; }
};

// Removes the current sensor's names (current_offset, current_gain, current_delay) from a
// `--free` list and sets them in `fit` (current_delay: search over 0 .. fit.max_delay); what is
// left is the plant parameters' list.
std::string take_current_sensor_terms(const std::string& list, CurrentSensorFit& fit);

// `--free R,L,KE` / `--fix K`: parameter names from kParamInfo; InputError naming the bad one.
std::array<bool, kParamInfo.size()> parse_free_list(const std::string& list, const std::string& option,
                                                    std::array<bool, kParamInfo.size()> base, bool value);
// The same for a chain of base.size() joints: `R_2` is joint 2's R, a bare `R` every joint's;
// InputError for a joint the chain does not have (`R_3` on 2 joints) or a suffix on a single joint.
std::vector<FreeSet> parse_joint_free_list(const std::string& list, const std::string& option,
                                           std::vector<FreeSet> base, bool value);

// The name of parameter `index` (joint index / kParamCount's parameter index % kParamCount):
// "R" for a single joint, "R_2" for joint 2's of an arm (docs/model.md section 8).
std::string parameter_name(std::size_t index, int joints);

struct ParameterEstimate {
  double initial = 0.0;          // the nominal value the search started from
  double equation_error = 0.0;   // the equation-error estimate (= initial when not estimated)
  double value = 0.0;            // identified (= initial for a fixed parameter)
  double std_error = 0.0;        // NaN when the data do not determine it; 0 when fixed
  bool free = false;
  bool determined = true;        // false: in a direction the data cannot see (see warnings)
};

struct ChannelFit {
  std::string name;       // I, Omega, theta, q
  int log = 0;            // which log it is of (--log A --log B: 0, 1, ...)
  std::string log_label;  // "" for a single log, else the log's file (for messages)
  double noise_std = 0;   // the noise level the residuals were divided by
  double rms = 0;         // RMS of (simulated - measured)
  double nrmse = 0;       // rms / standard deviation of the measured signal
  double autocorrelation = 0;  // lag-1 autocorrelation of the residuals
  ChannelAdequacy adequacy;
};

struct SolverReport {
  int iterations = 0;        // Levenberg-Marquardt iterations, both passes
  std::string termination;   // CONVERGENCE, NO_CONVERGENCE, FAILURE, USER_FAILURE
  std::string message;
  bool converged = false;
  double time_s = 0.0;
  double initial_cost = 0.0, final_cost = 0.0;
  long residuals = 0, unknowns = 0, segments = 0;
};

// The current sensor as identified (docs/model.md section 9); the ideal sensor when not fitted.
struct CurrentSensorEstimate {
  bool fitted = false;               // any term was free or given
  bool offset_free = false, gain_free = false, delay_searched = false;
  double offset = 0.0, offset_std_error = 0.0;  // A
  double gain = 1.0, gain_std_error = 0.0;
  int delay = 0;                     // samples
  std::vector<double> delay_costs;   // the search's final cost per delay 0 .. max_delay
};

// Validation on held-out data (--validate, validate_model below): the identified model driven by
// another log's V, open loop from its first sample, the start state and encoder offsets estimated
// (parameters fixed) on the first segment (options.segment_samples samples) as the fit estimates
// a segment's. Per channel: NRMSE (rms / std of the measured) and fit % = 100 (1 - ||y - yhat|| /
// ||y - mean y||).
struct ValidationChannel {
  std::string name;
  double rms = 0.0, nrmse = 0.0, fit_percent = 0.0;
};
struct Validation {
  std::string source;
  std::size_t samples = 0;
  double Ts = 0.0, t0 = 0.0;
  int joints = 1;
  bool finite = true;  // false: the model's signals left the finite numbers (reported, not thrown)
  std::vector<ValidationChannel> channels;
  std::vector<double> I_sim, Omega_sim, theta_sim, q_sim;  // laid out as the log's
  std::vector<double> V, I, Omega, theta, q;               // the held-out log's, for validation.csv
};
struct IdentifyResult {
  int joints = 1;
  PlantParams<double> identified;               // the single joint's (an arm: joint 1's)
  std::vector<PlantParams<double>> identified_joints;  // every joint's, base outwards
  std::vector<ParameterEstimate> parameters;    // joint j's parameter i at j * kParamCount + i
  std::vector<int> free_index;     // indices into `parameters` of the free parameters
  Eigen::MatrixXd correlation;     // among the free parameters (NaN rows where undetermined)
  std::string covariance_method;   // "ceres::Covariance (SPARSE_QR)" or the Eigen fallback
  double condition_number = 0.0;   // of the scaled marginal information of the free parameters
  double se_inflation = 1.0;       // factor on the standard errors for correlated residuals
  double theta_offset = 0.0, q_offset = 0.0;  // rad, measured minus model (encoder zero offsets)
  std::vector<double> theta_offsets, q_offsets;  // every joint's (the first: theta_offset, q_offset)
  CurrentSensorEstimate current_sensor;
  int substeps = 1;  // RK4 steps per sample the fit's model used
  bool equation_error_start = false;  // the fit started from the equation-error values (else nominal)
  std::vector<ChannelFit> fit;
  SolverReport solver;
  std::vector<std::string> warnings;
  // The verdict: adequate when every channel is (ChannelAdequacy). When not, the standard
  // errors (which take the model as true and its residuals as the noise) are not honest, and
  // `inadequacy` says why (channel, numbers) and what to try, a line each.
  AdequacyRule adequacy_rule;
  // The fit was stopped (IdentifyOptions::should_stop): the values are where it stopped, with no
  // standard errors and no verdict (adequate and inadequacy say nothing then).
  bool interrupted = false;
  bool adequate = true;
  bool standard_errors_honest = true;
  std::vector<std::string> inadequacy;
  // The model's signals over the log (segment by segment), for the fit plot; an arm's laid out
  // as the log's (sample k of joint j at k * joints + j). Over the fitted windows of the log
  // (the whole log unless it is longer than max_samples), concatenated: the first log's.
  std::vector<double> I_sim, Omega_sim, theta_sim, q_sim;
  // Every log of the fit (one, or --log A --log B): what of it was fit, its nuisance parameters
  // and its model signals (as above).
  struct FittedLog {
    std::string source;
    std::size_t samples = 0;
    double Ts = 0.0, t0 = 0.0;
    std::vector<long> window_begin, window_count;  // the samples fit, [begin, begin + count)
    std::vector<double> theta_offsets, q_offsets;  // per joint
    std::vector<double> I_sim, Omega_sim, theta_sim, q_sim;
    bool windowed() const { return window_begin.size() != 1 || window_begin[0] != 0 || window_count[0] != static_cast<long>(samples); }
  };
  std::vector<FittedLog> logs;
  std::vector<Validation> validation;  // --validate LOG: filled by the caller (validate_model)
};

// Fills result.adequate, standard_errors_honest and inadequacy from the channels' adequacy
// (identify() calls it; Ts: the log's step, for the advice).
void judge_model(IdentifyResult& result, double Ts);

// The equation-error estimate alone: L, R, KE from the winding equation, then Jm, f and the
// load terms from the motor (and, with q, the link) equation. Values it could not estimate, or
// found unphysical (not > 0, or off nominal by more than a factor 5), stay nominal, with a note.
struct EquationErrorEstimate {
  PlantParams<double> params;
  std::array<bool, kParamInfo.size()> estimated{};
  std::vector<std::string> notes;
};
EquationErrorEstimate equation_error(const ExperimentLog& log, const PlantParams<double>& nominal,
                                     const IdentifyOptions& options);

// Runs the whole method. Never throws for data that cannot be fitted (the report says so);
// throws InputError for options that do not validate.
IdentifyResult identify(const ExperimentLog& log, const PlantParams<double>& nominal, const IdentifyOptions& options);
// An arm's log (log.joints joints, nominal one set per joint; a single joint: the same as above).
IdentifyResult identify(const ExperimentLog& log, const std::vector<PlantParams<double>>& nominal,
                        const IdentifyOptions& options);

// Several logs of the same plant (and joint count) in one fit: shared parameters; each log its
// own shooting segments and start states, encoder offsets and noise levels; one covariance. The
// equation-error start is the first log's.
IdentifyResult identify(const std::vector<const ExperimentLog*>& logs, const std::vector<PlantParams<double>>& nominal,
                        const IdentifyOptions& options);

// The validation of `model` (every joint's parameters) on a held-out log.
// `sensor` and `substeps`: the identified current sensor and the fit's RK4 steps per sample
// (IdentifyResult::current_sensor, ::substeps), so that the model validated is the one identified.
Validation validate_model(const ExperimentLog& log, const std::vector<PlantParams<double>>& model, const IdentifyOptions& options,
                          const CurrentSensorEstimate& sensor = {}, int substeps = 1);
// fit % of a measured signal y and its model yhat (100 when both are constant and equal).
double fit_percent(const std::vector<double>& y, const std::vector<double>& yhat);

// For tests: the weighted output-error residuals of one segment [begin, begin + count) and
// their Jacobian with respect to z (kParamCount columns; the current sensor ideal) by ceres::Jet,
// at parameters z and start state x0.
struct SegmentJacobian {
  Eigen::VectorXd residuals;
  Eigen::MatrixXd d_z;   // residuals x kParamCount
  Eigen::MatrixXd d_x0;  // residuals x 5
};
SegmentJacobian segment_jacobian(const ExperimentLog& log, const PlantParams<double>& nominal,
                                 const IdentifyOptions& options, long begin, long count,
                                 const std::array<double, kParamInfo.size()>& z, const Eigen::Matrix<double, 5, 1>& x0);

}  // namespace fjtune::identification

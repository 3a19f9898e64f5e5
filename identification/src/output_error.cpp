// The output-error fit (Ceres) and its statistics: see include/fjtune/identification/identify.hpp.
// All of the Ceres code of the project is in this one translation unit (it is slow to compile).
//
// Unknowns: z (kParamCount a joint, then the current sensor's offset and gain a joint; the fixed
// ones held by a SubsetManifold) and the start state of each shooting segment (5 a joint). A
// parameter whose nominal value is > 0 is searched as z = log(p / p_nominal) (z's standard error
// is p's relative one); one whose nominal value is 0 (Coulomb friction, a sensor offset) as
// z = p / scale, with a scale of its unit (kZeroScale), since no multiple of 0 reaches it. Everything is templated on the
// chain length NJ (ArmPlant<NJ>, docs/model.md section 8); the single joint is NJ = 1, number for number. A segment's residual block simulates the
// plant from its start state with the logged V (RK4 at the log's step, zero-order hold) and
// returns, per sample, (model - measured) / noise for I, Omega, theta (and q), then the gap
// between its end state and the next segment's start state, per state scale, times a weight.
//
// Statistics: the Jacobian J at the solution gives H = JᵀJ; the free parameters' covariance is
// the z-block of H⁻¹ (ceres::Covariance, cross-checked by an Eigen sparse factorisation)
// scaled by the residual variance s² of the data residuals. Correlated residuals (an encoder's
// quantisation error, a filtered speed) carry less information than white ones: per channel c,
// with lag-1 autocorrelation rho_c, H⁻¹ (Σ_c g_c H_c) H⁻¹ with g_c = (1 + rho_c) / (1 - rho_c)
// is the sandwich estimate; each standard error is inflated by its ratio to the plain one.
#include <fmt/format.h>

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <thread>
#include <tuple>
#include <utility>

#include <ceres/ceres.h>
#include <ceres/covariance.h>
#include <ceres/manifold.h>

#include "fjtune/error.hpp"
#include "fjtune/identification/identify.hpp"
#include "fjtune/plant.hpp"

namespace fjtune::identification {
namespace {

constexpr int kP = static_cast<int>(kParamInfo.size());

// The members of PlantParams<T> in kParamInfo's order (the one table of params.hpp).
template <typename T>
constexpr const auto& members() {
  return kParamMembers<T>;
}
constexpr std::size_t kKt = param_with(kTiedToKE), kKE = param_index("KE");

inline double scalar(double v) { return v; }
template <typename J>
double scalar(const J& j) { return j.a; }

enum Channel : int { kChI = 0, kChOmega = 1, kChTheta = 2, kChQ = 3 };

// The current sensor's unknowns of joint j, after every joint's plant parameters:
// z[kP NJ + 2 j] = current_offset / kCurrentOffsetScale, z[kP NJ + 2 j + 1] = log(current_gain).
constexpr int kSensorZ = 2;
constexpr double kCurrentOffsetScale = 0.01;  // A

// The scale of a parameter searched from a nominal value of 0 (z = p / scale), by its unit.
double zero_scale(std::size_t i) {
  const std::string_view unit = kParamInfo[i].unit;
  if (unit == "N m") return 1e-3;              // Tc, Tst
  if (unit == "N m s/rad") return 1e-3;        // f, Ds, b1
  if (unit == "m" || unit == "kg") return 0.1;  // l1, a, m1
  if (unit == "V s/rad") return 1e-2;          // KE
  return 1.0;
}
constexpr std::array<const char*, 4> kChannelNames{"I", "Omega", "theta", "q"};

template <int NJ, typename T>
using StateOf = typename ArmPlant<NJ>::template State<T>;
template <int NJ, typename T>
using ParamsOf = typename ArmPlant<NJ>::template Params<T>;

// RK4 over one sample at constant V, on any scalar.
template <int NJ, typename T>
void rk4(StateOf<NJ, T>& x, const typename ArmPlant<NJ>::template Input<T>& u, double h, const ParamsOf<NJ, T>& p) {
  using S = StateOf<NJ, T>;
  using Plant = ArmPlant<NJ>;
  const S k1 = Plant::template derivative<T>(x, u, p);
  const S k2 = Plant::template derivative<T>(S(x + (0.5 * h) * k1), u, p);
  const S k3 = Plant::template derivative<T>(S(x + (0.5 * h) * k2), u, p);
  const S k4 = Plant::template derivative<T>(S(x + h * k3), u, p);
  x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

// What every segment's residual block reads: the log, the nominal set, the weights. Joint j's
// parameter i is z[j * kP + i]; its channel c is at 4 j + c; its encoder offsets are
// offsets[2 j] (theta) and offsets[2 j + 1] (q).
template <int NJ>
struct Model {
  using Plant = ArmPlant<NJ>;
  static constexpr int kStates = Plant::kStates;
  static constexpr int kPlantZ = kP * NJ;
  static constexpr int kZ = kPlantZ + kSensorZ * NJ;
  static constexpr int kOffsets = 2 * NJ;
  const ExperimentLog* log = nullptr;
  ParamsOf<NJ, double> nominal;
  std::array<double, kPlantZ> zero_scale{};  // > 0: z = p / scale (nominal 0); 0: z = log(p / nominal)
  std::array<bool, NJ> kt_tied{};  // Kt = KE, per joint
  int substeps = 1;       // RK4 steps per sample (more for a stiff smoothed Coulomb term)
  int current_delay = 0;  // samples: the current residual compares I(t_k - delay Ts) with I_m(t_k)
  int current_skip = 0;   // the first samples of a segment without a current residual (>= delay)
  bool use_q = false;
  int channels = 3;  // per joint
  std::array<double, 4 * NJ> inv_sigma{};        // per joint and channel
  std::array<double, kStates> inv_state_scale{};  // per state, for the continuity gaps
  double continuity_weight = 100.0;
  Loss loss = Loss::None;
  double loss_c = 3.0;
  const std::function<bool()>* should_stop = nullptr;  // Ctrl-C: every evaluation then fails at once

  template <typename T>
  ParamsOf<NJ, T> params(const T* z) const {
    ParamsOf<NJ, T> all;
    for (int j = 0; j < NJ; ++j) {
      const PlantParams<double>& nom = nominal[static_cast<std::size_t>(j)];
      PlantParams<T>& p = all[static_cast<std::size_t>(j)];
      p = nom.cast<T>();
      const auto m = members<T>();
      for (int i = 0; i < kP; ++i) {
        using std::exp;
        const double scale = zero_scale[static_cast<std::size_t>(j * kP + i)];
        p.*m[i] = scale > 0 ? T(scale) * z[j * kP + i] : T(nom.*members<double>()[i]) * exp(z[j * kP + i]);
      }
      if (kt_tied[static_cast<std::size_t>(j)]) p.Kt = p.KE;
    }
    return all;
  }
  // The value in z coordinates of parameter i of joint j (the inverse of params()).
  double coordinate(int j, int i, double value) const {
    const double scale = zero_scale[static_cast<std::size_t>(j * kP + i)];
    return scale > 0 ? value / scale : std::log(value / (nominal[static_cast<std::size_t>(j)].*members<double>()[i]));
  }
  // The current sensor of joint j: the measured current for a true one.
  template <typename T>
  T measured_current(const T* z, int j, const T& I) const {
    using std::exp;
    return exp(z[kPlantZ + kSensorZ * j + 1]) * I + T(kCurrentOffsetScale) * z[kPlantZ + kSensorZ * j];
  }

  // sqrt(rho(r²)) sign(r): least squares on this is the robust loss rho on r.
  template <typename T>
  T robust(const T& r) const {
    using std::abs;
    using std::log;
    using std::sqrt;
    const double a = std::abs(scalar(r));
    if (loss == Loss::None || a <= (loss == Loss::Huber ? loss_c : 1e-8 * loss_c)) return r;
    const T sign = r < T(0) ? T(-1) : T(1);
    if (loss == Loss::Huber) return sign * sqrt(T(2.0 * loss_c) * abs(r) - T(loss_c * loss_c));
    return sign * T(loss_c) * sqrt(log(T(1) + r * r / T(loss_c * loss_c)));
  }

  long residual_count(long count, bool continuity) const { return count * channels * NJ + (continuity ? kStates : 0); }

  // The residuals of samples [begin, begin + count) from start state x0; with x_next, the gap
  // between the state at begin + count and x_next. `trace`, when given, gets the model's states.
  template <typename T>
  void evaluate(const T* z, const T* offsets, const T* x0, const T* x_next, long begin, long count, T* r,
                std::vector<StateOf<NJ, double>>* trace = nullptr) const {
    const ParamsOf<NJ, T> p = params(z);
    StateOf<NJ, T> x;
    for (int i = 0; i < kStates; ++i) x[i] = x0[i];
    const double h = log->Ts;
    T* out = r;
    typename Plant::template Input<T> u;
    // The model's currents of the last current_delay + 1 samples (ring), for a delayed sensor.
    constexpr int kRing = SensorOptions::kMaxCurrentDelay + 1;
    std::array<std::array<T, NJ>, kRing> I_past;
    for (long k = begin; k < begin + count; ++k) {
      if (trace) {
        StateOf<NJ, double> xd;
        for (int i = 0; i < kStates; ++i) xd[i] = scalar(x[i]);
        trace->push_back(xd);
      }
      const long local = k - begin;
      if (current_delay > 0)
        for (int j = 0; j < NJ; ++j) I_past[static_cast<std::size_t>(local % kRing)][static_cast<std::size_t>(j)] = x[Plant::index(kI, j)];
      for (int j = 0; j < NJ; ++j) {
        const std::size_t at = static_cast<std::size_t>(k * NJ + j);
        const double* w = &inv_sigma[static_cast<std::size_t>(4 * j)];
        if (local < current_skip) {
          *out++ = T(0.0);
        } else {
          const T& I = current_delay > 0 ? I_past[static_cast<std::size_t>((local - current_delay) % kRing)][static_cast<std::size_t>(j)]
                                         : x[Plant::index(kI, j)];
          *out++ = robust(T((measured_current(z, j, I) - log->I[at]) * w[kChI]));
        }
        *out++ = robust(T((x[Plant::index(kOmega, j)] - log->Omega[at]) * w[kChOmega]));
        *out++ = robust(T((x[Plant::index(kTheta, j)] + offsets[2 * j] - log->theta[at]) * w[kChTheta]));
        if (use_q) *out++ = robust(T((x[Plant::index(kQ, j)] + offsets[2 * j + 1] - log->q[at]) * w[kChQ]));
      }
      if (k + 1 < begin + count || x_next) {
        for (int j = 0; j < NJ; ++j) u[j] = T(log->V[static_cast<std::size_t>(k * NJ + j)]);
        for (int i = 0; i < substeps; ++i) rk4<NJ, T>(x, u, h / substeps, p);
      }
    }
    if (x_next)
      for (int i = 0; i < kStates; ++i) *out++ = (x[i] - x_next[i]) * (inv_state_scale[i] * continuity_weight);
  }
};

template <int NJ>
struct SegmentCost {
  const Model<NJ>* model;
  long begin, count;
  template <typename T>
  bool operator()(const T* z, const T* offsets, const T* x0, const T* x_next, T* r) const {
    if (model->should_stop && *model->should_stop && (*model->should_stop)()) return false;
    model->evaluate(z, offsets, x0, x_next, begin, count, r);
    return true;
  }
  template <typename T>
  bool operator()(const T* z, const T* offsets, const T* x0, T* r) const {
    if (model->should_stop && *model->should_stop && (*model->should_stop)()) return false;
    model->evaluate(z, offsets, x0, static_cast<const T*>(nullptr), begin, count, r);
    return true;
  }
};

// Robust noise level of a channel: the MAD of second differences (white noise of std s gives
// second differences of std s sqrt(6)), floored so that a clean or constant log still weighs.
double noise_from_differences(const std::vector<double>& y) {
  std::vector<double> d;
  d.reserve(y.size());
  for (std::size_t k = 1; k + 1 < y.size(); ++k) d.push_back(std::abs(y[k + 1] - 2 * y[k] + y[k - 1]));
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  const double white = 1.4826 * d[d.size() / 2] / std::sqrt(6.0);
  // A quantised signal that moves slowly has mostly zero second differences: its error is then
  // at least the step's uniform rounding error, step / sqrt(12), the step being the smallest change.
  double step = std::numeric_limits<double>::infinity();
  for (std::size_t k = 1; k < y.size(); ++k) {
    const double change = std::abs(y[k] - y[k - 1]);
    if (change > 0) step = std::min(step, change);
  }
  return std::isfinite(step) ? std::max(white, step / std::sqrt(12.0)) : white;
}

double rms_of(const std::vector<double>& y) {
  double s = 0;
  for (double v : y) s += v * v;
  return std::sqrt(s / std::max<std::size_t>(1, y.size()));
}

// 1.4826 × the median absolute deviation: a noise level that outliers do not inflate.
double mad_scale(std::vector<double> r) {
  if (r.empty()) return 0.0;
  auto mid = r.begin() + r.size() / 2;
  std::nth_element(r.begin(), mid, r.end());
  const double median = *mid;
  for (double& v : r) v = std::abs(v - median);
  std::nth_element(r.begin(), mid, r.end());
  return 1.4826 * *mid;
}

double floor_sigma(double sigma, double signal_rms) {
  const double floor = std::max(1e-9 * signal_rms, 1e-12);
  return std::isfinite(sigma) && sigma > floor ? sigma : floor;
}

// The shooting segments of a log's fitted windows: [begin, begin + count) each, segment s's end
// tied to segment s + 1's start by continuity residuals when both are of the same window.
struct Segments {
  std::vector<long> begin, count;
  std::vector<bool> tied;
};
Segments make_segments(const std::vector<long>& window_begin, const std::vector<long>& window_count, long M) {
  Segments s;
  for (std::size_t w = 0; w < window_begin.size(); ++w) {
    const long n = window_count[w], S = std::max(1L, n / M);
    for (long i = 0; i < S; ++i) {
      s.begin.push_back(window_begin[w] + i * M);
      s.count.push_back(i + 1 < S ? M : n - i * M);
      s.tied.push_back(i + 1 < S);
    }
  }
  return s;
}

// The windows of a log that are fit (docs/commands.md, "Long logs"): the whole log, or, when it
// is longer than max_samples, `windows` windows of max_samples / windows samples spread evenly
// from its first row to its last.
std::pair<std::vector<long>, std::vector<long>> fitted_windows(long n, const IdentifyOptions& options) {
  if (options.max_samples <= 0 || n <= options.max_samples) return {{0L}, {n}};
  const long W = options.windows, length = options.max_samples / W;
  std::vector<long> begin, count;
  for (long w = 0; w < W; ++w) {
    begin.push_back(W == 1 ? 0 : static_cast<long>(std::llround(static_cast<double>(w) * static_cast<double>(n - length) / static_cast<double>(W - 1))));
    count.push_back(length);
  }
  return {begin, count};
}

// A segment's start state from the measurements (q, w estimated when not logged: each spring
// holding the arm's gravity at the rigid-joint estimate theta / N).
template <int NJ>
StateOf<NJ, double> measured_state(const ExperimentLog& log, const ParamsOf<NJ, double>& p, long k) {
  using Plant = ArmPlant<NJ>;
  StateOf<NJ, double> x;
  const long n = static_cast<long>(log.size());
  const long a = std::max(0L, k - 5), b = std::min(n - 1, k + 5);
  const auto at = [](long sample, int j) { return static_cast<std::size_t>(sample * NJ + j); };
  typename Plant::template Vec<double> q_hat, G = Plant::template Vec<double>::Zero();
  if (!log.has_q()) {
    for (int j = 0; j < NJ; ++j) q_hat[j] = log.theta[at(k, j)] / p[static_cast<std::size_t>(j)].N;
    G = Plant::template gravity<double>(p, q_hat);
  }
  for (int j = 0; j < NJ; ++j) {
    const PlantParams<double>& pj = p[static_cast<std::size_t>(j)];
    if (log.has_q()) {
      x[Plant::index(kQ, j)] = log.q[at(k, j)];
      x[Plant::index(kW, j)] = b > a ? (log.q[at(b, j)] - log.q[at(a, j)]) / ((b - a) * log.Ts) : 0.0;
    } else {
      x[Plant::index(kQ, j)] = q_hat[j] - G[j] / pj.K;
      x[Plant::index(kW, j)] = log.Omega[at(k, j)] / pj.N;
    }
    x[Plant::index(kTheta, j)] = log.theta[at(k, j)];
    x[Plant::index(kOmega, j)] = log.Omega[at(k, j)];
    x[Plant::index(kI, j)] = log.I[at(k, j)];
  }
  return x;
}

// Joint j's samples of one of the log's signals.
std::vector<double> joint_signal(const ExperimentLog& log, const std::vector<double>& all, int j) {
  if (log.joints == 1) return all;
  std::vector<double> out;
  out.reserve(log.size());
  for (std::size_t k = 0; k < log.size(); ++k) out.push_back(all[k * static_cast<std::size_t>(log.joints) + static_cast<std::size_t>(j)]);
  return out;
}

std::string termination_name(ceres::TerminationType t) {
  switch (t) {
    case ceres::CONVERGENCE: return "CONVERGENCE";
    case ceres::NO_CONVERGENCE: return "NO_CONVERGENCE";
    case ceres::FAILURE: return "FAILURE";
    case ceres::USER_SUCCESS: return "USER_SUCCESS";
    case ceres::USER_FAILURE: return "USER_FAILURE";
  }
  return "?";
}

ceres::SparseLinearAlgebraLibraryType sparse_library() {
  return ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) ? ceres::SUITE_SPARSE
                                                                                : ceres::EIGEN_SPARSE;
}


struct ProgressCallback : ceres::IterationCallback {
  ProgressCallback(std::function<void(int, int, double)> f, int pass) : on_iteration(std::move(f)), pass(pass) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (on_iteration) on_iteration(pass, s.iteration, s.cost);
    return ceres::SOLVER_CONTINUE;
  }
  std::function<void(int, int, double)> on_iteration;
  int pass;
};

struct StopCallback : ceres::IterationCallback {
  explicit StopCallback(std::function<bool()> f) : should_stop(std::move(f)) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    return should_stop && should_stop() ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }
  std::function<bool()> should_stop;
};

// The whole problem: the model, the unknowns and Ceres's view of them. One part per log (--log A
// --log B), each with its own model of the log (its channels' weights), shooting segments, start
// states and encoder offsets; the parameters z are shared.
template <int NJ>
class Fit {
 public:
  using M = Model<NJ>;
  using Plant = ArmPlant<NJ>;
  static constexpr int kStates = M::kStates, kZ = M::kZ, kOffsets = M::kOffsets;

  struct Part {
    const ExperimentLog* log = nullptr;
    M model;
    Segments segments;
    std::vector<long> window_begin, window_count;
    std::vector<StateOf<NJ, double>> states;
    std::array<double, kOffsets> offsets{};  // encoder zero offsets of theta and q per joint, rad (nuisance)
    std::array<double, 4 * NJ> signal_rms{}, sigma{};
  };

  Fit(const ExperimentLog& log, const ParamsOf<NJ, double>& nominal, const IdentifyOptions& options)
      : Fit(std::vector<const ExperimentLog*>{&log}, nominal, options) {}

  Fit(const std::vector<const ExperimentLog*>& logs, const ParamsOf<NJ, double>& nominal, const IdentifyOptions& options)
      : options_(options) {
    for (int j = 0; j < NJ; ++j) {
      const FreeSet& f = options.free_of(j);
      for (int i = 0; i < kP; ++i) free_[static_cast<std::size_t>(j * kP + i)] = f[static_cast<std::size_t>(i)];
      free_[static_cast<std::size_t>(M::kPlantZ + kSensorZ * j)] = options.current.offset;
      free_[static_cast<std::size_t>(M::kPlantZ + kSensorZ * j + 1)] = options.current.gain;
    }
    bool coulomb_free = false;
    for (int j = 0; j < NJ; ++j)
      coulomb_free = coulomb_free || options.free_of(j)[param_index("Tc")] || options.free_of(j)[param_index("Tst")];
    z_.fill(0.0);
    for (const ExperimentLog* log : logs) {
      auto part = std::make_unique<Part>();
      part->log = log;
      std::tie(part->window_begin, part->window_count) = fitted_windows(static_cast<long>(log->size()), options);
      part->segments = make_segments(part->window_begin, part->window_count, options.segment_samples);
      M& model = part->model;
      model.log = log;
      model.nominal = nominal;
      for (int j = 0; j < NJ; ++j) {
        model.kt_tied[static_cast<std::size_t>(j)] = !options.free_of(j)[kKt];
        for (int i = 0; i < kP; ++i) {
          const auto at = static_cast<std::size_t>(j * kP + i);
          if (free_[at] && nominal[static_cast<std::size_t>(j)].*members<double>()[i] == 0.0)
            model.zero_scale[at] = zero_scale(static_cast<std::size_t>(i));
        }
      }
      model.current_delay = options.current.delay;
      model.current_skip = options.current.search_delay ? options.current.max_delay : options.current.delay;
      model.substeps = options.substeps > 0 ? options.substeps : coulomb_free ? 4 : 1;
      model.use_q = log->has_q();
      model.channels = model.use_q ? 4 : 3;
      model.continuity_weight = options.continuity_weight;
      model.loss = options.loss;
      model.loss_c = options.loss_scale;
      model.should_stop = &options_.should_stop;
      for (std::size_t s = 0; s < part->segments.begin.size(); ++s)
        part->states.push_back(measured_state<NJ>(*log, nominal, part->segments.begin[s]));
      std::array<double, 4 * NJ> noise{};
      for (int j = 0; j < NJ; ++j) {
        const std::size_t c0 = static_cast<std::size_t>(4 * j);
        const std::array<const std::vector<double>*, 4> all{&log->I, &log->Omega, &log->theta, &log->q};
        for (int c = 0; c < 4; ++c) {
          const bool used = c < model.channels;
          const std::vector<double> y = used ? joint_signal(*log, *all[static_cast<std::size_t>(c)], j) : std::vector<double>{};
          part->signal_rms[c0 + static_cast<std::size_t>(c)] = used ? rms_of(y) : 0.0;
          noise[c0 + static_cast<std::size_t>(c)] = used ? noise_from_differences(y) : 1.0;
        }
      }
      parts_.push_back(std::move(part));
      set_noise(parts_.size() - 1, noise);
    }
    build();
  }

  void set_start(const ParamsOf<NJ, double>& start) {
    const auto m = members<double>();
    const M& model_ = parts_.front()->model;
    for (int j = 0; j < NJ; ++j)
      for (int i = 0; i < kP; ++i)
        if (free_[static_cast<std::size_t>(j * kP + i)])
          z_[static_cast<std::size_t>(j * kP + i)] = model_.coordinate(j, i, start[static_cast<std::size_t>(j)].*m[i]);
    for (auto& part : parts_)
      for (std::size_t s = 0; s < part->states.size(); ++s)
        part->states[s] = measured_state<NJ>(*part->log, start, part->segments.begin[s]);
  }

  // Part p's channel weights (each channel's noise level) and the continuity gaps' state scales.
  void set_noise(std::size_t p, std::array<double, 4 * NJ> sigma) {
    Part& part = *parts_[p];
    M& model_ = part.model;
    for (int c = 0; c < 4 * NJ; ++c) part.sigma[c] = floor_sigma(sigma[c], part.signal_rms[c]);
    for (int c = 0; c < 4 * NJ; ++c) model_.inv_sigma[c] = 1.0 / part.sigma[c];
    for (int j = 0; j < NJ; ++j) {
      const double* sg = &part.sigma[static_cast<std::size_t>(4 * j)];
      const double N = model_.nominal[static_cast<std::size_t>(j)].N;
      const double q_scale = model_.use_q ? sg[kChQ] : sg[kChTheta] / N;
      model_.inv_state_scale[Plant::index(kQ, j)] = 1.0 / q_scale;
      model_.inv_state_scale[Plant::index(kW, j)] = N / sg[kChOmega];
      model_.inv_state_scale[Plant::index(kTheta, j)] = 1.0 / sg[kChTheta];
      model_.inv_state_scale[Plant::index(kOmega, j)] = 1.0 / sg[kChOmega];
      model_.inv_state_scale[Plant::index(kI, j)] = 1.0 / sg[kChI];
    }
  }
  const std::array<double, 4 * NJ>& sigma(std::size_t p = 0) const { return parts_[p]->sigma; }

  ceres::Solver::Summary solve() {
    ceres::Solver::Options o;
    o.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    o.sparse_linear_algebra_library_type = sparse_library();
    o.max_num_iterations = options_.max_iterations;
    // One thread: Ceres sums the block costs of parallel evaluations in a varying order, which
    // changes the last bits of the costs; the result must not depend on the machine.
    o.num_threads = 1;
    o.function_tolerance = 1e-12;
    o.parameter_tolerance = 1e-12;
    o.gradient_tolerance = 1e-14;
    o.logging_type = ceres::SILENT;
    StopCallback stop{options_.should_stop};
    if (options_.should_stop) o.callbacks.push_back(&stop);
    ProgressCallback progress{options_.on_iteration, passes_};
    if (options_.on_iteration) o.callbacks.push_back(&progress);
    ceres::Solver::Summary summary;
    ceres::Solve(o, &problem_, &summary);
    ++passes_;
    return summary;
  }

  // Part p's model signals over its fitted windows, segment by segment, at the current unknowns.
  std::vector<StateOf<NJ, double>> trace(std::size_t p = 0) const {
    const Part& part = *parts_[p];
    std::vector<StateOf<NJ, double>> out;
    out.reserve(static_cast<std::size_t>(std::accumulate(part.segments.count.begin(), part.segments.count.end(), 0L)));
    std::vector<double> r;
    for (std::size_t s = 0; s < part.segments.begin.size(); ++s) {
      r.resize(part.model.residual_count(part.segments.count[s], false));
      part.model.template evaluate<double>(z_.data(), part.offsets.data(), part.states[s].data(), nullptr,
                                           part.segments.begin[s], part.segments.count[s], r.data(), &out);
    }
    return out;
  }
  // The log samples that trace(p) covers, in its order.
  std::vector<long> samples(std::size_t p = 0) const {
    const Part& part = *parts_[p];
    std::vector<long> out;
    for (std::size_t w = 0; w < part.window_begin.size(); ++w)
      for (long k = part.window_begin[w]; k < part.window_begin[w] + part.window_count[w]; ++k) out.push_back(k);
    return out;
  }

  ParamsOf<NJ, double> params() const { return parts_.front()->model.params(z_.data()); }
  const std::array<double, kZ>& z() const { return z_; }
  const std::array<double, kOffsets>& offsets(std::size_t p = 0) const { return parts_[p]->offsets; }
  const M& model(std::size_t p = 0) const { return parts_[p]->model; }
  const Part& part(std::size_t p) const { return *parts_[p]; }
  std::size_t parts() const { return parts_.size(); }
  ceres::Problem& problem() { return problem_; }
  double* z_block() { return z_.data(); }
  long segment_count() const {
    long S = 0;
    for (const auto& part : parts_) S += static_cast<long>(part->segments.begin.size());
    return S;
  }
  long residual_count() const {
    long m = 0;
    for (const auto& part : parts_)
      for (std::size_t s = 0; s < part->segments.begin.size(); ++s)
        m += part->model.residual_count(part->segments.count[s], part->segments.tied[s]);
    return m;
  }
  long free_count() const { return std::count(free_.begin(), free_.end(), true); }
  long unknown_count() const { return free_count() + kStates * segment_count(); }
  // Row layout of the Jacobian: channel of each row (part p's joint j's channel c at
  // 4 NJ p + 4 j + c), -1 for a continuity row.
  std::vector<int> row_channels() const {
    std::vector<int> rows;
    for (std::size_t p = 0; p < parts_.size(); ++p) {
      const Part& part = *parts_[p];
      for (std::size_t s = 0; s < part.segments.begin.size(); ++s) {
        for (long k = 0; k < part.segments.count[s]; ++k)
          for (int j = 0; j < NJ; ++j)
            for (int c = 0; c < part.model.channels; ++c) rows.push_back(static_cast<int>(4 * NJ * p) + 4 * j + c);
        if (part.segments.tied[s]) rows.insert(rows.end(), kStates, -1);
      }
    }
    return rows;
  }

 private:
  // Parameter blocks in the order of the Jacobian's columns (eigen_statistics reads them so):
  // z, every part's offsets, then every part's segment states.
  void build() {
    std::vector<int> fixed;
    for (int i = 0; i < kZ; ++i)
      if (!free_[static_cast<std::size_t>(i)]) fixed.push_back(i);
    problem_.AddParameterBlock(z_.data(), kZ, fixed.empty() ? nullptr : new ceres::SubsetManifold(kZ, fixed));
    for (auto& part : parts_) {
      problem_.AddParameterBlock(part->offsets.data(), kOffsets);
      if (!options_.encoder_offsets) {
        problem_.SetParameterBlockConstant(part->offsets.data());
      } else if (!part->model.use_q) {
        std::vector<int> q_offsets;
        for (int j = 0; j < NJ; ++j) q_offsets.push_back(2 * j + 1);
        problem_.SetManifold(part->offsets.data(), new ceres::SubsetManifold(kOffsets, q_offsets));
      }
    }
    for (auto& part : parts_)
      for (auto& x : part->states) problem_.AddParameterBlock(x.data(), kStates);
    for (auto& part : parts_) {
      const Segments& seg = part->segments;
      for (std::size_t s = 0; s < seg.begin.size(); ++s) {
        auto* cost = new SegmentCost<NJ>{&part->model, seg.begin[s], seg.count[s]};
        if (seg.tied[s]) {
          auto* f = new ceres::AutoDiffCostFunction<SegmentCost<NJ>, ceres::DYNAMIC, kZ, kOffsets, kStates, kStates>(
              cost, static_cast<int>(part->model.residual_count(seg.count[s], true)));
          problem_.AddResidualBlock(f, nullptr, z_.data(), part->offsets.data(), part->states[s].data(),
                                    part->states[s + 1].data());
        } else {
          auto* f = new ceres::AutoDiffCostFunction<SegmentCost<NJ>, ceres::DYNAMIC, kZ, kOffsets, kStates>(
              cost, static_cast<int>(part->model.residual_count(seg.count[s], false)));
          problem_.AddResidualBlock(f, nullptr, z_.data(), part->offsets.data(), part->states[s].data());
        }
      }
    }
  }

  IdentifyOptions options_;
  std::vector<std::unique_ptr<Part>> parts_;
  std::array<bool, kZ> free_{};
  std::array<double, kZ> z_{};
  int passes_ = 0;
  ceres::Problem problem_;
};

// Residuals of the trace per joint and channel (model - measured, at 4 j + c), and their statistics.
template <int NJ>
struct ChannelResiduals {
  std::array<std::vector<double>, 4 * NJ> r;
};
// The current the model's sensor reads at sample k of the trace (joint j): gain I(k - delay) +
// offset, the first sample's current before the log.
template <int NJ>
double modelled_current(const Model<NJ>& model, const std::array<double, Model<NJ>::kZ>& z,
                        const std::vector<StateOf<NJ, double>>& trace, std::size_t k, int j) {
  const std::size_t d = static_cast<std::size_t>(model.current_delay);
  const double I = trace[k >= d ? k - d : 0][ArmPlant<NJ>::index(kI, j)];
  return model.measured_current(z.data(), j, I);
}

template <int NJ>
ChannelResiduals<NJ> residuals_of(const ExperimentLog& log, const std::vector<StateOf<NJ, double>>& trace,
                                  const std::array<double, 2 * NJ>& offsets, const std::vector<long>& samples,
                                  const Model<NJ>& model, const std::array<double, Model<NJ>::kZ>& z) {
  using Plant = ArmPlant<NJ>;
  ChannelResiduals<NJ> out;
  for (auto& v : out.r) v.reserve(trace.size());
  for (std::size_t k = 0; k < trace.size(); ++k)
    for (int j = 0; j < NJ; ++j) {
      const std::size_t at = static_cast<std::size_t>(samples[k]) * NJ + static_cast<std::size_t>(j);
      auto* r = &out.r[static_cast<std::size_t>(4 * j)];
      r[kChI].push_back(modelled_current<NJ>(model, z, trace, k, j) - log.I[at]);
      r[kChOmega].push_back(trace[k][Plant::index(kOmega, j)] - log.Omega[at]);
      r[kChTheta].push_back(trace[k][Plant::index(kTheta, j)] + offsets[2 * j] - log.theta[at]);
      if (log.has_q()) r[kChQ].push_back(trace[k][Plant::index(kQ, j)] + offsets[2 * j + 1] - log.q[at]);
    }
  return out;
}

double lag1_autocorrelation(const std::vector<double>& r) {
  if (r.size() < 3) return 0.0;
  const double mean = std::accumulate(r.begin(), r.end(), 0.0) / r.size();
  double num = 0, den = 0;
  for (std::size_t k = 0; k < r.size(); ++k) {
    den += (r[k] - mean) * (r[k] - mean);
    if (k > 0) num += (r[k] - mean) * (r[k - 1] - mean);
  }
  return den > 0 ? num / den : 0.0;
}

double std_of(const std::vector<double>& y) {
  const double mean = std::accumulate(y.begin(), y.end(), 0.0) / std::max<std::size_t>(1, y.size());
  double s = 0;
  for (double v : y) s += (v - mean) * (v - mean);
  return std::sqrt(s / std::max<std::size_t>(1, y.size()));
}

// The statistics of the free parameters (z coordinates) from the Jacobian at the solution.
struct Statistics {
  Eigen::MatrixXd cov_plain;     // z-block of H⁻¹ (unscaled), Eigen sparse LDLT
  Eigen::MatrixXd cov_sandwich;  // H⁻¹ (Σ g_c H_c + H_cont) H⁻¹, z-block (unscaled)
  double ridge = 0.0;            // added to H's diagonal
  bool ok = false;
};

// JᵀJ of the shooting problem, accumulated row by row in its block structure: the parameter
// columns (free z, offsets) are dense against everything, the segment states are block
// tridiagonal (a segment's residuals see its own start state and the next one's).
class BlockGram {
 public:
  BlockGram(int parameter_columns, int segments, int states)
      : np_(parameter_columns), S_(segments), B_(states), pp_(Eigen::MatrixXd::Zero(np_, np_)),
        ps_(Eigen::MatrixXd::Zero(np_, B_ * S_)), diag_(S_, Eigen::MatrixXd::Zero(B_, B_)),
        off_(std::max(0, S_ - 1), Eigen::MatrixXd::Zero(B_, B_)) {}

  // Adds w² × (row)ᵀ(row) for one sparse row (columns ascending).
  void add(const int* cols, const double* vals, int n, double w2) {
    for (int a = 0; a < n; ++a) {
      const double va = w2 * vals[a];
      for (int b = a; b < n; ++b) {
        const double v = va * vals[b];
        const int ca = cols[a], cb = cols[b];
        if (cb < np_) {
          pp_(ca, cb) += v;
        } else if (ca < np_) {
          ps_(ca, cb - np_) += v;
        } else {
          const int sa = (ca - np_) / B_, sb = (cb - np_) / B_, ia = (ca - np_) % B_, ib = (cb - np_) % B_;
          if (sa == sb) {
            diag_[sa](ia, ib) += v;
          } else {
            off_[sa](ia, ib) += v;  // sb = sa + 1
          }
        }
      }
    }
  }

  double max_diagonal() const {
    double m = pp_.diagonal().size() ? pp_.diagonal().maxCoeff() : 0.0;
    for (const auto& d : diag_) m = std::max(m, d.diagonal().maxCoeff());
    return m;
  }

  Eigen::SparseMatrix<double> matrix(double ridge) const {
    std::vector<Eigen::Triplet<double>> t;
    const int n = np_ + B_ * S_;
    auto both = [&](int i, int j, double v) {
      t.emplace_back(i, j, v);
      if (i != j) t.emplace_back(j, i, v);
    };
    for (int i = 0; i < np_; ++i)
      for (int j = i; j < np_; ++j) both(i, j, pp_(i, j));
    for (int i = 0; i < np_; ++i)
      for (int j = 0; j < B_ * S_; ++j)
        if (ps_(i, j) != 0.0) both(i, np_ + j, ps_(i, j));
    for (int s = 0; s < S_; ++s)
      for (int i = 0; i < B_; ++i)
        for (int j = i; j < B_; ++j) both(np_ + B_ * s + i, np_ + B_ * s + j, diag_[s](i, j));
    for (int s = 0; s + 1 < S_; ++s)
      for (int i = 0; i < B_; ++i)
        for (int j = 0; j < B_; ++j) both(np_ + B_ * s + i, np_ + B_ * (s + 1) + j, off_[s](i, j));
    for (int i = 0; i < n; ++i) t.emplace_back(i, i, ridge);
    Eigen::SparseMatrix<double> m(n, n);
    m.setFromTriplets(t.begin(), t.end());
    return m;
  }

 private:
  int np_, S_, B_;  // parameter columns, segments, states per segment
  Eigen::MatrixXd pp_, ps_;  // upper triangle of pp_ used
  std::vector<Eigen::MatrixXd> diag_, off_;
};

template <int NJ>
Statistics eigen_statistics(Fit<NJ>& fit, const std::vector<double>& g) {
  constexpr int B = Fit<NJ>::kStates;
  Statistics st;
  ceres::CRSMatrix crs;
  ceres::Problem::EvaluateOptions eo;
  eo.apply_loss_function = false;
  if (!fit.problem().Evaluate(eo, nullptr, nullptr, nullptr, &crs)) return st;
  const std::vector<int> rows = fit.row_channels();
  const int S = static_cast<int>(fit.segment_count());
  const int np = crs.num_cols - B * S;
  if (static_cast<int>(rows.size()) != crs.num_rows || np < 0) return st;
  BlockGram plain(np, S, B), weighted(np, S, B);
  for (int i = 0; i < crs.num_rows; ++i) {
    const int b = crs.rows[i], n = crs.rows[i + 1] - b;
    plain.add(&crs.cols[b], &crs.values[b], n, 1.0);
    weighted.add(&crs.cols[b], &crs.values[b], n, rows[i] < 0 ? 1.0 : g[rows[i]]);
  }
  // A ridge far below any determined direction keeps the factorisation defined when the data
  // leave a direction undetermined; that direction then shows as a huge variance.
  st.ridge = 1e-14 * plain.max_diagonal() + 1e-300;
  const Eigen::SparseMatrix<double> H = plain.matrix(st.ridge);
  const Eigen::SparseMatrix<double> G = weighted.matrix(0.0);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(H);
  if (ldlt.info() != Eigen::Success) return st;
  const int nf = static_cast<int>(fit.free_count());  // the free z come first in the tangent space
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(H.rows(), nf);
  for (int j = 0; j < nf; ++j) E(j, j) = 1.0;
  const Eigen::MatrixXd X = ldlt.solve(E);
  st.cov_plain = X.topRows(nf);
  st.cov_plain = 0.5 * (st.cov_plain + st.cov_plain.transpose()).eval();
  st.cov_sandwich = X.transpose() * (G * X);
  st.ok = st.cov_plain.allFinite() && st.cov_sandwich.allFinite();
  return st;
}

// ceres::Covariance of the z block in its tangent space (the free parameters); false when it
// finds the Jacobian rank deficient.
template <int NJ>
bool ceres_covariance(Fit<NJ>& fit, Eigen::MatrixXd& cov) {
  ceres::Covariance::Options o;
  o.algorithm_type = ceres::SPARSE_QR;
  o.sparse_linear_algebra_library_type = sparse_library();
  o.num_threads = 1;
  o.apply_loss_function = false;
  ceres::Covariance covariance(o);
  const std::vector<std::pair<const double*, const double*>> blocks{{fit.z_block(), fit.z_block()}};
  if (!covariance.Compute(blocks, &fit.problem())) return false;
  const int nf = static_cast<int>(fit.free_count());
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c(nf, nf);
  if (!covariance.GetCovarianceBlockInTangentSpace(fit.z_block(), fit.z_block(), c.data())) return false;
  cov = c;
  return cov.allFinite();
}

}  // namespace

SegmentJacobian segment_jacobian(const ExperimentLog& log, const PlantParams<double>& nominal,
                                 const IdentifyOptions& options, long begin, long count,
                                 const std::array<double, kParamInfo.size()>& z, const Eigen::Matrix<double, 5, 1>& x0) {
  Fit<1> fit(log, {nominal}, options);
  const SegmentCost<1> cost{&fit.model(), begin, count};
  const int m = static_cast<int>(fit.model().residual_count(count, false));
  constexpr int kZ = Model<1>::kZ;
  ceres::AutoDiffCostFunction<SegmentCost<1>, ceres::DYNAMIC, kZ, 2, 5> f(new SegmentCost<1>(cost), m);
  SegmentJacobian out;
  out.residuals.resize(m);
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> jz(m, kZ), jo(m, 2), jx(m, 5);
  const std::array<double, 2> offsets{0.0, 0.0};
  std::array<double, kZ> z_all{};  // the current sensor ideal: offset 0, log gain 0
  std::copy(z.begin(), z.end(), z_all.begin());
  const double* parameters[] = {z_all.data(), offsets.data(), x0.data()};
  double* jacobians[] = {jz.data(), jo.data(), jx.data()};
  f.Evaluate(parameters, out.residuals.data(), jacobians);
  out.d_z = jz.leftCols(kP);
  out.d_x0 = jx;
  return out;
}

namespace {

// The whole method on a chain of NJ joints (see identify() below).
template <int NJ>
IdentifyResult identify_chain(const std::vector<const ExperimentLog*>& logs, const std::vector<PlantParams<double>>& nominal_joints,
                              const IdentifyOptions& options) {
  using Plant = ArmPlant<NJ>;
  const auto clock_start = std::chrono::steady_clock::now();
  const ExperimentLog& log = *logs.front();
  const std::size_t L = logs.size();
  ParamsOf<NJ, double> nominal;
  for (int j = 0; j < NJ; ++j) nominal[static_cast<std::size_t>(j)] = nominal_joints[static_cast<std::size_t>(j)];
  IdentifyResult result;
  result.joints = NJ;
  result.parameters.resize(static_cast<std::size_t>(NJ * kP));
  const auto m = members<double>();
  for (int j = 0; j < NJ; ++j)
    for (int i = 0; i < kP; ++i) {
      ParameterEstimate& e = result.parameters[static_cast<std::size_t>(j * kP + i)];
      e.initial = e.equation_error = e.value = nominal[static_cast<std::size_t>(j)].*m[i];
      e.free = options.free_of(j)[static_cast<std::size_t>(i)];
      if (e.free) result.free_index.push_back(j * kP + i);
    }
  const auto name_of = [&](int index) { return parameter_name(static_cast<std::size_t>(index), NJ); };

  // 0. Each channel's noise floor, from the raw log alone (before any fit: the verdict on the
  // model must not take the noise level from the model's own residuals).
  std::vector<std::array<NoiseFloor, 4 * NJ>> floors(L);
  for (std::size_t p = 0; p < L; ++p) {
    const ExperimentLog& lp = *logs[p];
    const std::array<const std::vector<double>*, 4> raw{&lp.I, &lp.Omega, &lp.theta, &lp.q};
    for (int j = 0; j < NJ; ++j)
      for (int c = 0; c < (lp.has_q() ? 4 : 3); ++c)
        floors[p][static_cast<std::size_t>(4 * j + c)] = noise_floor(joint_signal(lp, *raw[static_cast<std::size_t>(c)], j));
  }

  // 1. Equation error: starting values (single joint; an arm starts from the nominal values).
  ParamsOf<NJ, double> start = nominal;
  if constexpr (NJ == 1) {
    if (options.equation_error_start) {
      const EquationErrorEstimate ee = equation_error(log, nominal[0], options);
      start[0] = ee.params;
      for (int i = 0; i < kP; ++i) result.parameters[i].equation_error = start[0].*m[i];
      for (const std::string& note : ee.notes) result.warnings.push_back(note);
      result.equation_error_start = true;
    }
  }
  for (int j = 0; j < NJ; ++j)
    if (!options.free_of(j)[kKt]) start[static_cast<std::size_t>(j)].Kt = start[static_cast<std::size_t>(j)].KE;

  // 2. Output error, twice: with noise levels from the data's second differences, then with
  // the residuals' own levels (so each channel weighs by what it really carries), log by log. A
  // searched current-sensor delay first: one fit (first pass) per delay on the same residuals
  // (the first max_delay samples of each segment without a current residual whatever the
  // delay); the lowest cost wins.
  IdentifyOptions chosen = options;
  CurrentSensorEstimate& sensor = result.current_sensor;
  sensor.fitted = options.current.any();
  sensor.offset_free = options.current.offset;
  sensor.gain_free = options.current.gain;
  sensor.delay_searched = options.current.search_delay;
  sensor.delay = options.current.delay;
  if (options.current.search_delay) {
    double best = std::numeric_limits<double>::infinity();
    for (int d = 0; d <= options.current.max_delay; ++d) {
      if (options.should_stop && options.should_stop()) break;
      IdentifyOptions trial = options;
      trial.current.delay = d;
      Fit<NJ> f(logs, nominal, trial);
      f.set_start(start);
      const double cost = f.solve().final_cost;
      sensor.delay_costs.push_back(cost);
      if (cost < best) best = cost, sensor.delay = d;
    }
    chosen.current.delay = sensor.delay;
  }
  Fit<NJ> fit(logs, nominal, chosen);
  fit.set_start(start);
  const ceres::Solver::Summary first = fit.solve();
  std::vector<std::vector<StateOf<NJ, double>>> trace(L);
  std::vector<std::vector<long>> samples(L);
  std::vector<ChannelResiduals<NJ>> res(L);
  const auto residuals = [&] {
    for (std::size_t p = 0; p < L; ++p) {
      trace[p] = fit.trace(p);
      samples[p] = fit.samples(p);
      res[p] = residuals_of<NJ>(*logs[p], trace[p], fit.offsets(p), samples[p], fit.model(p), fit.z());
    }
  };
  residuals();
  ceres::Solver::Summary second = first;
  int iterations = static_cast<int>(first.iterations.size());
  for (int pass = 0; pass < 4; ++pass) {
    double change = 0;
    std::vector<std::array<double, 4 * NJ>> sigma(L);
    for (std::size_t p = 0; p < L; ++p) {
      sigma[p] = fit.sigma(p);
      for (int j = 0; j < NJ; ++j)
        for (int c = 4 * j; c < 4 * j + fit.model(p).channels; ++c) {
          const double s = options.loss == Loss::None ? rms_of(res[p].r[c]) : mad_scale(res[p].r[c]);
          change = std::max(change, std::abs(std::log(std::max(s, 1e-300) / sigma[p][c])));
          sigma[p][c] = s;
        }
    }
    if (pass > 0 && change < 0.05) break;  // the weights are the residuals' levels to 5 %
    for (std::size_t p = 0; p < L; ++p) fit.set_noise(p, sigma[p]);
    if (options.should_stop && options.should_stop()) break;
    second = fit.solve();
    iterations += static_cast<int>(second.iterations.size());
    residuals();
  }

  SolverReport& sr = result.solver;
  sr.iterations = iterations;
  sr.termination = termination_name(second.termination_type);
  sr.message = second.message;
  sr.converged = second.termination_type == ceres::CONVERGENCE;
  sr.initial_cost = first.initial_cost;
  sr.final_cost = second.final_cost;
  sr.residuals = fit.residual_count();
  sr.unknowns = fit.unknown_count();
  sr.segments = fit.segment_count();
  if (!sr.converged)
    result.warnings.push_back(fmt::format("the output-error fit did not converge ({}: {})", sr.termination, sr.message));

  const ParamsOf<NJ, double> identified = fit.params();
  result.identified_joints.assign(identified.begin(), identified.end());
  result.identified = identified[0];
  result.substeps = fit.model().substeps;
  if constexpr (NJ == 1) {
    sensor.offset = kCurrentOffsetScale * fit.z()[Model<NJ>::kPlantZ];
    sensor.gain = std::exp(fit.z()[Model<NJ>::kPlantZ + 1]);
  }
  for (int j = 0; j < NJ; ++j)
    for (int i = 0; i < kP; ++i)
      result.parameters[static_cast<std::size_t>(j * kP + i)].value = identified[static_cast<std::size_t>(j)].*m[i];
  for (std::size_t p = 0; p < L; ++p) {
    const ExperimentLog& lp = *logs[p];
    IdentifyResult::FittedLog f;
    f.source = lp.source;
    f.samples = lp.size();
    f.Ts = lp.Ts;
    f.t0 = lp.t0;
    f.window_begin = fit.part(p).window_begin;
    f.window_count = fit.part(p).window_count;
    for (int j = 0; j < NJ; ++j) {
      f.theta_offsets.push_back(fit.offsets(p)[2 * j]);
      f.q_offsets.push_back(fit.offsets(p)[2 * j + 1]);
    }
    f.I_sim.reserve(trace[p].size() * NJ);
    for (const auto& x : trace[p])
      for (int j = 0; j < NJ; ++j) {
        f.I_sim.push_back(modelled_current<NJ>(fit.model(p), fit.z(), trace[p], static_cast<std::size_t>(&x - trace[p].data()), j));
        f.Omega_sim.push_back(x[Plant::index(kOmega, j)]);
        f.theta_sim.push_back(x[Plant::index(kTheta, j)] + fit.offsets(p)[2 * j]);
        if (lp.has_q()) f.q_sim.push_back(x[Plant::index(kQ, j)] + fit.offsets(p)[2 * j + 1]);
      }
    trace[p] = {};
    result.logs.push_back(std::move(f));
  }
  result.theta_offsets = result.logs.front().theta_offsets;
  result.q_offsets = result.logs.front().q_offsets;
  result.theta_offset = result.theta_offsets[0];
  result.q_offset = result.q_offsets[0];
  result.I_sim = result.logs.front().I_sim;
  result.Omega_sim = result.logs.front().Omega_sim;
  result.theta_sim = result.logs.front().theta_sim;
  result.q_sim = result.logs.front().q_sim;

  // 3. Fit quality per log, joint and channel (over the fitted samples).
  std::vector<double> g(4 * NJ * L, 1.0);
  double chi2 = 0;
  long data_residuals = 0;
  for (std::size_t p = 0; p < L; ++p) {
    const ExperimentLog& lp = *logs[p];
    const std::array<const std::vector<double>*, 4> measured{&lp.I, &lp.Omega, &lp.theta, &lp.q};
    for (int j = 0; j < NJ; ++j)
      for (int c = 0; c < fit.model(p).channels; ++c) {
        const int at = 4 * j + c;
        ChannelFit cf;
        cf.name = NJ == 1 ? std::string(kChannelNames[c]) : fmt::format("{}_{}", kChannelNames[c], j + 1);
        cf.log = static_cast<int>(p);
        if (L > 1) cf.log_label = lp.source;
        cf.noise_std = fit.sigma(p)[at];
        cf.rms = rms_of(res[p].r[at]);
        std::vector<double> y;
        y.reserve(samples[p].size());
        for (long k : samples[p]) y.push_back((*measured[c])[static_cast<std::size_t>(k) * NJ + static_cast<std::size_t>(j)]);
        const double spread = std_of(y);
        cf.nrmse = spread > 0 ? cf.rms / spread : std::numeric_limits<double>::quiet_NaN();
        cf.autocorrelation = lag1_autocorrelation(res[p].r[at]);
        const double rho = std::clamp(cf.autocorrelation, 0.0, 0.99);
        g[4 * NJ * p + at] = (1 + rho) / (1 - rho);
        for (double r : res[p].r[at]) chi2 += (r / cf.noise_std) * (r / cf.noise_std);
        data_residuals += static_cast<long>(res[p].r[at].size());
        cf.adequacy = assess_channel(floors[p][static_cast<std::size_t>(at)], res[p].r[at], options.adequacy);
        result.fit.push_back(cf);
      }
  }
  result.adequacy_rule = options.adequacy;
  judge_model(result, log.Ts);
  const long dof = std::max(1L, data_residuals - fit.unknown_count());
  const double s2 = chi2 / static_cast<double>(dof);

  // 4. Covariance, identifiability (skipped when stopped: the estimates stand, undetermined).
  // The free unknowns in z's order: the plant parameters (result.free_index), then the current
  // sensor's offset and gain when free.
  const int nf_plant = static_cast<int>(result.free_index.size());
  const int nf = static_cast<int>(fit.free_count());
  std::vector<std::string> z_names;
  for (int a = 0; a < nf_plant; ++a) {
    const int index = result.free_index[a];
    const bool linear = fit.model().zero_scale[static_cast<std::size_t>(index)] > 0;
    z_names.push_back(linear ? fmt::format("{}/{:g}", name_of(index), fit.model().zero_scale[static_cast<std::size_t>(index)])
                             : "log " + name_of(index));
  }
  if (sensor.offset_free) z_names.push_back(fmt::format("current_offset/{:g}", kCurrentOffsetScale));
  if (sensor.gain_free) z_names.push_back("log current_gain");
  if (options.should_stop && options.should_stop()) {
    result.interrupted = true;
    result.inadequacy.clear();  // the residuals of a cut-short fit say nothing of the model
    result.covariance_method = "none (interrupted)";
    result.correlation = Eigen::MatrixXd::Constant(nf_plant, nf_plant, std::numeric_limits<double>::quiet_NaN());
    sensor.offset_std_error = sensor.gain_std_error = std::numeric_limits<double>::quiet_NaN();
    for (int i : result.free_index) {
      result.parameters[i].determined = false;
      result.parameters[i].std_error = std::numeric_limits<double>::quiet_NaN();
    }
    result.warnings.push_back("interrupted: the fit stopped early and no standard errors were computed");
    sr.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - clock_start).count();
    return result;
  }
  const Statistics st = eigen_statistics<NJ>(fit, g);
  Eigen::MatrixXd cov;
  const bool ceres_ok = ceres_covariance<NJ>(fit, cov);
  if (ceres_ok) {
    result.covariance_method = "ceres::Covariance (SPARSE_QR)";
    if (st.ok) {  // the same matrix, factorised independently
      const double gap = (cov - st.cov_plain).cwiseAbs().maxCoeff() / std::max(1e-300, cov.diagonal().cwiseAbs().maxCoeff());
      if (gap > 1e-3)
        result.warnings.push_back(fmt::format("the covariance from ceres and from Eigen differ by {:.2g} (relative): "
                                              "the problem is badly conditioned", gap));
    }
  } else if (st.ok) {
    cov = st.cov_plain;
    result.covariance_method = "Eigen SimplicialLDLT with a 1e-14 ridge (ceres::Covariance found the Jacobian rank deficient)";
  } else {
    result.covariance_method = "none (the Jacobian could not be evaluated)";
  }
  Eigen::VectorXd var_z = Eigen::VectorXd::Constant(nf, std::numeric_limits<double>::quiet_NaN());
  Eigen::MatrixXd cov_z = Eigen::MatrixXd::Constant(nf, nf, std::numeric_limits<double>::quiet_NaN());
  if (cov.rows() == nf) {
    cov_z = cov * s2;
    if (st.ok) {
      for (int j = 0; j < nf; ++j) {
        const double f = st.cov_plain(j, j) > 0 ? std::max(1.0, st.cov_sandwich(j, j) / st.cov_plain(j, j)) : 1.0;
        result.se_inflation = std::max(result.se_inflation, std::sqrt(f));
        var_z[j] = cov_z(j, j) * f;
      }
    } else {
      var_z = cov_z.diagonal();
    }
  }

  // Directions the data do not see: eigenvectors of the z covariance with a relative standard
  // deviation above 1 (a factor e either way), or any when ceres found a rank deficiency.
  std::vector<bool> undetermined(nf, !(cov.rows() == nf));
  if (cov.rows() == nf) {
    // Directions from the unscaled covariance (defined even for a perfect fit, s² = 0).
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov);
    const Eigen::VectorXd& unscaled = eig.eigenvalues();
    const Eigen::VectorXd lambda = unscaled * s2;
    result.condition_number =
        unscaled[0] > 0 ? unscaled[nf - 1] / unscaled[0] : std::numeric_limits<double>::infinity();
    // When ceres found the Jacobian rank deficient, the directions that the ridge rather than
    // the data holds (information below 1e3 ridges) are not determined.
    const double ridge_variance = st.ok && st.ridge > 0 ? 1e-3 / st.ridge : std::numeric_limits<double>::infinity();
    for (int d = nf - 1; d >= 0; --d) {
      // A combination whose relative standard deviation exceeds 1 (a factor e either way) is
      // not determined either.
      const bool null = !ceres_ok && (d == nf - 1 || unscaled[d] > ridge_variance);
      if (!(std::sqrt(std::max(lambda[d], 0.0)) > 1.0) && !null) break;
      std::vector<std::string> names;
      const Eigen::VectorXd v = eig.eigenvectors().col(d);
      for (int j = 0; j < nf; ++j) {
        if (std::abs(v[j]) < 0.2) continue;
        undetermined[j] = true;
        names.push_back(fmt::format("{:+.2f} {}", v[j], z_names[static_cast<std::size_t>(j)]));
      }
      const std::string how = null
                                  ? std::string("the Jacobian is rank deficient in this direction")
                                  : fmt::format("relative standard deviation {:.3g}", std::sqrt(std::max(lambda[d], 0.0)));
      result.warnings.push_back(fmt::format(
          "not identifiable: the data do not determine the combination {} ({}); "
          "fix one of these parameters or add an experiment that separates them", fmt::join(names, " "), how));
    }
  }
  result.correlation = Eigen::MatrixXd::Constant(nf_plant, nf_plant, std::numeric_limits<double>::quiet_NaN());
  for (int a = 0; a < nf_plant; ++a) {
    ParameterEstimate& e = result.parameters[result.free_index[a]];
    const double sd_z = std::sqrt(var_z[a]);
    const double scale = fit.model().zero_scale[static_cast<std::size_t>(result.free_index[a])];
    e.determined = !undetermined[a] && std::isfinite(sd_z);
    // z's standard error is p's relative one on the log scale, p's / scale on the linear one.
    e.std_error = !e.determined ? std::numeric_limits<double>::quiet_NaN() : scale > 0 ? scale * sd_z : e.value * sd_z;
    const double rel = scale > 0 ? e.std_error / std::abs(e.value) : sd_z;
    if (e.determined && rel > 0.5)
      result.warnings.push_back(fmt::format("{}: standard error {:.0f} % of its value; the data hardly determine it",
                                            name_of(result.free_index[a]), 100 * rel));
    for (int b = 0; b < nf_plant; ++b)
      if (cov_z(a, a) > 0 && cov_z(b, b) > 0) result.correlation(a, b) = cov_z(a, b) / std::sqrt(cov_z(a, a) * cov_z(b, b));
  }
  {
    int a = nf_plant;
    const auto sensor_se = [&](double sd_z, double scale) {
      const bool determined = !undetermined[a] && std::isfinite(sd_z);
      ++a;
      return determined ? scale * sd_z : std::numeric_limits<double>::quiet_NaN();
    };
    if (sensor.offset_free) sensor.offset_std_error = sensor_se(std::sqrt(var_z[a]), kCurrentOffsetScale);
    if (sensor.gain_free) sensor.gain_std_error = sensor_se(std::sqrt(var_z[a]), sensor.gain);
  }
  for (int a = 0; a < nf_plant; ++a)
    for (int b = a + 1; b < nf_plant; ++b)
      if (!undetermined[a] && !undetermined[b] && std::abs(result.correlation(a, b)) > 0.99)
        result.warnings.push_back(fmt::format("{} and {} are correlated {:+.4f}: the data determine a combination of them better than either",
                                              name_of(result.free_index[a]), name_of(result.free_index[b]),
                                              result.correlation(a, b)));
  for (ParameterEstimate& e : result.parameters)
    if (!e.free) e.std_error = 0.0;
  for (int j = 0; j < NJ; ++j)
    if (!options.free_of(j)[kKt])
      result.parameters[static_cast<std::size_t>(j * kP) + kKt].std_error =
          result.parameters[static_cast<std::size_t>(j * kP) + kKE].std_error;
  sr.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - clock_start).count();
  return result;
}

// Validation on held-out data: the start state and encoder offsets fit on the first segment
// with the parameters held, then the model open loop over the whole log.
template <int NJ>
Validation validate_chain(const ExperimentLog& log, const std::vector<PlantParams<double>>& model_joints,
                          const IdentifyOptions& options, const CurrentSensorEstimate& sensor, int substeps) {
  using Plant = ArmPlant<NJ>;
  constexpr int kStates = Plant::kStates;
  Model<NJ> model;
  model.log = &log;
  for (int j = 0; j < NJ; ++j) model.nominal[static_cast<std::size_t>(j)] = model_joints[static_cast<std::size_t>(j)];
  model.kt_tied.fill(false);  // the model's own Kt
  model.use_q = log.has_q();
  model.channels = model.use_q ? 4 : 3;
  const std::array<const std::vector<double>*, 4> measured{&log.I, &log.Omega, &log.theta, &log.q};
  for (int j = 0; j < NJ; ++j)
    for (int c = 0; c < model.channels; ++c) {
      const std::vector<double> y = joint_signal(log, *measured[static_cast<std::size_t>(c)], j);
      model.inv_sigma[static_cast<std::size_t>(4 * j + c)] = 1.0 / floor_sigma(noise_from_differences(y), rms_of(y));
    }
  model.should_stop = &options.should_stop;
  model.substeps = std::max(1, substeps);
  model.current_delay = model.current_skip = sensor.delay;  // the identified current sensor
  const long n = static_cast<long>(log.size());
  const long first = std::min(n, options.segment_samples);
  constexpr int kZ = Model<NJ>::kZ;
  std::array<double, kZ> z{};
  for (int j = 0; j < NJ; ++j) {
    z[static_cast<std::size_t>(Model<NJ>::kPlantZ + kSensorZ * j)] = sensor.offset / kCurrentOffsetScale;
    z[static_cast<std::size_t>(Model<NJ>::kPlantZ + kSensorZ * j + 1)] = std::log(sensor.gain);
  }
  std::array<double, 2 * NJ> offsets{};
  StateOf<NJ, double> x0 = measured_state<NJ>(log, model.nominal, 0);
  {
    ceres::Problem problem;
    problem.AddParameterBlock(z.data(), kZ);
    problem.SetParameterBlockConstant(z.data());
    problem.AddParameterBlock(offsets.data(), 2 * NJ);
    if (!options.encoder_offsets) {
      problem.SetParameterBlockConstant(offsets.data());
    } else if (!model.use_q) {
      std::vector<int> q_offsets;
      for (int j = 0; j < NJ; ++j) q_offsets.push_back(2 * j + 1);
      problem.SetManifold(offsets.data(), new ceres::SubsetManifold(2 * NJ, q_offsets));
    }
    auto* f = new ceres::AutoDiffCostFunction<SegmentCost<NJ>, ceres::DYNAMIC, kZ, 2 * NJ, kStates>(
        new SegmentCost<NJ>{&model, 0, first}, static_cast<int>(model.residual_count(first, false)));
    problem.AddResidualBlock(f, nullptr, z.data(), offsets.data(), x0.data());
    ceres::Solver::Options o;
    o.linear_solver_type = ceres::DENSE_QR;
    o.max_num_iterations = options.max_iterations;
    o.num_threads = 1;
    o.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(o, &problem, &summary);
  }
  Validation v;
  v.source = log.source;
  v.samples = log.size();
  v.Ts = log.Ts;
  v.t0 = log.t0;
  v.joints = NJ;
  v.V = log.V;
  v.I = log.I;
  v.Omega = log.Omega;
  v.theta = log.theta;
  v.q = log.q;
  std::vector<StateOf<NJ, double>> trace;
  trace.reserve(static_cast<std::size_t>(n));
  {
    std::vector<double> r(static_cast<std::size_t>(model.residual_count(n, false)));
    model.template evaluate<double>(z.data(), offsets.data(), x0.data(), nullptr, 0, n, r.data(), &trace);
  }
  for (const auto& x : trace)
    for (int j = 0; j < NJ; ++j) {
      v.I_sim.push_back(modelled_current<NJ>(model, z, trace, static_cast<std::size_t>(&x - trace.data()), j));
      v.Omega_sim.push_back(x[Plant::index(kOmega, j)]);
      v.theta_sim.push_back(x[Plant::index(kTheta, j)] + offsets[2 * j]);
      if (model.use_q) v.q_sim.push_back(x[Plant::index(kQ, j)] + offsets[2 * j + 1]);
    }
  const std::array<const std::vector<double>*, 4> simulated{&v.I_sim, &v.Omega_sim, &v.theta_sim, &v.q_sim};
  for (int j = 0; j < NJ; ++j)
    for (int c = 0; c < model.channels; ++c) {
      ValidationChannel ch;
      ch.name = NJ == 1 ? std::string(kChannelNames[c]) : fmt::format("{}_{}", kChannelNames[c], j + 1);
      const std::vector<double> y = joint_signal(log, *measured[static_cast<std::size_t>(c)], j);
      const std::vector<double> yhat = joint_signal(log, *simulated[static_cast<std::size_t>(c)], j);
      double sum = 0;
      for (std::size_t k = 0; k < y.size(); ++k) sum += (yhat[k] - y[k]) * (yhat[k] - y[k]);
      ch.rms = std::sqrt(sum / static_cast<double>(std::max<std::size_t>(1, y.size())));
      const double spread = std_of(y);
      ch.nrmse = spread > 0 ? ch.rms / spread : std::numeric_limits<double>::quiet_NaN();
      ch.fit_percent = fit_percent(y, yhat);
      v.finite = v.finite && std::isfinite(ch.rms);
      v.channels.push_back(ch);
    }
  return v;
}

}  // namespace

double fit_percent(const std::vector<double>& y, const std::vector<double>& yhat) {
  const double mean = std::accumulate(y.begin(), y.end(), 0.0) / static_cast<double>(std::max<std::size_t>(1, y.size()));
  double err = 0, spread = 0;
  for (std::size_t k = 0; k < y.size(); ++k) {
    err += (y[k] - yhat[k]) * (y[k] - yhat[k]);
    spread += (y[k] - mean) * (y[k] - mean);
  }
  if (spread == 0) return err == 0 ? 100.0 : -std::numeric_limits<double>::infinity();
  return 100.0 * (1.0 - std::sqrt(err) / std::sqrt(spread));
}

IdentifyResult identify(const ExperimentLog& log, const PlantParams<double>& nominal, const IdentifyOptions& options) {
  options.validate(nominal);
  return identify(log, std::vector<PlantParams<double>>{nominal}, options);
}

IdentifyResult identify(const ExperimentLog& log, const std::vector<PlantParams<double>>& nominal,
                        const IdentifyOptions& options) {
  return identify(std::vector<const ExperimentLog*>{&log}, nominal, options);
}

IdentifyResult identify(const std::vector<const ExperimentLog*>& logs, const std::vector<PlantParams<double>>& nominal,
                        const IdentifyOptions& options) {
  options.validate(nominal);
  if (logs.empty()) throw InputError("identify: no log given");
  for (const ExperimentLog* log : logs) {
    if (log->joints != static_cast<int>(nominal.size()))
      throw InputError(fmt::format("{}: the log holds {} joint{} ({}), but the model has {} (plant.joints = {})", log->source,
                                   log->joints, log->joints == 1 ? "" : "s",
                                   log->joints == 1 ? "unsuffixed columns" : fmt::format("columns V_1 .. V_{}", log->joints),
                                   nominal.size(), nominal.size()));
  }
  if (nominal.size() >= 1 && nominal.size() <= static_cast<std::size_t>(kMaxIdentifyJoints))
    return with_chain_length<kMaxIdentifyJoints>(static_cast<int>(nominal.size()),
                                                 [&](auto nj) { return identify_chain<nj()>(logs, nominal, options); });
  throw InputError(fmt::format("identify: {} joints; identification is built for 1 to {}", nominal.size(), kMaxIdentifyJoints));
}

Validation validate_model(const ExperimentLog& log, const std::vector<PlantParams<double>>& model,
                          const IdentifyOptions& options, const CurrentSensorEstimate& sensor, int substeps) {
  if (log.joints != static_cast<int>(model.size()))
    throw InputError(fmt::format("--validate {}: the log holds {} joint{}, but the model has {}", log.source, log.joints,
                                 log.joints == 1 ? "" : "s", model.size()));
  if (model.size() >= 1 && model.size() <= static_cast<std::size_t>(kMaxIdentifyJoints))
    return with_chain_length<kMaxIdentifyJoints>(static_cast<int>(model.size()),
                                                 [&](auto nj) { return validate_chain<nj()>(log, model, options, sensor, substeps); });
  throw InputError(fmt::format("validate: {} joints; identification is built for 1 to {}", model.size(), kMaxIdentifyJoints));
}

}  // namespace fjtune::identification

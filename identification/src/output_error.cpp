// The output-error fit (Ceres) and its statistics: see include/fjtune/identification/identify.hpp.
// All of the Ceres code of the project is in this one translation unit (it is slow to compile).
//
// Unknowns: z (14, z_i = log(p_i / p_nominal,i), the fixed ones held by a SubsetManifold) and
// the start state of each shooting segment (5 each). A segment's residual block simulates the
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

#include <ceres/ceres.h>
#include <ceres/covariance.h>
#include <ceres/manifold.h>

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
constexpr std::array<const char*, 4> kChannelNames{"I", "Omega", "theta", "q"};

// RK4 over one sample at constant V, on any scalar.
template <typename T>
void rk4(StateT<T>& x, const T& V, double h, const PlantParams<T>& p) {
  const InputT<T> u{V};
  const StateT<T> k1 = plant_derivative<T>(x, u, p);
  const StateT<T> k2 = plant_derivative<T>(StateT<T>(x + (0.5 * h) * k1), u, p);
  const StateT<T> k3 = plant_derivative<T>(StateT<T>(x + (0.5 * h) * k2), u, p);
  const StateT<T> k4 = plant_derivative<T>(StateT<T>(x + h * k3), u, p);
  x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

// What every segment's residual block reads: the log, the nominal set, the weights.
struct Model {
  const ExperimentLog* log = nullptr;
  PlantParams<double> nominal;
  bool kt_tied = true;  // Kt = KE
  bool use_q = false;
  int channels = 3;
  std::array<double, 4> inv_sigma{};        // per channel
  std::array<double, 5> inv_state_scale{};  // per state, for the continuity gaps
  double continuity_weight = 100.0;
  Loss loss = Loss::None;
  double loss_c = 3.0;
  const std::function<bool()>* should_stop = nullptr;  // Ctrl-C: every evaluation then fails at once

  template <typename T>
  PlantParams<T> params(const T* z) const {
    PlantParams<T> p = nominal.cast<T>();
    const auto m = members<T>();
    for (int i = 0; i < kP; ++i) {
      using std::exp;
      p.*m[i] = T(nominal.*members<double>()[i]) * exp(z[i]);
    }
    if (kt_tied) p.Kt = p.KE;
    return p;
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

  long residual_count(long count, bool continuity) const { return count * channels + (continuity ? 5 : 0); }

  // The residuals of samples [begin, begin + count) from start state x0; with x_next, the gap
  // between the state at begin + count and x_next. `trace`, when given, gets the model's states.
  template <typename T>
  void evaluate(const T* z, const T* offsets, const T* x0, const T* x_next, long begin, long count, T* r,
                std::vector<StateT<double>>* trace = nullptr) const {
    const PlantParams<T> p = params(z);
    StateT<T> x;
    for (int i = 0; i < 5; ++i) x[i] = x0[i];
    const double h = log->Ts;
    T* out = r;
    for (long k = begin; k < begin + count; ++k) {
      if (trace) {
        StateT<double> xd;
        for (int i = 0; i < 5; ++i) xd[i] = scalar(x[i]);
        trace->push_back(xd);
      }
      *out++ = robust(T((x[kI] - log->I[k]) * inv_sigma[kChI]));
      *out++ = robust(T((x[kOmega] - log->Omega[k]) * inv_sigma[kChOmega]));
      *out++ = robust(T((x[kTheta] + offsets[0] - log->theta[k]) * inv_sigma[kChTheta]));
      if (use_q) *out++ = robust(T((x[kQ] + offsets[1] - log->q[k]) * inv_sigma[kChQ]));
      if (k + 1 < begin + count || x_next) rk4(x, T(log->V[k]), h, p);
    }
    if (x_next)
      for (int i = 0; i < 5; ++i) *out++ = (x[i] - x_next[i]) * (inv_state_scale[i] * continuity_weight);
  }
};

struct SegmentCost {
  const Model* model;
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

struct Segments {
  std::vector<long> begin, count;
};
Segments make_segments(long n, long M) {
  Segments s;
  const long S = std::max(1L, n / M);
  for (long i = 0; i < S; ++i) {
    s.begin.push_back(i * M);
    s.count.push_back(i + 1 < S ? M : n - i * M);
  }
  return s;
}

// A segment's start state from the measurements (q, w estimated when not logged).
StateT<double> measured_state(const ExperimentLog& log, const PlantParams<double>& p, long k) {
  StateT<double> x;
  const long n = static_cast<long>(log.size());
  const long a = std::max(0L, k - 5), b = std::min(n - 1, k + 5);
  if (log.has_q()) {
    x[kQ] = log.q[k];
    x[kW] = b > a ? (log.q[b] - log.q[a]) / ((b - a) * log.Ts) : 0.0;
  } else {
    const double qm = log.theta[k] / p.N;
    x[kQ] = qm - gravity_torque(p, qm) / p.K;
    x[kW] = log.Omega[k] / p.N;
  }
  x[kTheta] = log.theta[k];
  x[kOmega] = log.Omega[k];
  x[kI] = log.I[k];
  return x;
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


struct StopCallback : ceres::IterationCallback {
  explicit StopCallback(std::function<bool()> f) : should_stop(std::move(f)) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    return should_stop && should_stop() ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }
  std::function<bool()> should_stop;
};

// The whole problem: the model, the unknowns and Ceres's view of them.
class Fit {
 public:
  Fit(const ExperimentLog& log, const PlantParams<double>& nominal, const IdentifyOptions& options)
      : log_(log), options_(options), segments_(make_segments(static_cast<long>(log.size()), options.segment_samples)) {
    model_.log = &log;
    model_.nominal = nominal;
    model_.kt_tied = !options.free[kKt];
    model_.use_q = log.has_q();
    model_.channels = model_.use_q ? 4 : 3;
    model_.continuity_weight = options.continuity_weight;
    model_.loss = options.loss;
    model_.loss_c = options.loss_scale;
    model_.should_stop = &options_.should_stop;
    z_.fill(0.0);
    for (std::size_t s = 0; s < segments_.begin.size(); ++s) states_.push_back(measured_state(log, nominal, segments_.begin[s]));
    signal_rms_ = {rms_of(log.I), rms_of(log.Omega), rms_of(log.theta), model_.use_q ? rms_of(log.q) : 0.0};
    set_noise({noise_from_differences(log.I), noise_from_differences(log.Omega), noise_from_differences(log.theta),
               model_.use_q ? noise_from_differences(log.q) : 1.0});
    build();
  }

  void set_start(const PlantParams<double>& start) {
    const auto m = members<double>();
    for (int i = 0; i < kP; ++i)
      if (options_.free[i]) z_[i] = std::log((start.*m[i]) / (model_.nominal.*m[i]));
    for (std::size_t s = 0; s < states_.size(); ++s) states_[s] = measured_state(log_, start, segments_.begin[s]);
  }

  void set_noise(std::array<double, 4> sigma) {
    for (int c = 0; c < 4; ++c) sigma_[c] = floor_sigma(sigma[c], signal_rms_[c]);
    for (int c = 0; c < 4; ++c) model_.inv_sigma[c] = 1.0 / sigma_[c];
    const double N = model_.nominal.N;
    const double q_scale = model_.use_q ? sigma_[kChQ] : sigma_[kChTheta] / N;
    model_.inv_state_scale = {1.0 / q_scale, N / sigma_[kChOmega], 1.0 / sigma_[kChTheta], 1.0 / sigma_[kChOmega],
                              1.0 / sigma_[kChI]};
  }
  const std::array<double, 4>& sigma() const { return sigma_; }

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
    ceres::Solver::Summary summary;
    ceres::Solve(o, &problem_, &summary);
    return summary;
  }

  // Model signals over the whole log, segment by segment, at the current unknowns.
  std::vector<StateT<double>> trace() const {
    std::vector<StateT<double>> out;
    out.reserve(log_.size());
    std::vector<double> r;
    for (std::size_t s = 0; s < segments_.begin.size(); ++s) {
      r.resize(model_.residual_count(segments_.count[s], false));
      model_.evaluate<double>(z_.data(), offsets_.data(), states_[s].data(), nullptr, segments_.begin[s],
                              segments_.count[s], r.data(), &out);
    }
    return out;
  }

  PlantParams<double> params() const { return model_.params(z_.data()); }
  const std::array<double, kP>& z() const { return z_; }
  const std::array<double, 2>& offsets() const { return offsets_; }
  const Model& model() const { return model_; }
  ceres::Problem& problem() { return problem_; }
  double* z_block() { return z_.data(); }
  long segment_count() const { return static_cast<long>(segments_.begin.size()); }
  long residual_count() const {
    long m = 0;
    for (std::size_t s = 0; s < segments_.begin.size(); ++s)
      m += model_.residual_count(segments_.count[s], s + 1 < segments_.begin.size());
    return m;
  }
  long free_count() const { return std::count(options_.free.begin(), options_.free.end(), true); }
  long unknown_count() const { return free_count() + 5 * segment_count(); }
  // Row layout of the Jacobian: channel of each row, -1 for a continuity row.
  std::vector<int> row_channels() const {
    std::vector<int> rows;
    for (std::size_t s = 0; s < segments_.begin.size(); ++s) {
      for (long k = 0; k < segments_.count[s]; ++k)
        for (int c = 0; c < model_.channels; ++c) rows.push_back(c);
      if (s + 1 < segments_.begin.size()) rows.insert(rows.end(), 5, -1);
    }
    return rows;
  }

 private:
  void build() {
    std::vector<int> fixed;
    for (int i = 0; i < kP; ++i)
      if (!options_.free[i]) fixed.push_back(i);
    problem_.AddParameterBlock(z_.data(), kP, fixed.empty() ? nullptr : new ceres::SubsetManifold(kP, fixed));
    problem_.AddParameterBlock(offsets_.data(), 2);
    if (!options_.encoder_offsets) {
      problem_.SetParameterBlockConstant(offsets_.data());
    } else if (!model_.use_q) {
      problem_.SetManifold(offsets_.data(), new ceres::SubsetManifold(2, {1}));
    }
    for (auto& x : states_) problem_.AddParameterBlock(x.data(), 5);
    const std::size_t S = segments_.begin.size();
    for (std::size_t s = 0; s < S; ++s) {
      auto* cost = new SegmentCost{&model_, segments_.begin[s], segments_.count[s]};
      if (s + 1 < S) {
        auto* f = new ceres::AutoDiffCostFunction<SegmentCost, ceres::DYNAMIC, kP, 2, 5, 5>(
            cost, static_cast<int>(model_.residual_count(segments_.count[s], true)));
        problem_.AddResidualBlock(f, nullptr, z_.data(), offsets_.data(), states_[s].data(), states_[s + 1].data());
      } else {
        auto* f = new ceres::AutoDiffCostFunction<SegmentCost, ceres::DYNAMIC, kP, 2, 5>(
            cost, static_cast<int>(model_.residual_count(segments_.count[s], false)));
        problem_.AddResidualBlock(f, nullptr, z_.data(), offsets_.data(), states_[s].data());
      }
    }
  }

  const ExperimentLog& log_;
  IdentifyOptions options_;
  Segments segments_;
  Model model_;
  std::array<double, kP> z_{};
  std::array<double, 2> offsets_{};  // encoder zero offsets of theta and q, rad (nuisance)
  std::vector<StateT<double>> states_;
  std::array<double, 4> signal_rms_{}, sigma_{};
  ceres::Problem problem_;
};

// Residuals of the trace per channel (model - measured), and their statistics.
struct ChannelResiduals {
  std::array<std::vector<double>, 4> r;
};
ChannelResiduals residuals_of(const ExperimentLog& log, const std::vector<StateT<double>>& trace,
                              const std::array<double, 2>& offsets) {
  ChannelResiduals out;
  for (auto& v : out.r) v.reserve(trace.size());
  for (std::size_t k = 0; k < trace.size(); ++k) {
    out.r[kChI].push_back(trace[k][kI] - log.I[k]);
    out.r[kChOmega].push_back(trace[k][kOmega] - log.Omega[k]);
    out.r[kChTheta].push_back(trace[k][kTheta] + offsets[0] - log.theta[k]);
    if (log.has_q()) out.r[kChQ].push_back(trace[k][kQ] + offsets[1] - log.q[k]);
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
  BlockGram(int parameter_columns, int segments)
      : np_(parameter_columns), S_(segments), pp_(Eigen::MatrixXd::Zero(np_, np_)),
        ps_(Eigen::MatrixXd::Zero(np_, 5 * S_)), diag_(S_, Eigen::Matrix<double, 5, 5>::Zero()),
        off_(std::max(0, S_ - 1), Eigen::Matrix<double, 5, 5>::Zero()) {}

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
          const int sa = (ca - np_) / 5, sb = (cb - np_) / 5, ia = (ca - np_) % 5, ib = (cb - np_) % 5;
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
    const int n = np_ + 5 * S_;
    auto both = [&](int i, int j, double v) {
      t.emplace_back(i, j, v);
      if (i != j) t.emplace_back(j, i, v);
    };
    for (int i = 0; i < np_; ++i)
      for (int j = i; j < np_; ++j) both(i, j, pp_(i, j));
    for (int i = 0; i < np_; ++i)
      for (int j = 0; j < 5 * S_; ++j)
        if (ps_(i, j) != 0.0) both(i, np_ + j, ps_(i, j));
    for (int s = 0; s < S_; ++s)
      for (int i = 0; i < 5; ++i)
        for (int j = i; j < 5; ++j) both(np_ + 5 * s + i, np_ + 5 * s + j, diag_[s](i, j));
    for (int s = 0; s + 1 < S_; ++s)
      for (int i = 0; i < 5; ++i)
        for (int j = 0; j < 5; ++j) both(np_ + 5 * s + i, np_ + 5 * (s + 1) + j, off_[s](i, j));
    for (int i = 0; i < n; ++i) t.emplace_back(i, i, ridge);
    Eigen::SparseMatrix<double> m(n, n);
    m.setFromTriplets(t.begin(), t.end());
    return m;
  }

 private:
  int np_, S_;
  Eigen::MatrixXd pp_, ps_;  // upper triangle of pp_ used
  std::vector<Eigen::Matrix<double, 5, 5>> diag_, off_;
};

Statistics eigen_statistics(Fit& fit, const std::array<double, 4>& g) {
  Statistics st;
  ceres::CRSMatrix crs;
  ceres::Problem::EvaluateOptions eo;
  eo.apply_loss_function = false;
  if (!fit.problem().Evaluate(eo, nullptr, nullptr, nullptr, &crs)) return st;
  const std::vector<int> rows = fit.row_channels();
  const int S = static_cast<int>(fit.segment_count());
  const int np = crs.num_cols - 5 * S;
  if (static_cast<int>(rows.size()) != crs.num_rows || np < 0) return st;
  BlockGram plain(np, S), weighted(np, S);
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
bool ceres_covariance(Fit& fit, Eigen::MatrixXd& cov) {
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
  Fit fit(log, nominal, options);
  const SegmentCost cost{&fit.model(), begin, count};
  const int m = static_cast<int>(fit.model().residual_count(count, false));
  ceres::AutoDiffCostFunction<SegmentCost, ceres::DYNAMIC, kP, 2, 5> f(new SegmentCost(cost), m);
  SegmentJacobian out;
  out.residuals.resize(m);
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> jz(m, kP), jo(m, 2), jx(m, 5);
  const std::array<double, 2> offsets{0.0, 0.0};
  const double* parameters[] = {z.data(), offsets.data(), x0.data()};
  double* jacobians[] = {jz.data(), jo.data(), jx.data()};
  f.Evaluate(parameters, out.residuals.data(), jacobians);
  out.d_z = jz;
  out.d_x0 = jx;
  return out;
}

IdentifyResult identify(const ExperimentLog& log, const PlantParams<double>& nominal, const IdentifyOptions& options) {
  options.validate(nominal);
  const auto clock_start = std::chrono::steady_clock::now();
  IdentifyResult result;
  const auto m = members<double>();
  for (int i = 0; i < kP; ++i) {
    ParameterEstimate& e = result.parameters[i];
    e.initial = e.equation_error = e.value = nominal.*m[i];
    e.free = options.free[i];
    if (e.free) result.free_index.push_back(i);
  }

  // 1. Equation error: starting values.
  PlantParams<double> start = nominal;
  if (options.equation_error_start) {
    const EquationErrorEstimate ee = equation_error(log, nominal, options);
    start = ee.params;
    for (int i = 0; i < kP; ++i) result.parameters[i].equation_error = start.*m[i];
    for (const std::string& note : ee.notes) result.warnings.push_back(note);
  }
  if (!options.free[kKt]) start.Kt = start.KE;

  // 2. Output error, twice: with noise levels from the data's second differences, then with
  // the residuals' own levels (so each channel weighs by what it really carries).
  Fit fit(log, nominal, options);
  fit.set_start(start);
  const ceres::Solver::Summary first = fit.solve();
  std::vector<StateT<double>> trace = fit.trace();
  ChannelResiduals res = residuals_of(log, trace, fit.offsets());
  ceres::Solver::Summary second = first;
  int iterations = static_cast<int>(first.iterations.size());
  for (int pass = 0; pass < 4; ++pass) {
    std::array<double, 4> sigma = fit.sigma();
    double change = 0;
    for (int c = 0; c < fit.model().channels; ++c) {
      const double s = options.loss == Loss::None ? rms_of(res.r[c]) : mad_scale(res.r[c]);
      change = std::max(change, std::abs(std::log(std::max(s, 1e-300) / sigma[c])));
      sigma[c] = s;
    }
    if (pass > 0 && change < 0.05) break;  // the weights are the residuals' levels to 5 %
    fit.set_noise(sigma);
    if (options.should_stop && options.should_stop()) break;
    second = fit.solve();
    iterations += static_cast<int>(second.iterations.size());
    trace = fit.trace();
    res = residuals_of(log, trace, fit.offsets());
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

  result.identified = fit.params();
  result.theta_offset = fit.offsets()[0];
  result.q_offset = fit.offsets()[1];
  for (int i = 0; i < kP; ++i) result.parameters[i].value = result.identified.*m[i];
  result.I_sim.reserve(trace.size());
  for (const auto& x : trace) {
    result.I_sim.push_back(x[kI]);
    result.Omega_sim.push_back(x[kOmega]);
    result.theta_sim.push_back(x[kTheta] + fit.offsets()[0]);
    if (log.has_q()) result.q_sim.push_back(x[kQ] + fit.offsets()[1]);
  }

  // 3. Fit quality per channel.
  std::array<double, 4> g{1, 1, 1, 1};
  double chi2 = 0;
  long data_residuals = 0;
  const std::array<const std::vector<double>*, 4> measured{&log.I, &log.Omega, &log.theta, &log.q};
  for (int c = 0; c < fit.model().channels; ++c) {
    ChannelFit cf;
    cf.name = kChannelNames[c];
    cf.noise_std = fit.sigma()[c];
    cf.rms = rms_of(res.r[c]);
    const double spread = std_of(*measured[c]);
    cf.nrmse = spread > 0 ? cf.rms / spread : std::numeric_limits<double>::quiet_NaN();
    cf.autocorrelation = lag1_autocorrelation(res.r[c]);
    const double rho = std::clamp(cf.autocorrelation, 0.0, 0.99);
    g[c] = (1 + rho) / (1 - rho);
    for (double r : res.r[c]) chi2 += (r / cf.noise_std) * (r / cf.noise_std);
    data_residuals += static_cast<long>(res.r[c].size());
    result.fit.push_back(cf);
  }
  const long dof = std::max(1L, data_residuals - fit.unknown_count());
  const double s2 = chi2 / static_cast<double>(dof);

  // 4. Covariance, identifiability (skipped when stopped: the estimates stand, undetermined).
  const int nf = static_cast<int>(result.free_index.size());
  if (options.should_stop && options.should_stop()) {
    result.covariance_method = "none (interrupted)";
    result.correlation = Eigen::MatrixXd::Constant(nf, nf, std::numeric_limits<double>::quiet_NaN());
    for (int i : result.free_index) {
      result.parameters[i].determined = false;
      result.parameters[i].std_error = std::numeric_limits<double>::quiet_NaN();
    }
    result.warnings.push_back("interrupted: the fit stopped early and no standard errors were computed");
    sr.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - clock_start).count();
    return result;
  }
  const Statistics st = eigen_statistics(fit, g);
  Eigen::MatrixXd cov;
  const bool ceres_ok = ceres_covariance(fit, cov);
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
        names.push_back(fmt::format("{:+.2f} log {}", v[j], kParamInfo[result.free_index[j]].name));
      }
      const std::string how = null
                                  ? std::string("the Jacobian is rank deficient in this direction")
                                  : fmt::format("relative standard deviation {:.3g}", std::sqrt(std::max(lambda[d], 0.0)));
      result.warnings.push_back(fmt::format(
          "not identifiable: the data do not determine the combination {} ({}); "
          "fix one of these parameters or add an experiment that separates them", fmt::join(names, " "), how));
    }
  }
  result.correlation = Eigen::MatrixXd::Constant(nf, nf, std::numeric_limits<double>::quiet_NaN());
  for (int a = 0; a < nf; ++a) {
    ParameterEstimate& e = result.parameters[result.free_index[a]];
    const double rel = std::sqrt(var_z[a]);
    e.determined = !undetermined[a] && std::isfinite(rel);
    e.std_error = e.determined ? e.value * rel : std::numeric_limits<double>::quiet_NaN();
    if (e.determined && rel > 0.5)
      result.warnings.push_back(fmt::format("{}: standard error {:.0f} % of its value; the data hardly determine it",
                                            kParamInfo[result.free_index[a]].name, 100 * rel));
    for (int b = 0; b < nf; ++b)
      if (cov_z(a, a) > 0 && cov_z(b, b) > 0) result.correlation(a, b) = cov_z(a, b) / std::sqrt(cov_z(a, a) * cov_z(b, b));
  }
  for (int a = 0; a < nf; ++a)
    for (int b = a + 1; b < nf; ++b)
      if (!undetermined[a] && !undetermined[b] && std::abs(result.correlation(a, b)) > 0.99)
        result.warnings.push_back(fmt::format("{} and {} are correlated {:+.4f}: the data determine a combination of them better than either",
                                              kParamInfo[result.free_index[a]].name,
                                              kParamInfo[result.free_index[b]].name, result.correlation(a, b)));
  for (int i = 0; i < kP; ++i)
    if (!result.parameters[i].free) result.parameters[i].std_error = 0.0;
  if (!options.free[kKt]) result.parameters[kKt].std_error = result.parameters[kKE].std_error;
  sr.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - clock_start).count();
  return result;
}

}  // namespace fjtune::identification

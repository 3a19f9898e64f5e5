// Gain tuning: see tuning/include/fjtune/tuning/tuner.hpp.
#include "fjtune/tuning/tuner.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <iterator>
#include <memory>
#include <mutex>
#include <span>
#include <thread>
#include <nlopt.hpp>

#include "fjtune/batch.hpp"
#include "fjtune/error.hpp"
#include "fjtune/parallel.hpp"
#include "fjtune/random.hpp"
#include "fjtune/ranks.hpp"

namespace fjtune::tuning {

namespace {
constexpr double kDivergedViolation = 1e3;
}

Problem::Problem(const Config& config, ControllerKind controller, bool robust, Evaluator evaluator,
                 std::optional<int> joint)
    : base_(config.scenario), controller_(controller), robust_(robust), spec_(config.tuning),
      uncertainty_(config.uncertainty), joint_(joint), evaluator_(std::move(evaluator)) {
  base_.controller = controller;
  // The three-phase drive searched on its DC-equivalent (tuning.bldc, docs/model.md 11.8).
  if (spec_.bldc == "dc_equivalent") base_ = dc_equivalent(base_);
  if (spec_.loop.Ms && *spec_.loop.Ms == 0.0) spec_.loop.Ms.reset();  // tuning.constraints.Ms = 0: no bound
  const int n = base_.joints;
  if (joint_ && (*joint_ < 0 || *joint_ >= n))
    throw InputError(fmt::format("joint {} is not a joint of this arm: plant.joints = {} (joints 1 … {})", *joint_ + 1, n, n));
  for (const GainInfo& g : gains_of(controller))
    for (int j = 0; j < n; ++j) {
      gains_.push_back(g);
      gain_joints_.push_back(j);
      labels_.push_back(n == 1 ? std::string(g.name) : fmt::format("{}_{}", g.name, j + 1));
    }
  for (std::size_t i = 0; i < gains_.size(); ++i) {
    bounds_.push_back(spec_.effective_bounds(gains_[i]));  // the controller's own box unless given
    if (!bounds_.back().fixed && (!joint_ || *joint_ == gain_joints_[i])) free_.push_back(i);
  }
  for (std::size_t j = 0; j < kMetricInfo.size(); ++j)
    if (spec_.constraints[j]) constrained_.push_back(j);
  if (robust_) {
    const std::size_t k = uncertainty_.coordinates(n).size();
    if (uncertainty_.set == ScenarioSet::Corners && n > 1 && k > 12)
      throw InputError(fmt::format("uncertainty.set = \"corners\" on an arm of {} joints varies {} parameters (each varied "
                                   "parameter on every joint), 2^{} corners: at most 12; use uncertainty.set = \"samples\"",
                                   n, k, k));
    scenarios_ = scenario_deltas(uncertainty_, n);
  }
  // The search starts from the config's gains and reports them as "before": one outside the box
  // would be clipped silently, and the clipped point reported as the user's.
  for (std::size_t i : free_) {
    const GainBounds& b = bounds_[i];
    const double g = gain(base_, gains_[i], gain_joints_[i]);
    if (!(g >= b.lo && g <= b.hi))
      throw InputError(fmt::format("controller.{}.{}{} = {} lies outside tuning.bounds.{} = [{}, {}], where the search "
                                   "starts from it: widen the bounds or change the gain",
                                   to_string(controller), gains_[i].name,
                                   n == 1 ? std::string() : fmt::format("[{}]", gain_joints_[i] + 1), g, gains_[i].name, b.lo, b.hi));
  }
}

std::vector<double> Problem::initial_gains() const {
  std::vector<double> g;
  for (std::size_t i = 0; i < gains_.size(); ++i) {
    const GainBounds& b = bounds_[i];
    const double configured = gain(base_, gains_[i], gain_joints_[i]);
    // Another joint's gains (--joint) are held exactly at the config's values.
    if (joint_ && *joint_ != gain_joints_[i]) g.push_back(configured);
    else g.push_back(b.fixed ? b.lo : std::clamp(configured, b.lo, b.hi));
  }
  return g;
}

std::vector<double> Problem::gains_from_unit(const std::vector<double>& u) const {
  std::vector<double> g = initial_gains();
  for (std::size_t k = 0; k < free_.size(); ++k) {
    const GainBounds& b = bounds_[free_[k]];
    const double x = std::clamp(u[k], 0.0, 1.0);
    g[free_[k]] = b.lo > 0 ? b.lo * std::pow(b.hi / b.lo, x) : b.lo + (b.hi - b.lo) * x;
  }
  return g;
}

std::vector<double> Problem::unit_from_gains(const std::vector<double>& g) const {
  std::vector<double> u;
  for (std::size_t i : free_) {
    const GainBounds& b = bounds_[i];
    const double v = std::clamp(g[i], b.lo, b.hi);
    u.push_back(b.lo > 0 ? std::log(v / b.lo) / std::log(b.hi / b.lo) : (v - b.lo) / (b.hi - b.lo));
  }
  return u;
}

Scenario Problem::scenario_with(const std::vector<double>& g) const {
  Scenario s = base_;
  for (std::size_t i = 0; i < gains_.size(); ++i) gain(s, gains_[i], gain_joints_[i]) = g[i];
  return s;
}

double Problem::scenario_cost(const SimResult& r) const {
  return weighted_cost(r.metrics, r.status == RunStatus::Ok, r.t_stop, base_.simulation.t_end, spec_.weights);
}

std::vector<double> Problem::scenario_constraints(const SimResult& r) const {
  std::vector<double> c;
  for (std::size_t j : constrained_) {
    const double bound = *spec_.constraints[j];
    const double m = r.metrics.*kMetricInfo[j].member;
    double v = bound > 0 ? m / bound - 1.0 : m - bound;
    if (r.status != RunStatus::Ok || !std::isfinite(v)) v = kDivergedViolation;
    c.push_back(v);
  }
  return c;
}

std::vector<Scenario> Problem::runs_of(const Scenario& s) const {
  std::vector<Scenario> runs;
  if (robust_) {
    for (const Deltas& d : scenarios_) {
      Scenario si = s;
      perturb_plant(si.plant, s.nominal, s.joints, d);
      runs.push_back(std::move(si));
    }
  }
  runs.push_back(s);
  return runs;
}

Assessment Problem::assess(const std::vector<double>& g, const Ranks* ranks) const {
  if (evaluator_) return finish(evaluator_(g));
  // Robust: every plant of the set and the nominal plant in one lockstep batch (tuning.batch), the
  // same bits as one by one, on one thread (the chains that call this run in parallel already).
  if (robust_) return std::move(assess_all({g}, 1, ranks).front());
  // One plant: the scalar run (a batch of one lane is slower).
  const Scenario s = scenario_with(g);
  const SimResult run = simulate(s);
  return assessment_of(s, {}, std::span<const SimResult>(&run, 1));
}

std::vector<Assessment> Problem::assess_all(const std::vector<std::vector<double>>& gains, long threads,
                                            const Ranks* ranks) const {
  const long n = static_cast<long>(gains.size());
  std::vector<Assessment> out(gains.size());
  if (evaluator_) {
    parallel_for(n, threads, [&](long i) { out[static_cast<std::size_t>(i)] = finish(evaluator_(gains[static_cast<std::size_t>(i)])); });
    return out;
  }
  // Every candidate's runs (its plants, then its nominal plant) side by side: candidate i's are
  // [first[i], first[i + 1]).
  std::vector<Scenario> runs;
  std::vector<std::size_t> first{0};
  for (const std::vector<double>& g : gains) {
    std::vector<Scenario> mine = runs_of(scenario_with(g));
    std::move(mine.begin(), mine.end(), std::back_inserter(runs));
    first.push_back(runs.size());
  }
  // Across ranks, each runs its share and then holds every run's status, metrics and stop time.
  std::vector<SimResult> done(runs.size());
  run_shared(
      static_cast<long>(runs.size()), ranks,
      [&](long begin, long end) {
        if (spec_.batch == "off") {
          parallel_for(end - begin, threads,
                       [&](long i) { done[static_cast<std::size_t>(begin + i)] = simulate(runs[static_cast<std::size_t>(begin + i)]); });
          return;
        }
        BatchOptions bo;
        bo.threads = threads;
        std::vector<SimResult> mine =
            simulate_many(std::span<const Scenario>(runs.data() + begin, static_cast<std::size_t>(end - begin)), bo);
        std::move(mine.begin(), mine.end(), done.begin() + begin);
      },
      [&](ByteWriter& w, long i) {
        const SimResult& r = done[static_cast<std::size_t>(i)];
        w.put(r.status), w.put(r.metrics), w.put(r.t_stop);
      },
      [&](ByteReader& rd, long i) {
        SimResult& r = done[static_cast<std::size_t>(i)];
        rd.get(r.status), rd.get(r.metrics), rd.get(r.t_stop);
      });
  // The loop constraints' analysis is per candidate: in parallel too. A candidate's own scenario
  // is its last run.
  parallel_for(n, threads, [&](long i) {
    const auto k = static_cast<std::size_t>(i);
    const std::size_t plants = first[k + 1] - first[k] - 1;
    out[k] = assessment_of(runs[first[k + 1] - 1], std::span<const Scenario>(runs.data() + first[k], plants),
                           std::span<const SimResult>(done.data() + first[k], plants + 1));
  });
  return out;
}

// The assessment from a candidate's runs (runs_of's order: the plants, then the nominal plant).
Assessment Problem::assessment_of(const Scenario& s, std::span<const Scenario> plants,
                                  std::span<const SimResult> runs) const {
  const SimResult& nominal = runs.back();
  Assessment a;
  a.metrics = nominal.metrics;
  a.status = nominal.status;
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i) {
    const double term = spec_.weights[i] * (nominal.metrics.*kMetricInfo[i].member);
    a.terms[i] = std::isfinite(term) ? term : kDivergedCost;
  }
  if (!robust_) {
    a.cost = scenario_cost(nominal);
    a.constraint_values = scenario_constraints(nominal);
  } else {
    std::vector<double> costs;
    a.constraint_values.assign(constrained_.size(), -1e300);
    for (std::size_t k = 0; k + 1 < runs.size(); ++k) {  // the plants of the set
      const SimResult& r = runs[k];
      if (r.status != RunStatus::Ok) a.status = r.status;
      costs.push_back(scenario_cost(r));
      const std::vector<double> c = scenario_constraints(r);
      for (std::size_t j = 0; j < c.size(); ++j) a.constraint_values[j] = std::max(a.constraint_values[j], c[j]);
    }
    a.cost = aggregate(costs, uncertainty_.aggregate, uncertainty_.cvar_alpha);
    a.worst_scenario = std::max_element(costs.begin(), costs.end()) - costs.begin();
  }
  check_loop(a, s, plants);
  return finish(std::move(a));
}

namespace {
// The loop constraints' values (<= 0 where they hold) of one plant's linearised loop; none when
// the controller has no linearisation (SMC with phi = 0): nothing to check.
std::vector<double> loop_values(const TuningSpec::LoopConstraints& lc, const analysis::Margins& m, double Ts) {
  std::vector<double> v;
  if (!m.available) return v;
  if (lc.stable) {
    const double growth = std::log(m.spectral_radius) / Ts;  // 1/s
    v.push_back(100.0 * growth + (m.stable ? 0.0 : 1.0));
  }
  if (lc.phase_margin_deg) v.push_back(m.phase_margin_deg ? 1.0 - *m.phase_margin_deg / *lc.phase_margin_deg : -1.0);
  if (lc.gain_margin) v.push_back(m.gain_margin ? 1.0 - *m.gain_margin / *lc.gain_margin : -1.0);
  if (lc.Ms) v.push_back(m.Ms / *lc.Ms - 1.0);
  return v;
}
}  // namespace

// The loop constraints of [tuning.constraints] on the linearised loop at the hold: on the
// config's plant and (robust) on every plant of the set, the worst value of each counting.
void Problem::check_loop(Assessment& a, const Scenario& s, std::span<const Scenario> plants) const {
  const TuningSpec::LoopConstraints& lc = spec_.loop;
  if (!lc.any()) return;
  analysis::AnalysisOptions o;
  o.frequency_response = lc.needs_margins();
  o.grid_points = 600;  // the Monte Carlo's coarse grid: Ms is still the refined peak
  o.refine_points = 12;
  a.loop = analysis::margins_of(analysis::analyze_loop(s, o));
  a.loop_checked = true;
  a.loop_constraint_values = loop_values(lc, a.loop, s.simulation.Ts);
  if (plants.empty()) return;
  a.loop_worst_scenario.assign(a.loop_constraint_values.size(), -1);
  a.loop_worst.assign(a.loop_constraint_values.size(), a.loop);
  for (std::size_t k = 0; k < plants.size(); ++k) {
    const analysis::Margins m = analysis::margins_of(analysis::analyze_loop(plants[k], o));
    if (m.available && !m.stable) ++a.unstable_plants;
    const std::vector<double> v = loop_values(lc, m, s.simulation.Ts);
    for (std::size_t j = 0; j < v.size() && j < a.loop_constraint_values.size(); ++j)
      if (v[j] > a.loop_constraint_values[j]) {
        a.loop_constraint_values[j] = v[j];
        a.loop_worst_scenario[j] = static_cast<long>(k);
        a.loop_worst[j] = m;
      }
  }
}

Assessment Problem::finish(Assessment a) const {
  a.violation = 0.0;
  for (double v : a.constraint_values) a.violation += std::max(0.0, v);
  for (double v : a.loop_constraint_values) a.violation += std::max(0.0, v);
  a.feasible = a.violation == 0.0 && a.status == RunStatus::Ok;
  a.merit = a.cost + spec_.penalty_weight * a.violation;
  return a;
}

std::string to_string(TuneStatus s) {
  switch (s) {
    case TuneStatus::Ok: return "ok";
    case TuneStatus::Infeasible: return "infeasible";
    case TuneStatus::Interrupted: return "interrupted";
    case TuneStatus::TimeLimit: return "time_limit";
    case TuneStatus::Failed: return "failed";
  }
  return "?";
}

namespace {

using Clock = std::chrono::steady_clock;

bool takes_constraints(const std::string& algorithm) {
  return algorithm == "LN_COBYLA" || algorithm == "GN_ISRES";
}

nlopt::algorithm algorithm_of(const std::string& name) {
  if (name == "GN_CRS2_LM") return nlopt::GN_CRS2_LM;
  if (name == "GN_DIRECT_L") return nlopt::GN_DIRECT_L;
  if (name == "GN_ISRES") return nlopt::GN_ISRES;
  if (name == "GN_MLSL_LDS") return nlopt::GN_MLSL_LDS;
  if (name == "LN_BOBYQA") return nlopt::LN_BOBYQA;
  if (name == "LN_SBPLX") return nlopt::LN_SBPLX;
  if (name == "LN_NELDERMEAD") return nlopt::LN_NELDERMEAD;
  return nlopt::LN_COBYLA;
}

// The chains' evaluations in lockstep (tuning.batch on, several chains): each chain
// runs its NLopt search in its own thread and hands each point here; once every chain still
// searching has handed one, the last to arrive assesses them all with Problem::assess_all (one
// batch of every chain's runs on tuning.threads threads) and wakes the others. A chain's points
// depend only on its own assessments, and each is assess()'s bit for bit, so every chain takes the
// path it takes alone: the result is the one-chain-at-a-time result, whatever the thread count.
class Lockstep {
 public:
  // `ranks`: the rounds' own split (every rank runs every chain alike, so every rank forms the
  // same rounds, and each round's runs are shared across the ranks). Before each round, `stop`
  // (may be null) and the deadline end every chain of it, on every rank alike: two collectives a
  // round instead of two for each chain's point.
  Lockstep(const Problem& p, long chains, long threads, const Ranks* ranks, const std::atomic<bool>* stop,
           Clock::time_point deadline)
      : problem_(p), running_(chains), threads_(threads), ranks_(ranks), stop_(stop), deadline_(deadline) {}

  struct Result {
    Assessment assessment;
    bool stopped = false;    // by the stop flag: no assessment
    bool timed_out = false;  // by the time limit: no assessment
  };
  Result assess(long chain, const std::vector<double>& gains) {
    Request r{chain, &gains};
    std::unique_lock<std::mutex> lock(mutex_);
    pending_.push_back(&r);
    if (static_cast<long>(pending_.size()) == running_) run_round();
    else done_.wait(lock, [&] { return r.done; });
    if (r.error) std::rethrow_exception(r.error);
    return std::move(r.result);
  }

  // A chain whose search has ended: the rounds no longer wait for it.
  void leave() {
    const std::lock_guard<std::mutex> lock(mutex_);
    --running_;
    if (running_ > 0 && static_cast<long>(pending_.size()) == running_) run_round();
  }

 private:
  struct Request {
    long chain;
    const std::vector<double>* gains;
    Result result{};
    std::exception_ptr error{};
    bool done = false;
  };

  // Under the lock, with every running chain waiting in assess(). Never throws: whatever fails
  // reaches the chains as their requests' errors, and every request is answered.
  void run_round() {
    std::sort(pending_.begin(), pending_.end(), [](const Request* a, const Request* b) { return a->chain < b->chain; });
    try {
      const bool stopped = any_rank(ranks_, stop_ && stop_->load());
      const bool timed_out = !stopped && any_rank(ranks_, Clock::now() > deadline_);
      if (stopped || timed_out) {
        for (Request* r : pending_) r->result.stopped = stopped, r->result.timed_out = timed_out;
      } else {
        std::vector<std::vector<double>> gains;
        for (const Request* r : pending_) gains.push_back(*r->gains);
        try {
          std::vector<Assessment> a = problem_.assess_all(gains, threads_, ranks_);
          for (std::size_t i = 0; i < a.size(); ++i) pending_[i]->result.assessment = std::move(a[i]);
        } catch (...) {
          // As one by one: only the chain whose point fails sees the error (a test evaluator is
          // called again for each point of the round).
          for (Request* r : pending_) {
            try {
              r->result.assessment = problem_.assess(*r->gains);
            } catch (...) {
              r->error = std::current_exception();
            }
          }
        }
      }
    } catch (...) {
      for (Request* r : pending_)
        if (!r->error) r->error = std::current_exception();
    }
    finish_round();
  }

  void finish_round() {
    for (Request* r : pending_) r->done = true;
    pending_.clear();
    done_.notify_all();
  }

  const Problem& problem_;
  long running_;
  long threads_;
  const Ranks* ranks_;
  const std::atomic<bool>* stop_;
  Clock::time_point deadline_;
  std::mutex mutex_;
  std::condition_variable done_;
  std::vector<Request*> pending_;
};

// One chain: its own history, best point and the cached assessment of the last point.
struct Chain {
  Chain(const Problem& p, long k, Clock::time_point d, const std::atomic<bool>* s, Progress* pr, const Ranks* r,
        bool across)
      : problem(p), start(k), deadline(d), stop(s), progress(pr), ranks(r), across_ranks(across) {}
  const Problem& problem;
  long start;
  Clock::time_point deadline;
  const std::atomic<bool>* stop;
  Progress* progress;
  const Ranks* ranks;  // this chain's own (null: one process, or in lockstep, where the rounds make the collectives)
  bool across_ranks;   // run by every rank alike (under mpirun)
  Lockstep* lockstep = nullptr;  // set: its points are assessed in the chains' rounds
  std::vector<Evaluation> history;
  std::string stage;
  bool native_constraints = false;
  std::vector<double> cached_u;
  Assessment cached;
  std::vector<double> best_u;
  double best_merit = 1e300;
  bool stopped = false;      // by the stop flag
  bool timed_out = false;    // by the time limit
  bool local_failed = false; // the local stage ended in an NLopt error
  std::string error;

  const Assessment& at(const std::vector<double>& u, bool record) {
    if (u == cached_u && !record) return cached;
    const std::vector<double> gains = problem.gains_from_unit(u);
    if (lockstep) {
      // The round looks at the stop flag and the deadline, once for all its chains.
      Lockstep::Result r = lockstep->assess(start, gains);
      stopped = r.stopped, timed_out = r.timed_out;
      if (stopped || timed_out) throw nlopt::forced_stop();
      cached_u = u;
      cached = std::move(r.assessment);
    } else {
      // Across ranks, any rank's stop or deadline stops every rank at the same evaluation.
      if (any_rank(ranks, stop && stop->load())) {
        stopped = true;
        throw nlopt::forced_stop();
      }
      if (any_rank(ranks, Clock::now() > deadline)) {
        timed_out = true;
        throw nlopt::forced_stop();
      }
      cached_u = u;
      cached = problem.assess(gains, ranks);
    }
    history.push_back({start, stage, gains, cached});
    if (cached.merit < best_merit) best_merit = cached.merit, best_u = u;
    if (progress) {
      progress->evaluations.fetch_add(1);
      double seen = progress->best_merit.load();
      while (cached.merit < seen && !progress->best_merit.compare_exchange_weak(seen, cached.merit)) {
      }
    }
    return cached;
  }

  static double objective(unsigned n, const double* x, double*, void* data) {
    auto* self = static_cast<Chain*>(data);
    const Assessment& a = self->at(std::vector<double>(x, x + n), true);
    return self->native_constraints ? (a.status == RunStatus::Ok ? a.cost : a.merit) : a.merit;
  }

  struct ConstraintRef {
    Chain* chain;
    std::size_t j;
  };
  static double constraint(unsigned n, const double* x, double*, void* data) {
    auto* ref = static_cast<ConstraintRef*>(data);
    const Assessment& a = ref->chain->at(std::vector<double>(x, x + n), false);
    const std::size_t metrics = a.constraint_values.size();
    if (ref->j < metrics) return a.constraint_values[ref->j];
    // The loop constraints follow; none when the controller has no linearisation.
    return ref->j - metrics < a.loop_constraint_values.size() ? a.loop_constraint_values[ref->j - metrics] : -1.0;
  }

  void run_stage(const std::string& name, long evaluations, std::vector<double> x0, double step) {
    const auto n = static_cast<unsigned>(problem.dimension());
    if (n == 0 || evaluations < 1 || name == "none") return;
    stage = name.rfind("GN_", 0) == 0 ? "global" : "local";
    nlopt::opt opt(algorithm_of(name), n);
    opt.set_lower_bounds(std::vector<double>(n, 0.0));
    opt.set_upper_bounds(std::vector<double>(n, 1.0));
    opt.set_min_objective(&Chain::objective, this);
    opt.set_maxeval(static_cast<int>(evaluations));
    // NLopt's own clock differs from rank to rank: across ranks the deadline is at()'s alone (in
    // lockstep, the round's), so that every rank's chain ends at the same point.
    const double remaining = std::chrono::duration<double>(deadline - Clock::now()).count();
    if (!across_ranks) opt.set_maxtime(std::max(1e-3, remaining));
    nlopt::opt local(nlopt::LN_BOBYQA, n);  // MLSL's own local searches
    if (name == "GN_MLSL_LDS") {
      local.set_xtol_rel(1e-3);
      local.set_maxeval(static_cast<int>(std::max(20L, evaluations / 10)));
      opt.set_local_optimizer(local);
    }
    if (stage == "local") {
      opt.set_xtol_rel(problem.spec().xtol_rel);
      opt.set_ftol_rel(problem.spec().ftol_rel);
      opt.set_initial_step(step);
    }
    const std::size_t constraints = problem.constrained_metrics().size() + problem.loop_constraint_count();
    native_constraints = takes_constraints(name) && constraints > 0;
    std::vector<ConstraintRef> refs;
    if (native_constraints) {
      refs.reserve(constraints);
      for (std::size_t j = 0; j < constraints; ++j) {
        refs.push_back({this, j});
        opt.add_inequality_constraint(&Chain::constraint, &refs.back(), 0.0);
      }
    }
    double f = 0;
    try {
      opt.optimize(x0, f);
    } catch (const nlopt::forced_stop&) {
    } catch (const nlopt::roundoff_limited&) {
    } catch (const std::exception& e) {
      error = fmt::format("{} (start {}): {}", name, start, e.what());
      if (stage == "local") local_failed = true;
    }
    native_constraints = false;
  }
};

}  // namespace

TuneResult tune(const Problem& problem, const std::atomic<bool>* stop, Progress* progress, const Ranks* ranks) {
  const TuningSpec& spec = problem.spec();
  TuneResult result;
  const bool deterministic_global = spec.global_algorithm == "GN_DIRECT_L";
  result.starts = deterministic_global ? 1 : spec.starts;
  result.algorithm = spec.global_algorithm == "none" ? spec.local_algorithm
                     : spec.local_algorithm == "none" ? spec.global_algorithm
                                                      : spec.global_algorithm + " + " + spec.local_algorithm;
  const std::vector<double> initial = problem.initial_gains();
  result.initial = problem.assess(initial, ranks);
  const Clock::time_point deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(spec.time_limit));

  std::vector<Chain> chains;
  chains.reserve(static_cast<std::size_t>(result.starts));
  // Batched (tuning.batch), the chains run in lockstep: each round assesses every chain's next
  // point in one batch (Lockstep). One by one, they run as independent threads.
  const bool lockstep = spec.batch != "off" && result.starts > 1;
  // The collectives run in threads: in lockstep the rounds', otherwise each chain's, each on its
  // own split of the ranks, made in the same order on every rank.
  std::unique_ptr<Ranks> round_ranks = ranks && lockstep ? ranks->split() : nullptr;
  std::vector<std::unique_ptr<Ranks>> chain_ranks;
  for (long k = 0; ranks && !lockstep && k < result.starts; ++k) chain_ranks.push_back(ranks->split());
  for (long k = 0; k < result.starts; ++k)
    chains.emplace_back(problem, k, deadline, stop, progress,
                        chain_ranks.empty() ? nullptr : chain_ranks[static_cast<std::size_t>(k)].get(), ranks != nullptr);
  const auto run_chain = [&](long k) {
    Chain& chain = chains[static_cast<std::size_t>(k)];
    nlopt::srand(spec.seed * 1000003ULL + static_cast<unsigned long>(k));
    std::vector<double> x0 = problem.unit_from_gains(initial);
    if (k > 0) {  // other starts begin from seeded random points
      Rng rng(spec.seed, 1000 + static_cast<std::uint64_t>(k));
      for (double& u : x0) u = rng.uniform();
    }
    chain.best_u = x0;
    chain.run_stage(spec.global_algorithm, spec.global_evaluations, x0, 0.0);
    if (!chain.stopped && !chain.timed_out)
      chain.run_stage(spec.local_algorithm, spec.local_evaluations, chain.best_u,
                      spec.global_algorithm == "none" ? 0.1 : 0.02);
  };
  if (lockstep) {
    Lockstep rounds(problem, result.starts, spec.threads, round_ranks.get(), stop, deadline);
    std::vector<std::exception_ptr> errors(static_cast<std::size_t>(result.starts));
    std::vector<std::thread> pool;
    try {
      for (long k = 0; k < result.starts; ++k) {
        chains[static_cast<std::size_t>(k)].lockstep = &rounds;
        pool.emplace_back([&, k] {
          try {
            run_chain(k);
          } catch (...) {
            errors[static_cast<std::size_t>(k)] = std::current_exception();
          }
          rounds.leave();
        });
      }
    } catch (...) {  // a thread that could not start: the rounds stop waiting for its chain and the later ones
      for (long k = static_cast<long>(pool.size()); k < result.starts; ++k) rounds.leave();
      for (std::thread& t : pool) t.join();
      throw;
    }
    for (std::thread& t : pool) t.join();
    for (const std::exception_ptr& e : errors)
      if (e) std::rethrow_exception(e);
  } else {
    parallel_for(result.starts, spec.threads, run_chain);
  }

  // With tuning.constraints.stable a candidate whose linearised loop is unstable never wins,
  // whatever its merit: stable first, then merit.
  const bool refuse_unstable = spec.loop.stable;
  const auto better = [&](const Assessment& a, const Assessment& b) {
    if (refuse_unstable && a.loop_unstable() != b.loop_unstable()) return !a.loop_unstable();
    return a.merit < b.merit;
  };
  result.history.push_back({0, "initial", initial, result.initial});
  result.gains = initial;
  result.best = result.initial;
  if (result.initial.loop_unstable()) ++result.rejected_unstable;
  if (result.initial.loop_checked && !result.initial.loop.available && problem.joints() > 1)
    result.loop_unchecked = result.initial.loop.why_not;
  bool stopped = false, timed_out = false;
  bool every_local_failed = spec.local_algorithm != "none" && problem.dimension() > 0;
  for (Chain& chain : chains) {
    every_local_failed = every_local_failed && chain.local_failed;
    stopped = stopped || chain.stopped;
    timed_out = timed_out || chain.timed_out;
    if (!chain.error.empty()) result.message += (result.message.empty() ? "" : "; ") + chain.error;
    for (Evaluation& e : chain.history) {
      if (e.assessment.loop_unstable()) ++result.rejected_unstable;
      if (better(e.assessment, result.best)) {
        result.best = e.assessment;
        result.gains = e.gains;
        result.best_start = e.start;
      }
      result.history.push_back(std::move(e));
    }
  }
  // A best point that breaks a constraint is never "ok", nor "time_limit" (which exits 0).
  if (stopped) result.status = TuneStatus::Interrupted;
  else if (result.history.size() == 1 && !result.message.empty()) result.status = TuneStatus::Failed;
  else if (!result.best.feasible) result.status = TuneStatus::Infeasible;
  else if (timed_out) result.status = TuneStatus::TimeLimit;
  else if (every_local_failed) result.status = TuneStatus::Failed;  // the polish never ran: not "ok"
  if (timed_out && result.status == TuneStatus::Infeasible)
    result.message += std::string(result.message.empty() ? "" : "; ") + "the time limit ended the search (tuning.time_limit)";
  if (refuse_unstable && result.best.loop_unstable()) {
    result.status = TuneStatus::Infeasible;
    result.message += std::string(result.message.empty() ? "" : "; ") +
                      "no candidate had a stable linearised loop at the hold (tuning.constraints.stable)";
  }
  return result;
}

}  // namespace fjtune::tuning

// Robustness analyses: see robustness/include/fjtune/robustness/robustness.hpp.
#include "fjtune/robustness/robustness.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <mutex>

#include "fjtune/batch.hpp"
#include "fjtune/error.hpp"
#include "fjtune/parallel.hpp"
#include "fjtune/ranks.hpp"
#include "fjtune/uncertainty.hpp"

namespace fjtune::robustness {
namespace {

constexpr double kDivergedMargin = -1e3;
constexpr int kMarginGrid = 10;   // grid points a side before the bisection
constexpr int kMarginDepth = 3;   // bisection steps per batch of the margin search

bool stopped(const std::atomic<bool>* stop) { return stop && stop->load(); }

Summary summarise(std::vector<double> v) {
  Summary s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.count = static_cast<long>(v.size());
  auto q = [&](double p) {  // linear interpolation between order statistics
    const double x = p * static_cast<double>(v.size() - 1);
    const std::size_t i = static_cast<std::size_t>(std::floor(x));
    const double f = x - static_cast<double>(i);
    return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
  };
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  s.min = v.front();
  s.max = v.back();
  s.p5 = q(0.05);
  s.p25 = q(0.25);
  s.p50 = q(0.5);
  s.p75 = q(0.75);
  s.p95 = q(0.95);
  return s;
}

// Unit-cube coordinates of the varied parameters <-> deltas.
Deltas deltas_from_unit(const std::vector<double>& u, const std::vector<UncertainParam>& varied,
                        const std::vector<std::pair<double, double>>& box, const UncertaintySpec& spec) {
  Deltas d{};
  for (std::size_t j = 0; j < varied.size(); ++j) d[varied[j]] = box[j].first + (box[j].second - box[j].first) * u[j];
  return tied(d, spec);
}
std::vector<double> unit_from_deltas(const Deltas& d, const std::vector<UncertainParam>& varied,
                                     const std::vector<std::pair<double, double>>& box) {
  std::vector<double> u(varied.size());
  for (std::size_t j = 0; j < varied.size(); ++j)
    u[j] = std::clamp((d[varied[j]] - box[j].first) / (box[j].second - box[j].first), 0.0, 1.0);
  return u;
}

struct SearchState {
  const Candidate* candidate = nullptr;
  const Config* config = nullptr;
  const std::vector<UncertainParam>* varied = nullptr;
  const std::vector<std::pair<double, double>>* box = nullptr;
  bool margin = false;  // minimise the margin, else maximise the cost
  const std::atomic<bool>* stop = nullptr;
  std::atomic<long>* progress = nullptr;
  long evaluations = 0;
  double best = -std::numeric_limits<double>::infinity();  // badness: cost, or -margin
  Deltas best_deltas{};
  Outcome best_outcome;
};

double badness(const Outcome& o, bool margin) { return margin ? -o.margin : o.cost; }

double objective(unsigned n, const double* u, double*, void* data) {
  auto* s = static_cast<SearchState*>(data);
  if (stopped(s->stop)) throw nlopt::forced_stop();
  const Deltas d = deltas_from_unit(std::vector<double>(u, u + n), *s->varied, *s->box, s->config->uncertainty);
  const Outcome o = evaluate(*s->candidate, d, *s->config);
  ++s->evaluations;
  if (s->progress) ++*s->progress;
  const double b = badness(o, s->margin);
  if (b > s->best) {
    s->best = b;
    s->best_deltas = d;
    s->best_outcome = o;
  }
  return -b;  // NLopt minimises
}

// DIRECT-L over the box (deterministic), then BOBYQA from the worse of its best point and the
// worst Monte Carlo draw; the answer is the worst point seen, the draw included.
WorstCase search_worst(const Candidate& c, const Config& config, const std::vector<UncertainParam>& varied,
                       const std::vector<std::pair<double, double>>& box, bool margin, const Deltas& worst_draw,
                       const Outcome& worst_draw_outcome, const std::atomic<bool>* stop, std::atomic<long>* progress) {
  SearchState s;
  s.candidate = &c;
  s.config = &config;
  s.varied = &varied;
  s.box = &box;
  s.margin = margin;
  s.stop = stop;
  s.progress = progress;
  s.best = badness(worst_draw_outcome, margin);
  s.best_deltas = worst_draw;
  s.best_outcome = worst_draw_outcome;
  const double from_draw = s.best;
  const unsigned n = static_cast<unsigned>(varied.size());
  if (n > 0) {
    try {
      nlopt::opt global(nlopt::GN_DIRECT_L, n);
      global.set_lower_bounds(std::vector<double>(n, 0.0));
      global.set_upper_bounds(std::vector<double>(n, 1.0));
      global.set_min_objective(objective, &s);
      global.set_maxeval(static_cast<int>(config.robustness.worst_evaluations));
      std::vector<double> u(n, 0.5);
      double f = 0;
      global.optimize(u, f);
    } catch (const nlopt::forced_stop&) {
    } catch (const std::exception&) {  // a failed stage leaves the best point so far
    }
    if (!stopped(stop)) {
      try {
        nlopt::opt local(nlopt::LN_BOBYQA, n);
        local.set_lower_bounds(std::vector<double>(n, 0.0));
        local.set_upper_bounds(std::vector<double>(n, 1.0));
        local.set_min_objective(objective, &s);
        local.set_maxeval(static_cast<int>(std::max(10L, config.robustness.worst_evaluations / 3)));
        local.set_initial_step(0.05);
        local.set_xtol_rel(1e-4);
        std::vector<double> u = unit_from_deltas(s.best_deltas, varied, box);
        double f = 0;
        local.optimize(u, f);
      } catch (const nlopt::forced_stop&) {
      } catch (const std::exception&) {
      }
    }
  }
  WorstCase w;
  w.objective = margin ? "margin" : "cost";
  w.deltas = s.best_deltas;
  w.outcome = s.best_outcome;
  w.evaluations = s.evaluations;
  w.from_monte_carlo = !(s.best > from_draw);
  return w;
}

}  // namespace

Analyses parse_analyses(const std::string& list) {
  Analyses a{false, false, false, false};
  bool* flags[] = {&a.sweeps, &a.monte_carlo, &a.worst, &a.margins};
  std::string valid;
  for (std::string_view n : kAnalysisNames) valid += (valid.empty() ? "" : ", ") + std::string(n);
  std::size_t start = 0, count = 0;
  while (start <= list.size()) {
    const std::size_t comma = std::min(list.find(',', start), list.size());
    const std::string name = list.substr(start, comma - start);
    start = comma + 1;
    const auto it = std::find(kAnalysisNames.begin(), kAnalysisNames.end(), name);
    if (it == kAnalysisNames.end())
      throw InputError("--analyses " + list + ": " + (name.empty() ? std::string("an empty entry") : "unknown analysis '" + name + "'") +
                       " (a comma-separated list of " + valid + ")");
    bool& flag = *flags[it - kAnalysisNames.begin()];
    if (flag) throw InputError("--analyses " + list + ": '" + name + "' appears twice");
    flag = true;
    ++count;
  }
  if (count == 0) throw InputError("--analyses: no analysis given (a comma-separated list of " + valid + ")");
  return a;
}

std::vector<std::string> analysis_names(const Analyses& a) {
  const bool flags[] = {a.sweeps, a.monte_carlo, a.worst, a.margins};
  std::vector<std::string> out;
  for (std::size_t i = 0; i < kAnalysisNames.size(); ++i)
    if (flags[i]) out.emplace_back(kAnalysisNames[i]);
  return out;
}

std::pair<double, double> box_of(const ParamUncertainty& u) {
  if (u.distribution == Distribution::LogNormal) return {1.0 / (1.0 + u.range) - 1.0, u.range};
  return {-u.range, u.range};
}

double spec_margin(const Metrics& m, RunStatus status, const RobustnessSpec& spec) {
  if (status != RunStatus::Ok) return kDivergedMargin;
  double margin = std::numeric_limits<double>::infinity();
  bool any = false;
  for (std::size_t i = 0; i < kMetricInfo.size(); ++i) {
    if (!spec.spec[i]) continue;
    any = true;
    double value = m.*kMetricInfo[i].member;
    if (kMetricInfo[i].name == "final_e_q") value = std::abs(value);  // signed; the bound is on its size
    const double bound = *spec.spec[i];
    const double slack = bound > 0 ? 1.0 - value / bound : bound - value;
    margin = std::min(margin, std::isfinite(slack) ? slack : kDivergedMargin);
  }
  return any ? margin : 1.0;
}

double stability_margin(const analysis::Margins& m, double Ts) {
  if (!m.available || m.stable) return std::numeric_limits<double>::infinity();
  return -1.0 - 100.0 * std::max(0.0, std::log(m.spectral_radius) / Ts);
}

namespace {
Scenario perturbed_scenario(const Candidate& candidate, const Deltas& d) {
  Scenario s = candidate.scenario;
  perturb_plant(s.plant, s.nominal, s.joints, d);
  return s;
}
// The outcome of a run of scenario s (evaluate's, and the batched Monte Carlo's), with the spec's
// stability rule on s's linearised loop at the hold: `loop` when the caller has analysed it (the
// Monte Carlo), else its eigenvalues only (cheap beside the run; the same verdict).
Outcome outcome_of(SimResult& r, const Scenario& s, const Config& config, SimResult* run,
                   const analysis::Margins* loop = nullptr) {
  Outcome o;
  o.status = r.status;
  o.metrics = r.metrics;
  o.cost = weighted_cost(r.metrics, r.status == RunStatus::Ok, r.t_stop, s.simulation.t_end, config.tuning.weights);
  o.margin = spec_margin(r.metrics, r.status, config.robustness);
  if (config.robustness.stable) {
    analysis::AnalysisOptions eigenvalues_only;
    eigenvalues_only.frequency_response = false;
    o.stability = stability_margin(loop ? *loop : analysis::margins_of(analysis::analyze_loop(s, eigenvalues_only)), s.simulation.Ts);
    o.margin = std::min(o.margin, o.stability);
  }
  o.ran = true;
  if (run) *run = std::move(r);
  return o;
}

// An outcome's bytes for another rank (ranks.hpp): every field, the loop's reason included.
void put(ByteWriter& w, const Outcome& o) {
  w.put(o.status), w.put(o.metrics), w.put(o.cost), w.put(o.margin), w.put(o.stability), w.put(o.ran);
  const analysis::Margins& m = o.loop;
  w.put(m.available), w.put(m.why_not), w.put(m.stable), w.put(m.spectral_radius), w.put(m.slowest_time_constant);
  w.put(m.has_frequency_response), w.put(m.phase_margin_deg), w.put(m.crossover_hz), w.put(m.gain_margin);
  w.put(m.phase_crossover_hz), w.put(m.gain_margin_low), w.put(m.Ms);
}
void get(ByteReader& r, Outcome& o) {
  r.get(o.status), r.get(o.metrics), r.get(o.cost), r.get(o.margin), r.get(o.stability), r.get(o.ran);
  analysis::Margins& m = o.loop;
  r.get(m.available), r.get(m.why_not), r.get(m.stable), r.get(m.spectral_radius), r.get(m.slowest_time_constant);
  r.get(m.has_frequency_response), r.get(m.phase_margin_deg), r.get(m.crossover_hz), r.get(m.gain_margin);
  r.get(m.phase_crossover_hz), r.get(m.gain_margin_low), r.get(m.Ms);
}
void put(ByteWriter& w, const WorstCase& c) {
  w.put(c.objective), w.put(c.deltas), put(w, c.outcome), w.put(c.evaluations), w.put(c.from_monte_carlo);
}
void get(ByteReader& r, WorstCase& c) {
  r.get(c.objective), r.get(c.deltas), get(r, c.outcome), r.get(c.evaluations), r.get(c.from_monte_carlo);
}

// Runs of scenarios (in order) on `threads` threads, as one lockstep batch ("exact"; "fast" is the
// same) or one by one ("off").
std::vector<SimResult> run_all(const std::vector<Scenario>& scenarios, const RobustnessSpec& rs, long threads,
                               long log_every, const std::atomic<bool>* stop) {
  if (rs.batch == "off") {
    std::vector<SimResult> runs(scenarios.size());
    parallel_for(static_cast<long>(scenarios.size()), threads, [&](long i) {
      if (!stopped(stop)) runs[static_cast<std::size_t>(i)] = simulate(scenarios[static_cast<std::size_t>(i)], {log_every});
    });
    return runs;
  }
  BatchOptions bo;
  bo.threads = threads;
  bo.log_every = log_every;
  bo.stop = stop;
  return simulate_many(scenarios, bo);
}
}  // namespace

bool Analysis::any_draw_finished() const {
  for (std::size_t c = 0; c < monte_carlo.size(); ++c)
    for (const Outcome& o : monte_carlo[c])
      if (o.ran && o.status == RunStatus::Ok) return true;
  return false;
}

Outcome evaluate(const Candidate& candidate, const Deltas& d, const Config& config, long log_every, SimResult* run) {
  const Scenario s = perturbed_scenario(candidate, d);
  SimResult r = simulate(s, {log_every});
  return outcome_of(r, s, config, run);
}

// The crossings and the Ms peak are refined from this grid to analyze's values
// (Robustness.EveryDrawsLoopMarginsAreAnalyzes: within 1e-6; 3e-10 seen over 1,600 draws, with
// grids as sparse as 200 and 8).
analysis::AnalysisOptions monte_carlo_grid() {
  analysis::AnalysisOptions o;
  o.grid_points = 300;
  o.refine_points = 10;
  return o;
}

namespace {
// The linearised loop of a (perturbed) scenario at the hold, on the Monte Carlo's grid or analyze's.
analysis::Margins margins_at(const Scenario& s, bool fine) {
  return analysis::margins_of(analysis::analyze_loop(s, fine ? analysis::AnalysisOptions{} : monte_carlo_grid()));
}
}  // namespace

analysis::Margins loop_margins(const Candidate& candidate, const Deltas& d, bool fine) {
  return margins_at(perturbed_scenario(candidate, d), fine);
}

Margin find_margin(const Candidate& candidate, std::size_t param, const Config& config) {
  return find_margin(candidate, UncertainParam{param, 0, std::string(kParamInfo[param].name)}, config);
}

// The spec at 0, then along each side the first of kMarginGrid grid points where it fails, then
// bisection between it and the last point that held, to 1e-3 of the limit. The runs go in
// batches (robustness.batch; "off": one by one), with the sequential search's answer bit for bit:
// the point at 0 and both sides' whole grids in one batch (the first failing point of each side
// read off it), then rounds of kMarginDepth bisection steps, both sides together: a round
// evaluates every midpoint the next kMarginDepth steps could visit (the tree of brackets, each
// midpoint computed as the sequential step computes it, 0.5 (ok + bad)) and walks the tree by the
// outcomes, stopping where the sequential loop stops. Three steps cost one batch of 7 lanes a side
// instead of three runs one after another.
Margin find_margin(const Candidate& candidate, const UncertainParam& param, const Config& config) {
  const double limit = config.robustness.margin_limit;
  Margin m;
  m.computed = true;
  auto holds_at = [&](const std::vector<double>& deltas) {
    m.runs += static_cast<long>(deltas.size());
    std::vector<Scenario> sc;
    for (const double delta : deltas) {
      Deltas d{};
      d[param] = delta;
      sc.push_back(perturbed_scenario(candidate, tied(d, config.uncertainty)));
    }
    // One thread: the margins' jobs run in parallel already.
    std::vector<SimResult> runs = run_all(sc, config.robustness, 1, 0, nullptr);
    std::vector<bool> out;
    for (std::size_t i = 0; i < sc.size(); ++i) out.push_back(outcome_of(runs[i], sc[i], config, nullptr).meets_spec());
    return out;
  };
  std::vector<double> first{0.0};
  for (int side : {-1, 1})
    for (int k = 1; k <= kMarginGrid; ++k) first.push_back(side * limit * k / kMarginGrid);
  const std::vector<bool> at_grid = holds_at(first);
  if (!at_grid[0]) {
    m.fails_at_nominal = true;
    return m;
  }
  struct Side {
    double ok = 0.0, bad = std::numeric_limits<double>::quiet_NaN();
    bool searching() const { return !std::isnan(bad); }
  };
  Side sides[2];
  for (int s = 0; s < 2; ++s) {
    for (int k = 1; k <= kMarginGrid; ++k) {
      const std::size_t i = static_cast<std::size_t>(1 + s * kMarginGrid + (k - 1));
      if (at_grid[i]) {
        sides[s].ok = first[i];
      } else {
        sides[s].bad = first[i];
        break;
      }
    }
    if (!sides[s].searching()) (s == 0 ? m.lower_open : m.upper_open) = true;
  }
  const double tolerance = 1e-3 * limit;
  auto open = [&](double ok, double bad) { return std::abs(bad - ok) > tolerance; };
  constexpr int kNodes = (1 << kMarginDepth) - 1;  // the bracket tree, heap order: node i's children 2i+1 (fails), 2i+2 (holds)
  for (;;) {
    std::vector<double> mids;
    std::array<std::array<long, kNodes>, 2> slot{};  // index into mids, or -1
    for (int s = 0; s < 2; ++s) {
      std::array<double, kNodes> ok{}, bad{};
      slot[s].fill(-1);
      if (!sides[s].searching() || !open(sides[s].ok, sides[s].bad)) continue;
      ok[0] = sides[s].ok, bad[0] = sides[s].bad;
      for (int i = 0; i < kNodes; ++i) {
        if (i > 0) {
          const int parent = (i - 1) / 2;
          if (slot[s][parent] < 0) continue;
          const double mid = mids[static_cast<std::size_t>(slot[s][parent])];
          const bool held = i == 2 * parent + 2;
          ok[i] = held ? mid : ok[parent];
          bad[i] = held ? bad[parent] : mid;
          if (!open(ok[i], bad[i])) continue;
        }
        slot[s][i] = static_cast<long>(mids.size());
        mids.push_back(0.5 * (ok[i] + bad[i]));
      }
    }
    if (mids.empty()) break;
    const std::vector<bool> held = holds_at(mids);
    for (int s = 0; s < 2; ++s) {
      for (int i = 0; i < kNodes && slot[s][i] >= 0;) {
        const double mid = mids[static_cast<std::size_t>(slot[s][i])];
        const bool h = held[static_cast<std::size_t>(slot[s][i])];
        (h ? sides[s].ok : sides[s].bad) = mid;
        i = h ? 2 * i + 2 : 2 * i + 1;
      }
    }
  }
  m.lower = sides[0].ok;
  m.upper = sides[1].ok;
  return m;
}

Analysis analyse(const std::vector<Candidate>& candidates, const Config& config, const std::atomic<bool>* stop,
                 std::atomic<long>* progress, const Analyses& which, const Ranks* ranks) {
  const RobustnessSpec& rs = config.robustness;
  const UncertaintySpec& us = config.uncertainty;
  const long threads = rs.threads;
  const std::size_t C = candidates.size();
  Analysis a;
  a.ran = which;
  for (const Candidate& c : candidates) a.labels.push_back(c.label);
  a.joints = candidates.front().scenario.joints;
  a.varied = us.coordinates(a.joints);
  for (const UncertainParam& u : a.varied) a.box.push_back(box_of(us.params[u.param]));
  auto tick = [&] {
    if (progress) ++*progress;
  };
  // A stop every rank takes alike (at the collective points only: between rounds and analyses).
  auto halted = [&] { return any_rank(ranks, stopped(stop)); };

  // Nominal runs.
  a.nominal.resize(C);
  a.nominal_message.resize(C);
  parallel_for(static_cast<long>(C), threads, [&](long c) {
    SimResult run;
    a.nominal[c] = evaluate(candidates[c], Deltas{}, config, 0, &run);
    a.nominal_message[c] = run.message;
    a.nominal[c].loop = loop_margins(candidates[c], Deltas{}, true);
    if (!ranks || ranks->rank() == 0) tick();  // every rank runs them: counted once
  });

  // 1. One-at-a-time sweeps.
  const long P = rs.sweep_points;
  for (std::size_t j = 0; which.sweeps && j < a.varied.size(); ++j) {
    Sweep s;
    s.param = a.varied[j];
    for (long k = 0; k < P; ++k) s.deltas.push_back(a.box[j].first + (a.box[j].second - a.box[j].first) * k / (P - 1));
    s.outcomes.assign(C, std::vector<Outcome>(P));
    a.sweeps.push_back(std::move(s));
  }
  const long sweep_jobs = static_cast<long>(a.sweeps.size() * C) * P;
  // Job = (sweep j, candidate c, point k), k fastest.
  struct SweepJob {
    long j, c, k;
  };
  auto sweep_job = [&](long job) { return SweepJob{job / (P * static_cast<long>(C)), (job / P) % static_cast<long>(C), job % P}; };
  auto sweep_outcome = [&](long job) -> Outcome& {
    const SweepJob x = sweep_job(job);
    return a.sweeps[x.j].outcomes[x.c][x.k];
  };
  auto sweep_scenario = [&](long job) {
    const SweepJob x = sweep_job(job);
    Deltas d{};
    d[a.sweeps[x.j].param] = a.sweeps[x.j].deltas[x.k];
    return perturbed_scenario(candidates[x.c], tied(d, us));
  };
  run_shared(
      sweep_jobs, ranks,
      [&](long begin, long end) {  // every point of this rank's share in one batch
        std::vector<Scenario> scenarios;
        for (long job = begin; job < end; ++job) scenarios.push_back(sweep_scenario(job));
        std::vector<SimResult> runs = run_all(scenarios, rs, rs.threads, 0, stop);
        if (stopped(stop)) return;  // (some were skipped: none is kept)
        for (long job = begin; job < end; ++job) {
          sweep_outcome(job) = outcome_of(runs[job - begin], scenarios[job - begin], config, nullptr);
          tick();
        }
      },
      [&](ByteWriter& w, long job) { put(w, sweep_outcome(job)); },
      [&](ByteReader& r, long job) { get(r, sweep_outcome(job)); });

  // 2. Monte Carlo, with the envelopes: each draw's log thinned to the envelope's time points.
  // The draws go in rounds, and the draws, outcomes and envelope rows grow a round at a time:
  // a stop ends the analysis between rounds (and between the batches of a round), and a large
  // --samples costs no memory before it is run.
  const long N = which.monte_carlo ? rs.samples : 0;
  a.monte_carlo.assign(C, {});
  const Scenario& base = candidates.front().scenario;
  const long n_samples = base.sample_count();
  const long E = std::max(2L, std::min(rs.envelope_points, n_samples + 1));
  const long log_every = std::max(1L, n_samples / (E - 1));
  const long rows = n_samples / log_every + 1;
  const long J = a.joints;
  // [candidate * J + joint][draw * rows + row]
  std::vector<std::vector<float>> q_rows(C * J), e_rows(C * J);
  // Draw i of candidate c from its run: the envelope's rows.
  auto record = [&](long i, long c, SimResult& run) {
    const long logged = static_cast<long>(run.log.size()) / J;  // rows of each joint
    for (long j = 0; j < J; ++j) {
      const double Nr = candidates[c].scenario.plant[static_cast<std::size_t>(j)].N;
      for (long r = 0; r < rows; ++r) {
        // A run that diverged keeps its last value (its tail is the divergence).
        const LogRow& row = logged == 0 ? LogRow{} : run.log[static_cast<std::size_t>(std::min(r, logged - 1) * J + j)];
        q_rows[c * J + j][i * rows + r] = static_cast<float>(row.q);
        e_rows[c * J + j][i * rows + r] = static_cast<float>((row.theta_ref - row.theta) / Nr);
      }
    }
    tick();
  };
  // Each rank runs its share of a round's draws ("exact" and "fast" in lockstep batches,
  // include/fjtune/batch.hpp; "exact" gives evaluate()'s results bit for bit, and so the same
  // numbers as "off"), then every rank receives every draw's outcomes and envelope rows.
  const long round = 256;
  bool halt = false;
  for (long i0 = 0; i0 < N && !halt; i0 += round) {
    const long n = std::min(round, N - i0);
    for (long i = i0; i < i0 + n; ++i) a.samples.push_back(sample_deltas(us, i, a.joints));
    for (auto& v : a.monte_carlo) v.resize(static_cast<std::size_t>(i0 + n));
    for (auto* rows_of : {&q_rows, &e_rows})
      for (auto& v : *rows_of) v.resize(static_cast<std::size_t>((i0 + n) * rows));
    run_shared(
        n, ranks,
        [&](long begin, long end) {
          std::vector<Scenario> scenarios;
          for (long i = i0 + begin; i < i0 + end; ++i)
            for (std::size_t c = 0; c < C; ++c) scenarios.push_back(perturbed_scenario(candidates[c], a.samples[i]));
          std::vector<SimResult> runs = run_all(scenarios, rs, rs.threads, log_every, stop);
          parallel_for((end - begin) * static_cast<long>(C), threads, [&](long job) {
            if (stopped(stop)) return;  // (then some runs were skipped, and none is recorded)
            const long i = i0 + begin + job / static_cast<long>(C), c = job % static_cast<long>(C);
            SimResult& run = runs[static_cast<std::size_t>(job)];
            const Scenario& drawn = scenarios[static_cast<std::size_t>(job)];
            const analysis::Margins loop = margins_at(drawn, false);
            a.monte_carlo[c][i] = outcome_of(run, drawn, config, nullptr, &loop);
            a.monte_carlo[c][i].loop = loop;
            record(i, c, run);
          });
        },
        [&](ByteWriter& w, long k) {
          const long i = i0 + k;
          for (std::size_t c = 0; c < C; ++c) put(w, a.monte_carlo[c][i]);
          for (auto* rows_of : {&q_rows, &e_rows})
            for (const auto& v : *rows_of)
              for (long r = 0; r < rows; ++r) w.put(v[i * rows + r]);
        },
        [&](ByteReader& rd, long k) {
          const long i = i0 + k;
          for (std::size_t c = 0; c < C; ++c) get(rd, a.monte_carlo[c][i]);
          for (auto* rows_of : {&q_rows, &e_rows})
            for (auto& v : *rows_of)
              for (long r = 0; r < rows; ++r) rd.get(v[i * rows + r]);
        });
    halt = halted();
  }
  a.interrupted = halt || halted();
  if (a.interrupted) {  // keep the longest prefix of draws that every candidate completed
    const long drawn = static_cast<long>(a.samples.size());
    long done = 0;
    while (done < drawn && std::all_of(a.monte_carlo.begin(), a.monte_carlo.end(), [&](const auto& v) { return v[done].ran; })) ++done;
    a.samples.resize(done);
    for (auto& v : a.monte_carlo) v.resize(done);
  }
  const long M = static_cast<long>(a.samples.size());
  a.envelope.joints = a.joints;
  if (which.monte_carlo) {
    for (long r = 0; r < rows; ++r) a.envelope.t.push_back(static_cast<double>(r * log_every) * base.simulation.Ts);
    a.envelope.q.resize(C * J);
    a.envelope.motor_error.resize(C * J);
  }
  for (std::size_t c = 0; which.monte_carlo && c < C * J; ++c) {
    for (auto* env : {&a.envelope.q[c], &a.envelope.motor_error[c]})
      for (auto& band : *env) band.resize(rows);
    std::vector<double> column(M);
    for (long r = 0; r < rows; ++r) {
      for (long i = 0; i < M; ++i) column[i] = q_rows[c][i * rows + r];
      Summary s = summarise(column);
      a.envelope.q[c][0][r] = s.p5;
      a.envelope.q[c][1][r] = s.p50;
      a.envelope.q[c][2][r] = s.p95;
      for (long i = 0; i < M; ++i) column[i] = e_rows[c][i * rows + r];
      s = summarise(column);
      a.envelope.motor_error[c][0][r] = s.p5;
      a.envelope.motor_error[c][1][r] = s.p50;
      a.envelope.motor_error[c][2][r] = s.p95;
    }
  }
  // Statistics.
  for (std::size_t c = 0; c < C; ++c) {
    std::array<Summary, kMetricInfo.size()> ms;
    for (std::size_t m = 0; m < kMetricInfo.size(); ++m) {
      std::vector<double> v;
      for (const Outcome& o : a.monte_carlo[c])
        if (o.status == RunStatus::Ok) v.push_back(o.metrics.*kMetricInfo[m].member);
      ms[m] = summarise(v);
    }
    a.metric_summary.push_back(ms);
    std::vector<double> costs;
    long met = 0, diverged = 0;
    for (const Outcome& o : a.monte_carlo[c]) {
      costs.push_back(o.cost);
      met += o.meets_spec();
      diverged += o.status != RunStatus::Ok;
    }
    a.cost_summary.push_back(summarise(costs));
    // No draw: no probability (NaN), not 0 %.
    a.spec_probability.push_back(M > 0 ? static_cast<double>(met) / static_cast<double>(M) : Summary::kNone);
    a.divergence_rate.push_back(M > 0 ? static_cast<double>(diverged) / static_cast<double>(M) : Summary::kNone);
    std::vector<double> Ms;
    long linearised = 0, unstable = 0;
    for (const Outcome& o : a.monte_carlo[c]) {
      if (!o.loop.available) continue;
      ++linearised;
      if (!o.loop.stable) ++unstable;
      else Ms.push_back(o.loop.Ms);
    }
    a.Ms_summary.push_back(summarise(Ms));
    a.unstable_rate.push_back(linearised > 0 ? static_cast<double>(unstable) / static_cast<double>(linearised) : Summary::kNone);
    a.stable_probability.push_back(linearised > 0 ? 1.0 - a.unstable_rate.back() : Summary::kNone);
    a.linearised_draws.push_back(linearised);
  }
  a.win_rate.assign(C, std::vector<double>(C, 0.0));
  for (std::size_t x = 0; x < C; ++x)
    for (std::size_t y = 0; y < C; ++y) {
      long wins = 0;
      // A draw on which both diverged (or failed) is no win for either: their costs are only
      // the divergence penalty (issue 26: the win rates were read off those alone).
      for (long i = 0; i < M; ++i) {
        const Outcome &ox = a.monte_carlo[x][i], &oy = a.monte_carlo[y][i];
        if (ox.status != RunStatus::Ok && oy.status != RunStatus::Ok) continue;
        wins += ox.cost < oy.cost;
      }
      a.win_rate[x][y] = M > 0 ? static_cast<double>(wins) / static_cast<double>(M) : Summary::kNone;
    }

  // 3. Worst cases (each search is sequential and deterministic; the searches run in parallel,
  // and across the ranks).
  a.worst_cost.resize(which.worst ? C : 0);
  a.worst_margin.resize(which.worst ? C : 0);
  auto worst_of = [&](long job) -> WorstCase& { return (job % 2 == 1 ? a.worst_margin : a.worst_cost)[static_cast<std::size_t>(job / 2)]; };
  run_shared(
      which.worst ? static_cast<long>(2 * C) : 0L, ranks,
      [&](long begin, long end) {
        parallel_for(end - begin, threads, [&](long k) {
          const long job = begin + k;
          const std::size_t c = static_cast<std::size_t>(job / 2);
          const bool margin = job % 2 == 1;
          std::size_t worst = 0;
          for (std::size_t i = 1; i < a.monte_carlo[c].size(); ++i)
            if (badness(a.monte_carlo[c][i], margin) > badness(a.monte_carlo[c][worst], margin)) worst = i;
          const Deltas draw = a.samples.empty() ? Deltas{} : a.samples[worst];
          const Outcome draw_outcome = a.samples.empty() ? a.nominal[c] : a.monte_carlo[c][worst];
          worst_of(job) = search_worst(candidates[c], config, a.varied, a.box, margin, draw, draw_outcome, stop, progress);
        });
      },
      [&](ByteWriter& w, long job) { put(w, worst_of(job)); },
      [&](ByteReader& r, long job) { get(r, worst_of(job)); });

  // 4. Margins.
  const std::size_t V = a.varied.size();
  a.margins.assign(which.margins ? C : 0, std::vector<Margin>(V));
  auto margin_of = [&](long job) -> Margin& { return a.margins[static_cast<std::size_t>(job) / V][static_cast<std::size_t>(job) % V]; };
  run_shared(
      which.margins ? static_cast<long>(C * V) : 0L, ranks,
      [&](long begin, long end) {
        parallel_for(end - begin, threads, [&](long k) {
          if (stopped(stop)) return;
          const std::size_t job = static_cast<std::size_t>(begin + k);
          margin_of(begin + k) = find_margin(candidates[job / V], a.varied[job % V], config);
          if (progress) *progress += margin_of(begin + k).runs;  // every run of the search
        });
      },
      [&](ByteWriter& w, long job) { w.put(margin_of(job)); },
      [&](ByteReader& r, long job) { r.get(margin_of(job)); });
  a.interrupted = a.interrupted || halted();
  return a;
}

}  // namespace fjtune::robustness

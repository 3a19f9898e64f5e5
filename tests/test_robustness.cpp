// Robustness analyses: a zero error is the nominal run, the draws and statistics do not depend on
// the thread count, margins are confirmed by runs either side, the worst case is no better than any
// draw, and the report is well formed with every figure it references.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <unistd.h>

#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/report/output.hpp"
#include "fjtune/report/robustness.hpp"
#include "fjtune/robustness/robustness.hpp"

namespace fjtune::robustness {
namespace {

namespace fs = std::filesystem;

// A small analysis: few draws, short searches.
Config small_config(long threads = 0) {
  return load_config(std::nullopt, {"robustness.samples=24", "robustness.sweep_points=5", "robustness.worst_evaluations=40",
                                    fmt::format("robustness.threads={}", threads)});
}

std::vector<Candidate> both(const Config& c) { return report::robustness_candidates(c, "pi,smc", {}); }

// The PI an earlier study tuned without a loop constraint: its linearised hold is unstable on the
// nominal plant: `pi` with those gains.
Candidate pi_unstable_at_the_hold(Candidate pi) {
  pi.label = "pi_unstable";
  CascadePi::Gains& g = pi.scenario.gains_of<CascadePi>();
  g.kp_theta = 541.5;
  g.kp_omega = 0.0135;
  g.ki_omega = 7.151;
  return pi;
}

bool same(const Outcome& a, const Outcome& b) {
  if (a.status != b.status || a.cost != b.cost || a.margin != b.margin) return false;
  for (const MetricInfo& m : kMetricInfo)
    if (a.metrics.*m.member != b.metrics.*m.member) return false;
  return true;
}

TEST(Robustness, AZeroErrorReproducesTheNominalRunExactly) {
  const Config c = small_config();
  for (const Candidate& cand : both(c)) {
    const SimResult direct = simulate(cand.scenario);
    const Outcome o = evaluate(cand, Deltas{}, c);
    for (const MetricInfo& m : kMetricInfo) EXPECT_EQ(o.metrics.*m.member, direct.metrics.*m.member) << m.name;
  }
}

TEST(Robustness, DrawsDependOnlyOnSeedAndIndex) {
  const Config c = small_config();
  const Deltas d5 = sample_deltas(c.uncertainty, 5);
  UncertaintySpec more = c.uncertainty;
  more.samples = 1000;
  EXPECT_EQ(d5, sample_deltas(more, 5));
  EXPECT_EQ(d5[param_index("Kt")], d5[param_index("KE")]);  // Kt follows KE
  UncertaintySpec other = c.uncertainty;
  other.seed = 2;
  EXPECT_NE(d5, sample_deltas(other, 5));
}

TEST(Robustness, SameSamplesAndStatisticsWithOneAndTwoThreads) {
  const Config c1 = small_config(1), c2 = small_config(2);
  const Analysis a = analyse(both(c1), c1), b = analyse(both(c2), c2);
  ASSERT_EQ(a.samples, b.samples);
  for (std::size_t c = 0; c < 2; ++c) {
    for (std::size_t i = 0; i < a.samples.size(); ++i) EXPECT_TRUE(same(a.monte_carlo[c][i], b.monte_carlo[c][i])) << i;
    EXPECT_EQ(a.cost_summary[c].p50, b.cost_summary[c].p50);
    EXPECT_EQ(a.spec_probability[c], b.spec_probability[c]);
    EXPECT_TRUE(same(a.worst_cost[c].outcome, b.worst_cost[c].outcome));
    EXPECT_EQ(a.worst_cost[c].deltas, b.worst_cost[c].deltas);
    for (std::size_t j = 0; j < a.varied.size(); ++j) {
      EXPECT_EQ(a.margins[c][j].lower, b.margins[c][j].lower);
      EXPECT_EQ(a.margins[c][j].upper, b.margins[c][j].upper);
    }
    for (std::size_t k = 0; k < a.envelope.t.size(); ++k) EXPECT_EQ(a.envelope.q[c][1][k], b.envelope.q[c][1][k]);
  }
  EXPECT_EQ(a.win_rate, b.win_rate);
}

TEST(Robustness, WorstCaseIsAtLeastAsBadAsEveryDraw) {
  const Config c = small_config();
  const Analysis a = analyse(both(c), c);
  for (std::size_t k = 0; k < 2; ++k) {
    for (const Outcome& o : a.monte_carlo[k]) {
      EXPECT_GE(a.worst_cost[k].outcome.cost, o.cost);
      EXPECT_LE(a.worst_margin[k].outcome.margin, o.margin);
    }
    // And it is a real point of the box: replaying its deltas gives its outcome.
    EXPECT_TRUE(same(evaluate(both(c)[k], a.worst_cost[k].deltas, c), a.worst_cost[k].outcome));
    for (std::size_t j = 0; j < a.varied.size(); ++j) {
      EXPECT_GE(a.worst_cost[k].deltas[a.varied[j]], a.box[j].first - 1e-12);
      EXPECT_LE(a.worst_cost[k].deltas[a.varied[j]], a.box[j].second + 1e-12);
    }
  }
}

TEST(Robustness, MarginsAreConfirmedJustInsideAndJustOutside) {
  // The payload mass and the friction: the PI's spec breaks within ±90 % for these.
  Config c = small_config();
  const Candidate pi = both(c)[0];
  int confirmed = 0;
  for (const char* name : {"m1", "f", "K"}) {
    std::size_t p = 0;
    while (kParamInfo[p].name != name) ++p;
    const Margin m = find_margin(pi, p, c);
    ASSERT_FALSE(m.fails_at_nominal);
    auto holds = [&](double d) {
      Deltas x{};
      x[p] = d;
      return evaluate(pi, tied(x, c.uncertainty), c).meets_spec();
    };
    const double eps = 2e-3 * c.robustness.margin_limit;
    for (const auto& [edge, open, side] : {std::tuple{m.lower, m.lower_open, -1.0}, std::tuple{m.upper, m.upper_open, 1.0}}) {
      EXPECT_TRUE(holds(edge)) << name;
      if (open) {
        EXPECT_NEAR(std::abs(edge), c.robustness.margin_limit, 1e-12) << name;
      } else {
        EXPECT_FALSE(holds(edge + side * eps)) << name << " just outside " << edge;
        ++confirmed;
      }
    }
  }
  EXPECT_GE(confirmed, 2);  // at least two finite margins were checked
}

// The margin search written plainly, one run at a time: the spec at 0, then along each side the
// first of 10 grid points where it fails, then bisection between it and the last that held.
// m.runs counts its runs; `steps` the bisection steps of the longer side.
Margin sequential_margin(const Candidate& candidate, const UncertainParam& param, const Config& config, long* steps = nullptr) {
  Margin m;
  m.computed = true;
  if (steps) *steps = 0;
  auto holds = [&](double delta) {
    ++m.runs;
    Deltas d{};
    d[param] = delta;
    return evaluate(candidate, tied(d, config.uncertainty), config).meets_spec();
  };
  if (!holds(0.0)) {
    m.fails_at_nominal = true;
    return m;
  }
  const double limit = config.robustness.margin_limit;
  for (int side : {-1, 1}) {
    double ok = 0.0, bad = std::numeric_limits<double>::quiet_NaN();
    for (int k = 1; k <= 10; ++k) {
      const double delta = side * limit * k / 10;
      if (holds(delta)) {
        ok = delta;
      } else {
        bad = delta;
        break;
      }
    }
    if (std::isnan(bad)) {
      (side < 0 ? m.lower_open : m.upper_open) = true;
    } else {
      long n = 0;
      while (std::abs(bad - ok) > 1e-3 * limit) {
        const double mid = 0.5 * (ok + bad);
        (holds(mid) ? ok : bad) = mid;
        ++n;
      }
      if (steps) *steps = std::max(*steps, n);
    }
    (side < 0 ? m.lower : m.upper) = ok;
  }
  return m;
}

// find_margin (both grids in one batch, then three bisection steps per batch; or the same runs one
// by one) finds the plain sequential search's margins bit for bit, over every varied parameter of
// both controllers. It runs every point the sequential search runs and more (the whole grid,
// every midpoint of a round's bracket tree), at most 21 + 14 a round, and says how many; the
// analysis's progress counts them all.
TEST(Robustness, MarginSearchIsTheSequentialSearchBatchedOrNot) {
  Config c = small_config();
  const std::vector<Candidate> cands = both(c);
  int finite = 0;
  for (const Candidate& cand : cands)
    for (const UncertainParam& u : c.uncertainty.coordinates(1)) {
      long steps = 0;
      const Margin one = sequential_margin(cand, u, c, &steps);
      for (const char* batch : {"exact", "off"}) {
        c.robustness.batch = batch;
        const Margin found = find_margin(cand, u, c);
        const std::string what = cand.label + " " + u.name + " (" + batch + ")";
        const long rounds = (steps + 2) / 3;
        EXPECT_GE(found.runs, one.runs) << what;
        EXPECT_LE(found.runs, 21 + 14 * rounds) << what;
        EXPECT_GE(found.runs, 21) << what;  // the point at 0 and both grids, in one batch
        EXPECT_EQ(std::memcmp(&one.lower, &found.lower, sizeof(double)), 0) << what << ": " << one.lower << " vs " << found.lower;
        EXPECT_EQ(std::memcmp(&one.upper, &found.upper, sizeof(double)), 0) << what << ": " << one.upper << " vs " << found.upper;
        EXPECT_EQ(one.lower_open, found.lower_open) << what;
        EXPECT_EQ(one.upper_open, found.upper_open) << what;
        EXPECT_EQ(one.fails_at_nominal, found.fails_at_nominal) << what;
        EXPECT_TRUE(found.computed) << what;
      }
      finite += !one.lower_open + !one.upper_open;
    }
  EXPECT_GE(finite, 2) << "some margins end inside the limit, so the bisection ran";
  std::atomic<long> progress{0};
  c.robustness.batch = "exact";
  const Analysis a = analyse(cands, c, nullptr, &progress, Analyses{false, false, false, true});
  long runs = static_cast<long>(cands.size());  // the nominal runs
  for (const auto& per_candidate : a.margins)
    for (const Margin& m : per_candidate) runs += m.runs;
  EXPECT_EQ(progress.load(), runs);
  EXPECT_GT(runs, static_cast<long>(cands.size() * c.uncertainty.coordinates(1).size()) * 21);
}

TEST(Robustness, SpecMarginIsTheSmallestRelativeSlack) {
  RobustnessSpec s;
  s.spec.fill(std::nullopt);
  Metrics m;
  m.peak_current = 6.0;
  m.max_abs_e_q = 0.09;
  s.spec[metric_index("peak_current")] = 8.0;
  s.spec[metric_index("max_abs_e_q")] = 0.06;
  EXPECT_DOUBLE_EQ(spec_margin(m, RunStatus::Ok, s), 1.0 - 0.09 / 0.06);
  EXPECT_LT(spec_margin(m, RunStatus::Diverged, s), -100);
}

bool balanced(const std::string& html) {
  // Outside inline SVG, these tags open and close in order.
  std::string text;  // std::regex recurses per character: strip the (large) SVGs by hand
  for (std::size_t at = 0;;) {
    const std::size_t open = html.find("<svg", at);
    text += html.substr(at, open == std::string::npos ? std::string::npos : open - at);
    if (open == std::string::npos) break;
    const std::size_t close = html.find("</svg>", open);
    if (close == std::string::npos) return false;
    at = close + 6;
  }
  std::vector<std::string> stack;
  const std::regex tag("<(/?)(html|head|body|title|style|table|tr|td|th|p|ul|li|h1|h2|h3|h4|figure|figcaption|code|strong|a|em)[ >]");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), tag); it != std::sregex_iterator(); ++it) {
    const std::string name = (*it)[2];
    if ((*it)[1] == "") {
      stack.push_back(name);
    } else {
      if (stack.empty() || stack.back() != name) return false;
      stack.pop_back();
    }
  }
  return stack.empty();
}

TEST(Robustness, ReportIsWellFormedAndEveryFigureItReferencesExists) {
  const Config c = small_config();
  const std::vector<Candidate> cands = both(c);
  const Analysis a = analyse(cands, c);
  const fs::path dir = fs::temp_directory_path() / ("fjtune_robustness_report_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  report::RobustnessReport rep;
  {
    report::OutputFolder folder(dir, false);
    rep = report::write_robustness_report(folder, "", cands, a, c, {}, {}, "test");
    folder.commit();
  }
  std::ifstream in(dir / "report.html");
  std::stringstream s;
  s << in.rdbuf();
  const std::string html = s.str();
  EXPECT_TRUE(balanced(html));
  EXPECT_EQ(html.find("missing)"), std::string::npos);
  EXPECT_TRUE(rep.missing_figures.empty());
  const std::regex image("!\\[[^\\]]*\\]\\(([^)]+)\\)");
  int images = 0;
  for (auto it = std::sregex_iterator(rep.markdown.begin(), rep.markdown.end(), image); it != std::sregex_iterator(); ++it, ++images)
    EXPECT_TRUE(fs::exists(dir / (*it)[1].str())) << (*it)[1];
  EXPECT_GE(images, 6);
  // Inline SVG: the HTML stands alone.
  EXPECT_GE(std::count(html.begin(), html.end(), '\n'), 100);
  EXPECT_NE(html.find("<svg"), std::string::npos);
  for (const char* f : {"samples.csv", "summary.json", "report.md", "config.toml", "candidates/pi.toml", "candidates/smc.toml"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  // samples.csv: index, d_<param>..., then <controller>.<metric> for every metric of every controller.
  std::ifstream csv(dir / "samples.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("index,d_R,d_L,", 0), 0u) << header;
  for (const MetricInfo& m : kMetricInfo) {
    EXPECT_NE(header.find(",pi." + std::string(m.name)), std::string::npos) << m.name;
    EXPECT_NE(header.find(",smc." + std::string(m.name)), std::string::npos) << m.name;
  }
  fs::remove_all(dir);
}

TEST(Robustness, RefusesBadCandidatesAndSpecs) {
  const Config c = small_config();
  EXPECT_THROW(report::robustness_candidates(c, "pi,lqr", {}), InputError);
  EXPECT_THROW(report::robustness_candidates(c, "pi,pi", {}), InputError);
  EXPECT_THROW(load_config(std::nullopt, {"robustness.margin_limit=1.5"}), InputError);
  EXPECT_THROW(load_config(std::nullopt, {"spec.peak_currnt=3"}), InputError);
  const Config none = load_config(std::nullopt, {"spec.peak_current=\"none\""});
  EXPECT_FALSE(none.robustness.spec[metric_index("peak_current")].has_value());
  EXPECT_TRUE(Config{}.robustness.spec[metric_index("peak_current")].has_value());
}


// The Monte Carlo records the linearised loop of every draw: the fine analysis on the nominal
// plant, Ms of the stable draws (the coarse grid within 1 % of the fine one) and the fraction of
// unstable draws, which the study's tuned PI (unstable at the hold on the nominal plant) raises.
TEST(Robustness, MonteCarloRecordsMsAndTheFractionOfUnstableLoops) {
  const Config c = small_config();
  std::vector<Candidate> cands = both(c);
  cands.push_back(pi_unstable_at_the_hold(cands.front()));
  const Analysis a = analyse(cands, c);
  ASSERT_EQ(a.Ms_summary.size(), 3u);
  for (std::size_t k = 0; k < cands.size(); ++k) {
    Scenario s = cands[k].scenario;
    s.plant = s.nominal;
    const analysis::LoopAnalysis fine = analysis::analyze_loop(s);
    EXPECT_EQ(a.nominal[k].loop.stable, fine.stable) << a.labels[k];
    EXPECT_NEAR(a.nominal[k].loop.Ms, fine.Ms, 1e-9 * fine.Ms) << a.labels[k];
    EXPECT_NEAR(loop_margins(cands[k], Deltas{}).Ms, fine.Ms, 0.01 * fine.Ms) << a.labels[k];
    EXPECT_EQ(a.linearised_draws[k], static_cast<long>(a.samples.size()));
    long unstable = 0;
    for (const Outcome& o : a.monte_carlo[k]) unstable += o.loop.stable ? 0 : 1;
    EXPECT_DOUBLE_EQ(a.unstable_rate[k], static_cast<double>(unstable) / static_cast<double>(a.samples.size()));
  }
  EXPECT_FALSE(a.nominal[2].loop.stable);
  EXPECT_GT(a.unstable_rate[2], a.unstable_rate[0]);
  EXPECT_GE(a.Ms_summary[0].min, 1.0);
}


// spec.stable (on by default): a plant whose linearised loop at the hold is unstable fails the
// spec although its 2 s run meets every metric bound; the Monte Carlo gives P(stable), and no
// unstable draw counts as meeting the spec.
TEST(Robustness, ADrawUnstableAtTheHoldFailsTheSpec) {
  Config c = small_config();
  ASSERT_TRUE(c.robustness.stable);
  const Candidate tuned = pi_unstable_at_the_hold(both(c).front());
  ASSERT_FALSE(loop_margins(tuned, Deltas{}).stable);
  const Outcome with_rule = evaluate(tuned, Deltas{}, c);
  EXPECT_EQ(with_rule.status, RunStatus::Ok);
  EXPECT_FALSE(with_rule.meets_spec());
  EXPECT_LE(with_rule.margin, -1.0);
  Config off = c;
  off.robustness.stable = false;
  const Outcome without = evaluate(tuned, Deltas{}, off);
  EXPECT_TRUE(without.meets_spec());  // the metrics alone accept it
  EXPECT_EQ(without.cost, with_rule.cost);
  EXPECT_EQ(without.margin, spec_margin(without.metrics, without.status, off.robustness));

  Analyses mc_only;
  mc_only.sweeps = mc_only.worst = mc_only.margins = false;
  const Analysis a = analyse({tuned, both(c).back()}, c, nullptr, nullptr, mc_only);
  ASSERT_EQ(a.stable_probability.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    long stable = 0, met = 0;
    for (const Outcome& o : a.monte_carlo[k]) {
      ASSERT_TRUE(o.loop.available);
      stable += o.loop.stable;
      met += o.meets_spec();
      if (!o.loop.stable) {
        EXPECT_FALSE(o.meets_spec()) << a.labels[k];
      }
    }
    const double M = static_cast<double>(a.samples.size());
    EXPECT_DOUBLE_EQ(a.stable_probability[k], static_cast<double>(stable) / M) << a.labels[k];
    EXPECT_DOUBLE_EQ(a.spec_probability[k], static_cast<double>(met) / M) << a.labels[k];
    EXPECT_LE(a.spec_probability[k], a.stable_probability[k]) << a.labels[k];
  }
  EXPECT_LT(a.stable_probability[0], 1.0);   // the tuned PI is unstable on some draws
  EXPECT_EQ(a.stable_probability[1], 1.0);   // the default SMC on none
}

// Every draw's linearised loop (the Monte Carlo's form, loop_margins) is the one `fjtune analyze`
// gives for that draw's plant (analyze_loop at its defaults, an independent grid four times as
// dense): the verdict, Ms and every margin to 1e-6, over draws of the default PI, SMC and ISMC
// and of a PI unstable at the hold, whose draws sit on both sides of the stability boundary.
TEST(Robustness, EveryDrawsLoopMarginsAreAnalyzes) {
  const Config c = small_config();
  std::vector<Candidate> cands = report::robustness_candidates(c, "pi,smc,ismc", {});
  cands.push_back(pi_unstable_at_the_hold(cands.front()));
  double worst = 0.0;
  for (const Candidate& cand : cands)
    for (long i = 0; i < 48; ++i) {
      const Deltas d = sample_deltas(c.uncertainty, i);
      const analysis::Margins m = loop_margins(cand, d);
      Scenario s = cand.scenario;
      perturb_plant(s.plant, s.nominal, s.joints, d);
      const analysis::LoopAnalysis fine = analysis::analyze_loop(s);
      const std::string where = fmt::format("{} draw {}", cand.label, i);
      ASSERT_TRUE(fine.available) << where;
      EXPECT_EQ(m.stable, fine.stable) << where;
      EXPECT_NEAR(m.spectral_radius, fine.spectral_radius, 1e-12) << where;
      EXPECT_NEAR(m.Ms, fine.Ms, 1e-6 * fine.Ms) << where;
      worst = std::max(worst, std::abs(m.Ms - fine.Ms) / fine.Ms);
      ASSERT_EQ(m.phase_margin_deg.has_value(), fine.phase_margin_deg.has_value()) << where;
      if (fine.phase_margin_deg) {
        EXPECT_NEAR(*m.phase_margin_deg, *fine.phase_margin_deg, 1e-6) << where;
        EXPECT_NEAR(*m.crossover_hz, *fine.crossover_hz, 1e-6 * *fine.crossover_hz) << where;
        worst = std::max(worst, std::abs(*m.phase_margin_deg - *fine.phase_margin_deg));
      }
      ASSERT_EQ(m.gain_margin.has_value(), fine.gain_margin.has_value()) << where;
      if (fine.gain_margin) {
        EXPECT_NEAR(*m.gain_margin, *fine.gain_margin, 1e-6 * *fine.gain_margin) << where;
      }
      ASSERT_EQ(m.gain_margin_low.has_value(), fine.gain_margin_low.has_value()) << where;
      if (fine.gain_margin_low) {
        EXPECT_NEAR(*m.gain_margin_low, *fine.gain_margin_low, 1e-6 * *fine.gain_margin_low) << where;
      }
    }
  RecordProperty("worst_difference", fmt::format("{:.3g}", worst));
}

}  // namespace
}  // namespace fjtune::robustness

// fjtune: a thin dispatcher to one function per subcommand.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <glog/logging.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <new>
#include <optional>
#include <system_error>
#include <thread>

#include "commands.hpp"
#include "mpi.hpp"
#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/parallel.hpp"
#include "fjtune/version.hpp"

namespace {

void add_scenario_options(CLI::App* cmd, fjtune::cli::ScenarioArgs& s) {
  cmd->add_option("--config", s.config, "Scenario file (TOML); keys and defaults: fjtune config --keys")
      ->check(CLI::ExistingFile);
  cmd->add_option("--set", s.sets, "Override one key, KEY=VALUE with VALUE in TOML (repeatable), e.g. --set plant.Jm=2e-5")
      ->take_all();
}

// Prints "fjtune: <kind>: <message>" on stderr without throwing (stderr may be unwritable:
// then the exit status alone tells) and returns `code`.
int report_error(const char* kind, const char* message, int code) {
  std::fprintf(stderr, "fjtune: %s: %s\n", kind, message);
  return code;
}

// An integer option's rule in words: CLI11's own PositiveNumber message prints the largest double
// in full (309 digits), and an unsigned option reads -1 as 18446744073709551615.
CLI::Validator integer_at_least(long long lowest) {
  return CLI::Validator(
      [lowest](std::string& s) -> std::string {
        const std::string shown = s.size() <= 40 ? s : s.substr(0, 40) + "...";
        const bool digits = !s.empty() && s.size() <= 18 && s.find_first_not_of("0123456789") == std::string::npos;
        if (!digits || std::stoll(s) < lowest)
          return fmt::format("must be an integer >= {}, got {}", lowest, shown);
        return "";
      },
      fmt::format("INT>={}", lowest));
}

}  // namespace

int main(int argc, char** argv) {
  using namespace fjtune::cli;
  // Ceres logs a rank-deficient covariance as a warning; identify reports it itself. The libraries
  // leave glog's global flags alone: the application sets them.
  FLAGS_minloglevel = 2;
  const std::vector<std::string> command_line(argv, argv + argc);
  CLI::App app{"fjtune: simulate, tune, identify and assess a flexible joint driven by a BLDC motor\n"
               "(PI and sliding-mode control). Units are SI throughout."};
  app.set_version_flag("--version", fmt::format("fjtune {} ({})", fjtune::kVersion, fjtune::kGitDescribe));
  app.require_subcommand(1);
  app.footer("Exit status: 0 success, 1 a failed run (diverged, search failed), 2 bad usage, 3 an I/O failure "
             "(disk full, unwritable output), 130 interrupted (SIGINT, SIGTERM, SIGHUP). See docs/hardening.md.");
  std::function<int()> run;

  SimulateArgs sim;
  CLI::App* simulate = app.add_subcommand("simulate", "One closed-loop run; writes trajectory.csv, metrics.json, config.toml and figures");
  add_scenario_options(simulate, sim.scenario);
  simulate->add_option("--controller", sim.controller, "Position controller (overrides controller.type; default pi)")
      ->check(CLI::IsMember(fjtune::controller_names()));
  simulate->add_option("--gains", sim.gains, "gains.json from fjtune tune: its controller and gains (before --set)")
      ->check(CLI::ExistingFile);
  simulate->add_option("--out", sim.out, "Output folder (default results/simulate/<controller>)");
  simulate->add_option("--log-every", sim.log_every, "Keep every K-th sample in trajectory.csv (default 1)")
      ->check(integer_at_least(1));
  simulate->add_flag("--experiment", sim.experiment,
                     "Identification experiment: PRBS dither on I* ([experiment]), and experiment.csv with the "
                     "measured t, V, I, theta, Omega, q (what fjtune identify reads)");
  simulate->add_flag("--force", sim.force, "Replace an earlier fjtune output folder (refused if it holds files fjtune did not write)");
  simulate->callback([&] { run = [&] { return run_simulate(sim, command_line); }; });

  IdentifyArgs ident;
  CLI::App* id = app.add_subcommand("identify", "Identify plant parameters from a logged experiment (Ceres); writes identified.json, nominal.toml, figures");
  add_scenario_options(id, ident.scenario);
  id->add_option("--log", ident.logs, "The experiment's log, CSV with columns t, V, I, theta, Omega[, q] (docs/model.md section 7); "
                                      "repeatable: several logs of the same plant in one fit")
      ->required()
      ->take_all();
  id->add_option("--columns", ident.columns, "The logs' column names and units: NAME=COLUMN[:UNIT],... e.g. "
                                             "t=time_ms:ms,I=iq:mA,Omega=speed:rpm,theta=pos:deg,q=enc:counts/4096 "
                                             "(units: docs/commands.md)");
  id->add_option("--counts-per-rev", ident.counts_per_rev, "Encoder counts per revolution for a bare :counts unit")
      ->check(CLI::PositiveNumber);
  id->add_option("--validate", ident.validate, "A held-out log to validate the identified model on (open loop; "
                                               "fit % and NRMSE per channel, validation.svg); repeatable")
      ->take_all();
  id->add_option("--max-samples", ident.max_samples, "A log longer than this is fit on --windows windows spread over it, "
                                                     "together this many rows (default 200000; 0: always the whole log)")
      ->check(integer_at_least(0));
  id->add_option("--windows", ident.windows, "How many windows a long log is fit on (default 20)")->check(integer_at_least(1));
  id->add_option("--free", ident.free, "Comma-separated free parameters (default R,L,KE,Jm,f,K,m1; Kt = KE unless Kt is free); also friction Tc, Tst and the current sensor's current_offset, current_gain, current_delay (searched)");
  id->add_option("--fix", ident.fix, "Comma-separated parameters to hold at their nominal value (removed from the free set)");
  id->add_option("--truth", ident.truth, "A config whose plant.* are the true values (e.g. the experiment's config.toml), to compare")
      ->check(CLI::ExistingFile);
  id->add_option("--out", ident.out, "Output folder (default results/identify)");
  id->add_option("--segment", ident.segment, "Samples per multiple-shooting segment (default 500)");
  id->add_option("--loss", ident.loss, "Robust loss on each residual against outliers: none, huber, cauchy (default none)")
      ->check(CLI::IsMember({"none", "huber", "cauchy"}));
  id->add_option("--loss-scale", ident.loss_scale, "Where the robust loss bends, in noise standard deviations (default 3)");
  id->add_option("--max-iterations", ident.max_iterations, "Levenberg-Marquardt iterations per pass (default 200)");
  id->add_option("--current-delay", ident.current_delay,
                 "The current sensor's known delay, whole samples (default 0; --free current_delay searches it)");
  id->add_option("--max-current-delay", ident.max_current_delay,
                 "Largest delay --free current_delay tries, samples (default 5)");
  id->add_option("--substeps", ident.substeps,
                 "RK4 steps per log sample in the fit's model (default 0: 4 when Tc or Tst is free, else 1)");
  id->add_flag("--force", ident.force, "Replace an earlier fjtune output folder (refused if it holds files fjtune did not write)");
  id->callback([&] { run = [&] { return run_identify(ident, command_line); }; });

  RobustnessArgs rob;
  CLI::App* rb = app.add_subcommand("robustness", "How each controller degrades with parameter error: sweeps, Monte Carlo, worst case, margins; report.html");
  add_scenario_options(rb, rob.scenario);
  rb->add_option("--controllers", rob.controllers, "Comma-separated controllers to compare (default pi,smc; none with --candidate "
                                                   "unless given)");
  rb->add_option("--gains", rob.gains, "gains.json from fjtune tune, replacing that controller's gains (repeatable, one per controller)")
      ->check(CLI::ExistingFile);
  rb->add_option("--candidate", rob.candidates, "LABEL=PATH: a gains.json of any controller assessed under LABEL, side by side "
                                                "with the others (repeatable; the label names it in the report and summary.json)")
      ->take_all();
  rb->add_option("--samples", rob.samples, "Monte Carlo draws (overrides robustness.samples, default 1000)")->check(integer_at_least(1));
  rb->add_option("--seed", rob.seed, "Seed of the draws (overrides uncertainty.seed)")->check(integer_at_least(0));
  rb->add_option("--analyses", rob.analyses, "Comma-separated analyses to run: sweeps, montecarlo, worst, margins "
                                             "(default all); the report and summary.json hold those only");
  rb->add_option("--out", rob.out, "Output folder (default results/robustness)");
  rb->add_flag("--force", rob.force, "Replace an earlier fjtune output folder (refused if it holds files fjtune did not write)");
  rb->callback([&] { run = [&] { return run_robustness(rob, command_line); }; });

  TuneArgs tune;
  CLI::App* tn = app.add_subcommand("tune", "Tune the gains by optimisation (NLopt); writes gains.json, history.csv, figures");
  add_scenario_options(tn, tune.scenario);
  tn->add_option("--controller", tune.controller, "Controller to tune (overrides controller.type; default pi)")
      ->check(CLI::IsMember(fjtune::controller_names()));
  tn->add_option("--out", tune.out, "Output folder (default results/tune/<controller>, or <controller>_robust)");
  tn->add_flag("--robust", tune.robust, "Minimise the mean, worst case or CVaR over the [uncertainty] plants");
  tn->add_option("--seed", tune.seed, "Seed of the stochastic algorithms (overrides tuning.seed)")->check(integer_at_least(0));
  tn->add_option("--joint", tune.joint, "An arm: tune joint J's gains only (1 … plant.joints), the others held at the "
                                        "config's values (default: every joint's gains in one search)");
  tn->add_option("--design", tune.design, "bound: size the sliding modes' Ks from the [uncertainty] set (Ks = "
                                          "tuning.bound_margin x the matched-uncertainty bound, held) and search the other gains "
                                          "(smc, ismc)")
      ->check(CLI::IsMember({"bound"}));
  tn->add_option("--cost", tune.cost, "motor: docs/model.md section 6's cost (itae_theta + 1e-6 tv_voltage, the default); "
                                      "link: section 12.7's link cost for the link-side laws (itae_q + 1e-6 tv_voltage); "
                                      "sets every tuning.cost weight (after --config; --set overrides)")
      ->check(CLI::IsMember(std::vector<std::string>(fjtune::TuningSpec::kNamedCosts.begin(),
                                                     fjtune::TuningSpec::kNamedCosts.end())));
  tn->add_flag("--force", tune.force, "Replace an earlier fjtune output folder (refused if it holds files fjtune did not write)");
  tn->callback([&] { run = [&] { return run_tune(tune, command_line); }; });

  StudyArgs study;
  CLI::App* st = app.add_subcommand("study", "The study, in seven parts: PI and SMC at the paper's gains (figures 5-9) and tuned; identified from an "
                                    "experiment and re-tuned; their robustness; a contest of the motor-side laws (PI, SMC, ISMC, STA) "
                                    "under five designs on held-out draws; the two-link arm; the designs on a three-phase drive. One report");
  add_scenario_options(st, study.scenario);
  st->add_option("--out", study.out, "Output folder (default results/study; an earlier study there is replaced)");
  st->add_flag("--force", study.force, "Replace an earlier fjtune output folder (refused if it holds files fjtune did not write)");
  st->callback([&] { run = [&] { return run_study(study, command_line); }; });

  AnalyzeArgs an;
  CLI::App* az = app.add_subcommand("analyze", "Linear analysis of the sampled loop at the final hold (docs/model.md section 10): "
                                               "margins.json, bode.csv, Bode/sensitivity/Nyquist figures, report.md");
  add_scenario_options(az, an.scenario);
  az->add_option("--controller", an.controller, "Position controller (overrides controller.type; default pi; one without a "
                                                "linearisation, such as sta: exit 2 with the reason)")
      ->check(CLI::IsMember(fjtune::controller_names()));
  az->add_option("--gains", an.gains, "gains.json from fjtune tune: its controller and gains (before --set)")
      ->check(CLI::ExistingFile);
  az->add_option("--out", an.out, "Output folder (default results/analyze/<controller>)");
  az->add_option("--at", an.at, "Operating point q=VALUE: the hold's link angle in rad (default trajectory.qf)");
  az->add_flag("--force", an.force, "Replace an earlier fjtune output folder (refused if it holds files fjtune did not write)");
  az->callback([&] { run = [&] { return run_analyze(an, command_line); }; });

  ConfigArgs config;
  CLI::App* cf = app.add_subcommand("config", "Print the resolved scenario as TOML, or every key with unit and default (--keys)");
  add_scenario_options(cf, config.scenario);
  cf->add_flag("--keys", config.keys, "List every key: type, unit, default, meaning (Markdown table)");
  cf->add_option("--format", config.format,
                 "With --keys: table (the table alone, default) or markdown (the reference page docs/config.md)")
      ->check(CLI::IsMember({"table", "markdown"}));
  cf->callback([&] { run = [&] { return run_config(config); }; });

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  // Under mpirun: MPI, and the ranks the commands split their runs across (mpi.hpp).
  std::optional<MpiSession> mpi;
  try {
    mpi.emplace(&argc, &argv);
  } catch (const fjtune::InputError& e) {
    return report_error("error", e.what(), 2);
  }
  set_process_ranks(mpi->ranks());
  // After an error: every rank reports it (a deterministic one, bad input, from rank 0 alone) and
  // a launch of several ranks ends them all (another may be waiting for this one).
  auto fail = [&](const char* kind, const char* message, int code, bool same_on_every_rank) {
    if (writes_results() || !same_on_every_rank) report_error(kind, message, code);
    if (mpi->ranks()) {
      std::fflush(stdout);
      std::fflush(stderr);
      // An error every rank meets is rank 0's to say: the others give it time to say it before
      // any abort (the first MPI_Abort kills every rank, rank 0 perhaps before its message).
      if (same_on_every_rank && !writes_results()) std::this_thread::sleep_for(std::chrono::seconds(5));
      mpi->abort(code);
    }
    return code;
  };
  int code = 1;
  try {
    fjtune::resolve_threads(0);  // a bad FJTUNE_THREADS is bad usage, before any work
    if (mpi->ranks() && !app.got_subcommand("robustness") && !app.got_subcommand("tune"))
      throw fjtune::InputError(fmt::format("launched as {} MPI ranks: only fjtune robustness and fjtune tune --robust split "
                                           "their runs across ranks; run {} without mpirun",
                                           mpi->ranks()->size(), app.get_subcommands().front()->get_name()));
    code = run();
  } catch (const fjtune::InputError& e) {
    return fail("error", e.what(), 2, true);
  } catch (const fjtune::IoError& e) {
    return fail("I/O error", e.what(), 3, false);
  } catch (const std::system_error& e) {  // a stream or a file system call failed (filesystem_error too)
    return fail("I/O error", e.what(), 3, false);
  } catch (const std::bad_alloc&) {
    return fail("error", "out of memory", 3, false);
  } catch (const std::exception& e) {
    return fail("internal error", e.what(), 1, false);
  }
  // Output the user asked for that did not reach its file (a full disk, a closed pipe) is an
  // I/O failure, not a success.
  if (std::fflush(stdout) != 0 || std::ferror(stdout))
    return report_error("I/O error", "cannot write the standard output", 3);
  return code;
}

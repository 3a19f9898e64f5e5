// The defects of a red-team run (issue 11), one regression test each, named after the defect:
// every test here failed before its fix. The executable is run the way a user runs it where the
// defect was in the command line (exit codes, signals, full disks, locked folders).
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "fjtune/error.hpp"
#include "fjtune/simulator.hpp"
#include "fjtune/identification/log.hpp"
#include "fjtune/tuning/tuner.hpp"

namespace fs = std::filesystem;
using fjtune::InputError;

namespace {

// The refusal's message of the log reader, or "" when it accepts the log.
std::string log_message(const std::string& csv) {
  std::istringstream in(csv);
  try {
    fjtune::identification::read_log(in, "log.csv");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// n rows from index `first` at step `Ts`, t printed by `print`.
template <class Print>
std::string log_rows(int n, Print print, int first = 0) {
  std::string s = "t,V,I,theta,Omega\n";
  for (int k = first; k < first + n; ++k) s += print(k) + ",1,0.5,0,0\n";
  return s;
}

}  // namespace

// ---- D01: the log reader's time rule, whatever the first stamp looks like ----

TEST(ReliabilityLog, D01_MissingRowJitterOrRateChangeIsRefusedWhenTheFirstStampIsZero) {
  const auto shortest = [](int k) { return fmt::format("{}", k * 1e-4); };  // "0", "0.0001", ...
  ASSERT_EQ(log_message(log_rows(500, shortest)), "");
  // A missing row (index 250 dropped): refused at the row after the gap, line 252.
  std::string csv = "t,V,I,theta,Omega\n";
  for (int k = 0; k < 500; ++k)
    if (k != 250) csv += shortest(k) + ",1,0,0,0\n";
  EXPECT_EQ(log_message(csv).rfind("log.csv:252: t must be uniform", 0), 0u) << log_message(csv);
  // Jitter of a third of a step on one row (line 102).
  EXPECT_EQ(log_message(log_rows(500, [](int k) { return fmt::format("{}", k * 1e-4 + (k == 100 ? 3e-5 : 0.0)); }))
                .rfind("log.csv:102: t must be uniform", 0), 0u);
  // The rate doubles from row 300 on.
  EXPECT_EQ(log_message(log_rows(500, [](int k) { return fmt::format("{}", k < 300 ? k * 1e-4 : 0.03 + (k - 300) * 2e-4); }))
                .rfind("log.csv:303: t must be uniform", 0), 0u);
}

TEST(ReliabilityLog, D01_ARoundStampDoesNotWidenTheTolerance) {
  // Python's repr: "0.0", "0.1", "1.0" among "0.1234": a missing row next to them is refused.
  const auto python = [](int k) {
    std::string s = fmt::format("{}", k * 1e-4);
    if (s.find('.') == std::string::npos && s.find('e') == std::string::npos) s += ".0";
    return s;
  };
  ASSERT_EQ(log_message(log_rows(3000, python)), "");
  std::string csv = "t,V,I,theta,Omega\n";
  for (int k = 0; k < 3000; ++k)
    if (k != 1001) csv += python(k) + ",1,0,0,0\n";  // after the stamp "0.1"
  EXPECT_EQ(log_message(csv).rfind("log.csv:1003: t must be uniform", 0), 0u) << log_message(csv);
  // Fixed decimals and %g are uniform as printed.
  EXPECT_EQ(log_message(log_rows(3000, [](int k) { return fmt::format("{:.6f}", k * 1e-4); })), "");
  EXPECT_EQ(log_message(log_rows(3000, [](int k) { return fmt::format("{:g}", 10 + k * 1e-4); })), "");
}

TEST(ReliabilityLog, D01_ASlowDriftOfTheRateIsRefused) {
  // The step grows by 1e-5 relative each row: each step is within a wobble of the one before,
  // the times leave the grid. Printed with 4 decimals (rounding 5e-5), the drift exceeds it.
  EXPECT_NE(log_message(log_rows(2000, [](int k) { return fmt::format("{:.4f}", 1e-4 * (k + 2e-4 * k * k)); }))
                .find("t must be uniform"), std::string::npos);
}

// ---- The command line: exit statuses, signals, figures, output folders ----

namespace {

struct Result {
  int code = -1;       // exit status, or 128 + signal
  std::string output;  // stdout and stderr together
};

// Runs `fjtune <args>` through the shell in `cwd` (env: assignments before the command).
Result run_fjtune(const std::string& args, const fs::path& cwd, const std::string& env = "") {
  const std::string cmd = "cd '" + cwd.string() + "' && " + env + " '" FJTUNE_EXE "' " + args + " 2>&1";
  Result r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buffer;
  while (std::fgets(buffer.data(), buffer.size(), pipe)) r.output += buffer.data();
  const int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

// fjtune started in its own process group (as a shell job), output to `log`.
struct Child {
  pid_t pid = -1;
  int wait() const {
    int status = 0;
    ::waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
};

Child start(const std::vector<std::string>& args, const fs::path& cwd, const fs::path& log, const std::string& path_env = "") {
  Child c;
  c.pid = ::fork();
  if (c.pid == 0) {
    ::setpgid(0, 0);
    if (::chdir(cwd.c_str()) != 0) ::_exit(126);
    if (!std::freopen(log.c_str(), "w", stdout) || ::dup2(STDOUT_FILENO, STDERR_FILENO) < 0) ::_exit(126);
    if (!path_env.empty()) ::setenv("PATH", path_env.c_str(), 1);
    std::vector<char*> argv{const_cast<char*>(FJTUNE_EXE)};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(FJTUNE_EXE, argv.data());
    ::_exit(127);
  }
  ::setpgid(c.pid, c.pid);
  return c;
}

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

bool wait_for(const fs::path& p, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (fs::exists(p)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// No staging folder, temporary file or lock of any run is left under `folder` or beside it.
void expect_no_leftovers(const fs::path& dir) {
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    EXPECT_EQ(name.find(".tmp-"), std::string::npos) << entry.path();
    EXPECT_EQ(name.find(".partial-"), std::string::npos) << entry.path();
    EXPECT_EQ(name.find(".lock"), std::string::npos) << entry.path();
  }
}

class Reliability : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("fjtune_rel_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir);
    fs::create_directories(dir / "bin");
  }
  void TearDown() override { fs::remove_all(dir); }

  // A stand-in for gnuplot, first on PATH: `body` is a shell script run in the folder of the figures.
  std::string fake_gnuplot(const std::string& body) {
    const fs::path exe = dir / "bin/gnuplot";
    std::ofstream(exe) << "#!/bin/sh\n" << body << "\n";
    fs::permissions(exe, fs::perms::owner_all);
    return (dir / "bin").string() + ":/usr/bin:/bin";
  }
  fs::path dir;
};

const std::string kQuickTune = " --set tuning.starts=1 --set tuning.global_evaluations=20 --set tuning.local_evaluations=10";

}  // namespace

// ---- D02: figures ----

TEST_F(Reliability, D02_FiguresGnuplotCouldNotWriteAreAnIoErrorAndNothingIsCommitted) {
  // gnuplot on a full disk: it leaves 0-byte SVGs and exits 0.
  const std::string path = fake_gnuplot("for f in $(sed -n \"s/^set output '\\(.*\\)'/\\1/p\" \"$1\"); do : > \"$f\"; done; exit 0");
  const Result r = run_fjtune("simulate --out run", dir, "PATH=" + path);
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("I/O error"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "run")) << r.output;
  expect_no_leftovers(dir);
}

TEST_F(Reliability, D02_AFigureGnuplotFailedOnIsRemovedAndNotCounted) {
  // Degenerate data: gnuplot draws the first figure, leaves the second empty and fails.
  const std::string path = fake_gnuplot("printf '<svg>x</svg>\\n' > speed.svg; : > position.svg; echo 'all points y value undefined!' >&2; exit 1");
  const Result r = run_fjtune("simulate --out run", dir, "PATH=" + path);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "run/speed.svg"));
  EXPECT_FALSE(fs::exists(dir / "run/position.svg"));
  EXPECT_NE(r.output.find("position.svg"), std::string::npos) << r.output;  // the warning names it
  EXPECT_NE(r.output.find(", 1 figures"), std::string::npos) << r.output;
}

TEST_F(Reliability, D02_CtrlCWhileFiguresAreDrawnIsAnInterrupt) {
  // Ctrl-C reaches the whole job, gnuplot with it, while it draws.
  const std::string path = fake_gnuplot("touch ../../started; printf '<svg' > speed.svg; sleep 20");
  for (const std::vector<std::string>& args : {std::vector<std::string>{"simulate", "--out", "run/sim"},
                                               std::vector<std::string>{"tune", "--out", "run/tune", "--set", "tuning.starts=1",
                                                                        "--set", "tuning.global_evaluations=20", "--set",
                                                                        "tuning.local_evaluations=10"}}) {
    fs::remove(dir / "started");
    fs::create_directories(dir / "run");
    const Child c = start(args, dir, dir / "log.txt", path);
    ASSERT_TRUE(wait_for(dir / "started", 30)) << read(dir / "log.txt");
    ::kill(-c.pid, SIGINT);
    const auto sent = std::chrono::steady_clock::now();
    EXPECT_EQ(c.wait(), 130) << args[0] << ": " << read(dir / "log.txt");
    EXPECT_LT(seconds_since(sent), 5.0);
    EXPECT_FALSE(fs::exists(dir / "run/sim/speed.svg"));
    EXPECT_FALSE(fs::exists(dir / "run/tune/convergence.svg"));
    expect_no_leftovers(dir / "run");
  }
}

// ---- D03: one run at a time in a folder ----

TEST_F(Reliability, D03_SecondRunIntoLockedFolderIsRefused) {
  const std::string path = fake_gnuplot("touch ../started; sleep 20");
  const Child first = start({"simulate", "--out", "run"}, dir, dir / "log.txt", path);
  ASSERT_TRUE(wait_for(dir / "started", 30)) << read(dir / "log.txt");
  const Result second = run_fjtune("simulate --out run --force", dir);
  EXPECT_EQ(second.code, 2) << second.output;
  EXPECT_NE(second.output.find("PID " + std::to_string(first.pid)), std::string::npos) << second.output;
  ::kill(-first.pid, SIGTERM);
  EXPECT_EQ(first.wait(), 130);
  const Result third = run_fjtune("simulate --out run --log-every 100", dir);  // the lock went with the first
  EXPECT_EQ(third.code, 0) << third.output;
  expect_no_leftovers(dir);
}

// ---- D06, D13: signals in every command ----

TEST_F(Reliability, D06_CtrlCAndSigtermStopSimulatePromptlyLeavingNothing) {
  for (const int sig : {SIGINT, SIGTERM}) {
    const Child c = start({"simulate", "--set", "simulation.t_end=400", "--log-every", "1000", "--out", "run"}, dir, dir / "log.txt");
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    ::kill(c.pid, sig);
    const auto sent = std::chrono::steady_clock::now();
    EXPECT_EQ(c.wait(), 130) << read(dir / "log.txt");
    EXPECT_LT(seconds_since(sent), 3.0);
    EXPECT_FALSE(fs::exists(dir / "run"));
    expect_no_leftovers(dir);
  }
}

TEST_F(Reliability, D13_SighupKeepsTheProgressLikeCtrlC) {
  const Child c = start({"tune", "--out", "t", "--set", "tuning.global_evaluations=1000000", "--set", "tuning.time_limit=600"},
                        dir, dir / "log.txt");
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  ::kill(c.pid, SIGHUP);
  EXPECT_EQ(c.wait(), 130) << read(dir / "log.txt");
  const auto g = nlohmann::json::parse(read(dir / "t/gains.json"));
  EXPECT_EQ(g["status"], "interrupted");
}

// ---- D07 and the atomic commit: a folder holds one run ----

TEST_F(Reliability, D07_ForceLeavesNoFileOfAnEarlierRun) {
  ASSERT_EQ(run_fjtune("simulate --experiment --out run", dir).code, 0);
  ASSERT_TRUE(fs::exists(dir / "run/experiment.csv"));
  ASSERT_TRUE(fs::exists(dir / "run/position.svg"));
  // Without gnuplot, no figure is drawn: none of the earlier ones may stay beside the new run.
  const Result r = run_fjtune("simulate --force --out run --set plant.Jm=2e-5", dir, "PATH=/nonexistent");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_FALSE(fs::exists(dir / "run/experiment.csv"));
  EXPECT_FALSE(fs::exists(dir / "run/position.svg"));
  EXPECT_NE(read(dir / "run/config.toml").find("Jm = 2e-05"), std::string::npos);
  expect_no_leftovers(dir);
}

TEST_F(Reliability, Also_TheCommitReplacesTheFolderAtOnce) {
  ASSERT_EQ(run_fjtune("simulate --out run --log-every 100", dir).code, 0);
  const std::string before = read(dir / "run/metrics.json");
  // While the second run draws, the folder is the first run, whole and alone.
  const std::string path = fake_gnuplot("touch ../started; sleep 1; exec /usr/bin/gnuplot \"$@\"");
  const Child c = start({"simulate", "--force", "--out", "run", "--log-every", "10", "--set", "plant.Jm=2e-5"}, dir,
                        dir / "log.txt", path);
  ASSERT_TRUE(wait_for(dir / "started", 30));
  EXPECT_EQ(read(dir / "run/metrics.json"), before);
  const std::string first_csv = read(dir / "run/trajectory.csv");
  EXPECT_EQ(std::count(first_csv.begin(), first_csv.end(), '\n'), 202);  // the first run's, every 100th
  EXPECT_EQ(c.wait(), 0) << read(dir / "log.txt");
  EXPECT_NE(read(dir / "run/metrics.json"), before);
  const std::string csv = read(dir / "run/trajectory.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 2002);  // the second run's, every 10th of 20,001
  expect_no_leftovers(dir);
}

// ---- I/O failures: their own exit status ----

TEST_F(Reliability, Also_AFullDiskExitsWithThreeAndCommitsNothing) {
  fs::create_directories(dir / "small");
  if (std::system(("mount -t tmpfs -o size=64k tmpfs '" + (dir / "small").string() + "' 2>/dev/null").c_str()) != 0)
    GTEST_SKIP() << "cannot mount a small tmpfs here (not root?)";
  const Result r = run_fjtune("simulate --out small/run", dir, "PATH=/nonexistent");
  std::system(("umount '" + (dir / "small").string() + "'").c_str());
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("No space left on device"), std::string::npos) << r.output;
}

TEST_F(Reliability, D14_AnUnwritableStderrOrStdoutIsNotAnAbortNorASuccess) {
  const auto shell = [&](const std::string& redirect) {
    const int status = std::system(("cd '" + dir.string() + "' && '" FJTUNE_EXE "' " + redirect).c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  };
  EXPECT_EQ(shell("simulate --set plant.Jm=-1 --out x 2>/dev/full"), 2);  // was 134, an abort
  EXPECT_EQ(shell("simulate --log-every 100 --out y >/dev/full 2>/dev/null"), 3);  // was 0
}

// ---- D04: memory, refused up front ----

TEST_F(Reliability, D04_RunsThatCannotFitInMemoryAreRefusedUpFront) {
  // 1e9 samples kept: about 140 GB.
  Result r = run_fjtune("simulate --set simulation.t_end=1e5 --out a", dir, "FJTUNE_MEMORY_LIMIT=16G");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("GB of memory"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--log-every"), std::string::npos) << r.output;
  r = run_fjtune("robustness --samples 10000000 --out b", dir, "FJTUNE_MEMORY_LIMIT=16G");  // about 43 GB
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("GB of memory"), std::string::npos) << r.output;
  // A robust search holds every plant of its set in one batch: 2e6 plants, about 26 GB (issue 26 item 9).
  r = run_fjtune("tune --robust --set uncertainty.samples=2000000 --out d", dir, "FJTUNE_MEMORY_LIMIT=16G");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("uncertainty.samples = 2000000"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("GB of memory"), std::string::npos) << r.output;
  // With a limit of 1 MB, a log of 1,000 samples (about 4.6 MB to identify) is refused.
  std::ofstream log(dir / "log.csv");
  log << "t,V,I,theta,Omega\n";
  for (int k = 0; k < 1000; ++k) log << k * 1e-4 << ",1,0,0,0\n";
  log.close();
  r = run_fjtune("identify --log log.csv --out c", dir, "FJTUNE_MEMORY_LIMIT=1M");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("log.csv: 1000 samples"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("(FJTUNE_MEMORY_LIMIT)"), std::string::npos) << r.output;
  EXPECT_EQ(run_fjtune("identify --log log.csv --out c", dir, "FJTUNE_MEMORY_LIMIT=lots").code, 2);
  for (const char* f : {"a", "b", "c", "d"}) EXPECT_FALSE(fs::exists(dir / f)) << f;
}

// ---- D05: deep nesting ----

TEST_F(Reliability, D05_KeysNestedThousandsDeepAreRefusedNotACrash) {
  std::string deep = "a";
  for (int k = 0; k < 15000; ++k) deep += ".a";
  std::ofstream(dir / "dotted.toml") << deep << " = 1\n";
  std::ofstream(dir / "header.toml") << "[" << deep << "]\nx = 1\n";
  const auto started = std::chrono::steady_clock::now();
  for (const std::string& args : {std::string("config --config dotted.toml"), std::string("config --config header.toml"),
                                  "config --set " + deep + "=1", "config --set plant." + deep + "=1"}) {
    const Result r = run_fjtune(args, dir);
    EXPECT_EQ(r.code, 2) << args.substr(0, 40) << ": " << r.output.substr(0, 300);
    EXPECT_NE(r.output.find("unknown key"), std::string::npos) << r.output.substr(0, 300);
    EXPECT_LT(r.output.size(), 600u);  // the key is not echoed whole
  }
  EXPECT_LT(seconds_since(started), 20.0);  // no quadratic work on the key
}

// ---- D08: empty statistics ----

TEST_F(Reliability, D08_StatisticsOfNoDrawAreAbsentNotZero) {
  // Every draw diverges (a speed gain far beyond the loop's limit, the limits opened): the metric
  // distributions over the draws that completed are empty.
  const Result r = run_fjtune("robustness --controllers pi --samples 4 --set controller.pi.kp_omega=1 --set drive.Vdc=1e9 "
                       "--set drive.Imax=1e9 --set robustness.worst_evaluations=10 --set robustness.sweep_points=3 --out rob",
                       dir, "PATH=/nonexistent");
  ASSERT_TRUE(fs::exists(dir / "rob/summary.json")) << r.output;
  const auto s = nlohmann::json::parse(read(dir / "rob/summary.json"));
  const auto& mc = s["controllers"]["pi"]["monte_carlo"];
  EXPECT_EQ(mc["divergence_rate"].get<double>(), 1.0);
  EXPECT_TRUE(mc["metrics"]["itae_theta"]["p50"].is_null()) << mc["metrics"]["itae_theta"];
  EXPECT_TRUE(mc["metrics"]["peak_current"]["mean"].is_null());
  const std::string md = read(dir / "rob/report.md");
  EXPECT_NE(md.find("| `itae_theta` | rad s^2 | - |"), std::string::npos) << md.substr(0, 3000);
}

// ---- D10, D11: tune reports what it did ----

TEST_F(Reliability, D10_AConfigGainOutsideTheBoxIsRefusedNotClipped) {
  const Result r = run_fjtune("tune --set tuning.bounds.kp_theta=[1,10] --set controller.pi.kp_theta=50 --out t" + kQuickTune, dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("controller.pi.kp_theta = 50 lies outside tuning.bounds.kp_theta = [1, 10]"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir / "t"));
}

TEST(ReliabilityTune, D11_TuneIsNotOkWhenEveryLocalStageFailed) {
  // The local stage of every start ends in an error (here the assessment throws once the global
  // stage's 10 evaluations are spent): the search is a failure, not "ok" with the global point.
  fjtune::Config c;
  c.tuning.starts = 1;
  c.tuning.threads = 1;
  c.tuning.global_evaluations = 10;
  c.tuning.local_evaluations = 10;
  std::atomic<int> calls{0};
  const fjtune::tuning::Problem p(c, fjtune::kind_of<fjtune::CascadePi>(), false, [&](const std::vector<double>& g) {
    if (++calls > 11) throw std::runtime_error("the assessment failed");
    fjtune::tuning::Assessment a;
    a.cost = a.merit = 1.0 + std::abs(std::log10(g[0] / 300.0));
    a.feasible = true;
    return a;
  });
  const fjtune::tuning::TuneResult r = fjtune::tuning::tune(p);
  EXPECT_EQ(r.status, fjtune::tuning::TuneStatus::Failed) << r.message;
  EXPECT_NE(r.message.find("LN_BOBYQA"), std::string::npos) << r.message;
}

// ---- D15, D16: accepted values that meant nothing ----

TEST_F(Reliability, D15_MeaninglessAnglesAndNoiseAreRefused) {
  const std::string wp = "--set trajectory.type=waypoints --set 'trajectory.waypoints=[{q=1e300, move=0.5}]'";
  Result r = run_fjtune("simulate " + wp + " --out a", dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("trajectory.waypoints[0].q must be within"), std::string::npos) << r.output;
  r = run_fjtune("simulate --set trajectory.type=waypoints --set 'trajectory.waypoints=[{q=60, move=0.5}, {q=120, move=0.5}]' --out b", dir);
  EXPECT_EQ(r.code, 2) << r.output;  // a multi-turn move past the 100 rad guard, once reported as diverged
  EXPECT_NE(r.output.find("trajectory.waypoints[1].q"), std::string::npos) << r.output;
  r = run_fjtune("simulate --set sensors.current_noise_std=1e308 --out c", dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("sensors.current_noise_std must be <= drive.Imax"), std::string::npos) << r.output;
  r = run_fjtune("simulate --set trajectory.qf=50 --set simulation.t_end=0.5 --set trajectory.tf=0.4 --log-every 100 --out d",
                 dir, "PATH=/nonexistent");
  EXPECT_NE(r.code, 2) << r.output;  // a large move inside the guard is accepted
}

TEST_F(Reliability, D16_WaypointsWithAnotherTrajectoryTypeAreRefused) {
  const Result r = run_fjtune("simulate --set 'trajectory.waypoints=[{q=1, move=0.5}]' --out a", dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("trajectory.waypoints are set but trajectory.type is \"cubic\""), std::string::npos) << r.output;
}

// ---- D17, D18, D26: command-line and environment values ----

TEST_F(Reliability, D17_D18_D26_OptionsAreRefusedInTheirOwnWords) {
  Result r = run_fjtune("tune --seed -1 --out t", dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("must be an integer >= 0, got -1"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("18446744073709551615"), std::string::npos) << r.output;
  r = run_fjtune("robustness --samples 0 --out r", dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("must be an integer >= 1, got 0"), std::string::npos) << r.output;
  EXPECT_LT(r.output.size(), 400u) << r.output;  // no 309-digit bound
  for (const char* threads : {"abc", "-2", "2x", "5000"}) {
    r = run_fjtune("simulate --log-every 100 --out s", dir, std::string("FJTUNE_THREADS=") + threads);
    EXPECT_EQ(r.code, 2) << threads << ": " << r.output;
    EXPECT_NE(r.output.find(std::string("FJTUNE_THREADS=") + threads + ": expected an integer"), std::string::npos) << r.output;
  }
  EXPECT_FALSE(fs::exists(dir / "s"));
}

// ---- D19, D20: the key that is wrong is the one named ----

TEST_F(Reliability, D19_AnEfficiencyRangeAboveOneBlamesTheRange) {
  const Result r = run_fjtune("robustness --samples 4 --set uncertainty.eta.range=0.5 --out r", dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("uncertainty.eta.range = 0.5 draws eta up to"), std::string::npos) << r.output;
}

TEST_F(Reliability, D20_ImpossibleBoundsAreRefused) {
  for (const char* bound : {"0", "-1", "1e-300"}) {
    Result r = run_fjtune(std::string("tune --set tuning.constraints.max_abs_e_q=") + bound + " --out t", dir);
    EXPECT_EQ(r.code, 2) << bound << ": " << r.output;
    EXPECT_NE(r.output.find("tuning.constraints.max_abs_e_q must be"), std::string::npos) << r.output;
    r = run_fjtune(std::string("robustness --set spec.itae_theta=") + bound + " --out r", dir);
    EXPECT_EQ(r.code, 2) << bound << ": " << r.output;
  }
  EXPECT_EQ(run_fjtune("config --set tuning.constraints.overshoot=0", dir).code, 0);  // no overshoot at all: possible
}

// ---- D21: the log reader's messages ----

TEST_F(Reliability, D21_TheLogReaderExplainsWhatItRefuses) {
  const std::string body = [] {
    std::string s;
    for (int k = 1; k < 300; ++k) s += fmt::format("{},1,0,0,0\n", k * 1e-4);
    return s;
  }();
  const std::string header = "t,V,I,theta,Omega\n";
  EXPECT_NE(log_message(header + "+0.5,1,0,0,0\n" + body).find("'+0.5' is not a number (write it without the leading '+')"),
            std::string::npos) << log_message(header + "+0.5,1,0,0,0\n" + body);
  EXPECT_EQ(log_message(header + "0,1e-400,0,0,0\n" + body), "log.csv:2: column 'V': 1e-400 is out of the range of a double");
  EXPECT_NE(log_message("\xEF\xBB\xBF" + header + "0,1,0,0,0\n" + body).find("log.csv:1: the file starts with a UTF-8 byte-order mark"),
            std::string::npos);
  EXPECT_NE(log_message("\"t\",\"V\",\"I\",\"theta\",\"Omega\"\n0,1,0,0,0\n" + body).find("quoted fields"), std::string::npos);
  std::string cr = header + "0,1,0,0,0\n" + body;
  std::replace(cr.begin(), cr.end(), '\n', '\r');
  EXPECT_NE(log_message(cr).find("log.csv:1: a carriage return inside the line: the file has CR-only"), std::string::npos)
      << log_message(cr);
  const std::string huge(10'000'000, '7');
  const std::string m = log_message(header + "0," + huge + "x,0,0,0\n" + body);
  EXPECT_NE(m.find("(10000001 characters)"), std::string::npos) << m.substr(0, 200);
  EXPECT_LT(m.size(), 300u);
  fs::create_directories(dir / "folder.csv");
  const Result r = run_fjtune("identify --log folder.csv --out id", dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("folder.csv: is a folder, not a log file"), std::string::npos) << r.output;
}

// ---- D23: staging of killed runs ----

TEST_F(Reliability, D23_StagingFoldersOfKilledRunsAreRemoved) {
  // A run killed with SIGKILL cannot clean up: the next run into the same folder does.
  const std::string path = fake_gnuplot("touch ../started; sleep 20");
  const Child killed = start({"simulate", "--out", "run", "--log-every", "100"}, dir, dir / "log.txt", path);
  ASSERT_TRUE(wait_for(dir / "started", 30));
  ::kill(-killed.pid, SIGKILL);
  EXPECT_EQ(killed.wait(), 128 + SIGKILL);
  ASSERT_TRUE(fs::exists(dir / fmt::format(".run.partial-{}", killed.pid)));
  ASSERT_EQ(run_fjtune("simulate --out run --log-every 100", dir, "PATH=/nonexistent").code, 0);
  EXPECT_FALSE(fs::exists(dir / fmt::format(".run.partial-{}", killed.pid)));
  expect_no_leftovers(dir);
}

// ---- D24, D25: files read back, commands printed ----

TEST_F(Reliability, D24_GainsOfAFailedSearchOrOfAnotherControllerAreNotUsedSilently) {
  std::ofstream(dir / "failed.json") << R"({"controller": "pi", "status": "failed", "gains": {"kp_theta": 1, "kp_omega": 0.1, "ki_omega": 1}})";
  Result r = run_fjtune("simulate --gains failed.json --out a", dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("failed.json: the tuning that wrote it failed"), std::string::npos) << r.output;
  std::ofstream(dir / "stopped.json") << R"({"controller": "pi", "status": "interrupted", "gains": {"kp_theta": 20, "kp_omega": 0.05, "ki_omega": 1}})";
  r = run_fjtune("simulate --gains stopped.json --log-every 100 --out b", dir, "PATH=/nonexistent");
  EXPECT_NE(r.output.find("warning: stopped.json: the tuning that wrote it did not finish"), std::string::npos) << r.output;
  std::ofstream(dir / "smc.json") << R"({"controller": "smc", "status": "ok", "gains": {"K1": 100, "Ks": 0.1, "phi": 1}})";
  r = run_fjtune("simulate --gains smc.json --set controller.type=pi --out c", dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--set controller.type=pi contradicts smc.json, which holds smc gains"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "a"));
  EXPECT_FALSE(fs::exists(dir / "c"));
}

TEST_F(Reliability, D25_ReplayCommandsAreShellQuoted) {
  const Result r = run_fjtune("robustness --samples 4 --set robustness.worst_evaluations=10 --set robustness.sweep_points=3 "
                       "--out \"my results/it's\"", dir, "PATH=/nonexistent");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto s = nlohmann::json::parse(read(dir / "my results/it's/summary.json"));
  const std::string replay = s["controllers"]["pi"]["worst_case"]["cost"]["replay"].get<std::string>();
  EXPECT_NE(replay.find("--config 'my results/it'\\''s/candidates/pi.toml'"), std::string::npos) << replay;
  // The shell reads it back as the command it names.
  const Result again = run_fjtune(replay.substr(7) + " --log-every 100 --out replay", dir, "PATH=/nonexistent");
  EXPECT_EQ(again.code, 0) << again.output;
}

// ---- D22: the solver's own diagnostics ----

TEST_F(Reliability, D22_CeresDiagnosticsGoToALogFileNotToStderr) {
  // Values so large that the residuals overflow: Ceres logs every failed evaluation.
  std::ofstream log(dir / "huge.csv");
  log << "t,V,I,theta,Omega\n";
  for (int k = 0; k < 300; ++k) log << k * 1e-4 << "," << (k % 2 ? 1e300 : -1e300) << ",1e300,0,1e300\n";
  log.close();
  const std::string cmd = "cd '" + dir.string() + "' && PATH=/nonexistent '" FJTUNE_EXE "' identify --log huge.csv --out id "
                          "--max-iterations 5 2>stderr.txt >/dev/null";
  std::system(cmd.c_str());
  const std::string err = read(dir / "stderr.txt");
  EXPECT_EQ(err.find("ResidualBlock"), std::string::npos) << err.substr(0, 500);
  EXPECT_EQ(err.find("InitGoogleLogging"), std::string::npos) << err.substr(0, 500);
  ASSERT_TRUE(fs::exists(dir / "id/solver.log"));
  EXPECT_NE(read(dir / "id/solver.log").find("ResidualBlock"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "id/fjtune.INFO"));
}

// ---- D09: a step too long for RK4 is said to be the integrator's, not the loop's ----

TEST_F(Reliability, D09_Rk4StepSizeInstabilityIsNamedNotCalledADivergedLoop) {
  fjtune::Scenario s;
  s.plant[0].K = 1e9, s.plant[0].L = 1e-9, s.plant[0].Jm = 1e-12;
  const fjtune::SimResult r = fjtune::simulate(s);  // diverges within the first samples
  ASSERT_EQ(r.status, fjtune::RunStatus::Diverged);
  EXPECT_NE(r.message.find("RK4 is numerically unstable at this step"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("simulation.n_sub"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("cvode"), std::string::npos) << r.message;
  // A loop that really diverges (a huge speed gain, no limits) is not blamed on the integrator.
  fjtune::Scenario loop;
  loop.gains_of<fjtune::CascadePi>().kp_omega = 1.0;
  loop.drive.Vdc = loop.drive.Imax = 1e9;
  const fjtune::SimResult d = fjtune::simulate(loop);
  ASSERT_EQ(d.status, fjtune::RunStatus::Diverged);
  EXPECT_EQ(d.message.find("RK4"), std::string::npos) << d.message;
}

// ---- Issue 26 (a second red-team run): never lose a user's files or computation ----

namespace {

// Every file under `root` with its content, by relative path (folders as "name/").
std::map<std::string, std::string> snapshot(const fs::path& root) {
  std::map<std::string, std::string> s;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    const std::string rel = e.path().lexically_relative(root).generic_string();
    s[e.is_directory() ? rel + "/" : rel] = e.is_directory() ? "" : read(e.path());
  }
  return s;
}

// A tmpfs mounted for the test's life (root only); mounted() false where mount fails.
struct TmpfsMount {
  explicit TmpfsMount(const fs::path& at) : path(at) {
    fs::create_directories(at);
    ok = std::system(("mount -t tmpfs -o size=16m tmpfs '" + at.string() + "' 2>/dev/null").c_str()) == 0;
  }
  ~TmpfsMount() {
    if (ok) std::system(("umount -l '" + path.string() + "' 2>/dev/null").c_str());
  }
  TmpfsMount(const TmpfsMount&) = delete;
  TmpfsMount& operator=(const TmpfsMount&) = delete;
  bool mounted() const { return ok; }
  fs::path path;
  bool ok = false;
};

}  // namespace

TEST_F(Reliability, I26_ForceReplacesOnlyWhatFjtuneWrote) {
  ASSERT_EQ(run_fjtune("simulate --out run --log-every 100", dir, "PATH=/nonexistent").code, 0);
  ASSERT_TRUE(fs::exists(dir / "run/.fjtune-files"));
  const std::string before = read(dir / "run/metrics.json");
  // A user's files beside fjtune's: --force refuses, lists them and deletes nothing.
  fs::create_directories(dir / "run/.git");
  std::ofstream(dir / "run/.git/HEAD") << "ref: refs/heads/main\n";
  fs::create_directories(dir / "run/thesis");
  std::ofstream(dir / "run/thesis/chapter1.tex") << "mine";
  std::ofstream(dir / "run/notes.txt") << "mine";
  Result r = run_fjtune("simulate --out run --force --log-every 100 --set plant.Jm=2e-5", dir, "PATH=/nonexistent");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("run: the output folder of an earlier fjtune run also holds files fjtune did not write "
                          "(.git/, notes.txt, thesis/)"), std::string::npos) << r.output;
  EXPECT_EQ(read(dir / "run/metrics.json"), before);
  EXPECT_EQ(read(dir / "run/thesis/chapter1.tex"), "mine");
  EXPECT_EQ(read(dir / "run/notes.txt"), "mine");
  EXPECT_TRUE(fs::exists(dir / "run/.git/HEAD"));
  // Without them, --force replaces the folder.
  fs::remove_all(dir / "run/.git"), fs::remove_all(dir / "run/thesis"), fs::remove(dir / "run/notes.txt");
  r = run_fjtune("simulate --out run --force --log-every 100 --set plant.Jm=2e-5", dir, "PATH=/nonexistent");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(read(dir / "run/metrics.json"), before);

  // A folder fjtune did not write is never replaced, --force or not.
  fs::create_directories(dir / "mine/src");
  std::ofstream(dir / "mine/src/main.c") << "int main() {}";
  r = run_fjtune("simulate --out mine --force", dir, "PATH=/nonexistent");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("mine: the output folder exists and holds files fjtune did not write (src/); fjtune never "
                          "replaces them, --force included"), std::string::npos) << r.output;
  EXPECT_EQ(read(dir / "mine/src/main.c"), "int main() {}");
  r = run_fjtune("study --out mine", dir);  // nor by a study (its folder is replaced without --force)
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_EQ(read(dir / "mine/src/main.c"), "int main() {}");

  // A folder of an earlier fjtune version (no manifest, its config.toml fjtune's): fjtune's kinds
  // of files are replaced, anything else is kept.
  fs::remove(dir / "run/.fjtune-files");
  std::ofstream(dir / "run/thesis.tex") << "mine";
  r = run_fjtune("simulate --out run --force --log-every 100", dir, "PATH=/nonexistent");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("(thesis.tex)"), std::string::npos) << r.output;
  EXPECT_EQ(read(dir / "run/thesis.tex"), "mine");
  fs::remove(dir / "run/thesis.tex");
  EXPECT_EQ(run_fjtune("simulate --out run --force --log-every 100", dir, "PATH=/nonexistent").code, 0);
  expect_no_leftovers(dir);
}

TEST_F(Reliability, I26_AFileAddedToTheEarlierFolderDuringTheRunIsKept) {
  ASSERT_EQ(run_fjtune("simulate --out run --log-every 100", dir, "PATH=/nonexistent").code, 0);
  // While the second run draws its figures, the user saves a file into the earlier folder.
  const std::string path = fake_gnuplot("echo mine > ../run/late.txt; exec /usr/bin/gnuplot \"$@\"");
  const Result r = run_fjtune("simulate --out run --force --log-every 100 --set plant.Jm=2e-5", dir, "PATH=" + path);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(read(dir / "run/config.toml").find("Jm = 2e-05"), std::string::npos);
  bool kept = false;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind("run.earlier-", 0) == 0) kept = read(e.path() / "late.txt") == "mine\n";
  EXPECT_TRUE(kept) << r.output;
  EXPECT_NE(r.output.find("the earlier folder is kept whole as"), std::string::npos) << r.output;
}

TEST_F(Reliability, I26_AnInterruptedRerunLeavesTheEarlierFolderAsItWas) {
  // A study folder is re-run without --force; an interrupted re-run must not replace it. (The
  // earlier study here is itself an interrupted one, committed into a new folder: a whole study is
  // too long for this test; what is checked is that the second run changes nothing.)
  const auto interrupt_after = [&](const std::vector<std::string>& args, double seconds) {
    const Child c = start(args, dir, dir / "log.txt");
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    ::kill(-c.pid, SIGINT);
    return c.wait();
  };
  // A study is interrupted once part 1 is staged (its runs' files), whatever the build's speed.
  const auto interrupt_study = [&] {
    const Child c = start({"study", "--out", "s"}, dir, dir / "log.txt");
    const bool staged = wait_for(dir / fmt::format(".s.partial-{}", c.pid) / "pi/metrics.json", 120);
    ::kill(-c.pid, SIGINT);
    const int code = c.wait();
    return staged ? code : -1;
  };
  ASSERT_EQ(interrupt_study(), 130) << read(dir / "log.txt");
  ASSERT_TRUE(fs::exists(dir / "s/study.json")) << read(dir / "log.txt");
  const auto before = snapshot(dir / "s");
  struct stat folder {};
  ASSERT_EQ(::stat((dir / "s").c_str(), &folder), 0);
  EXPECT_EQ(interrupt_study(), 130) << read(dir / "log.txt");
  EXPECT_NE(read(dir / "log.txt").find("the earlier study in s is kept as it was"), std::string::npos) << read(dir / "log.txt");
  EXPECT_TRUE(snapshot(dir / "s") == before);
  struct stat after {};
  ASSERT_EQ(::stat((dir / "s").c_str(), &after), 0);
  EXPECT_EQ(after.st_ino, folder.st_ino);  // the same folder, not a new one put in its place
  expect_no_leftovers(dir);

  // The same for any command: tune --force, interrupted, keeps the earlier gains.
  ASSERT_EQ(run_fjtune("tune --out t" + kQuickTune, dir, "PATH=/nonexistent").code, 0);
  const std::string gains = read(dir / "t/gains.json");
  EXPECT_EQ(interrupt_after({"tune", "--out", "t", "--force", "--set", "tuning.global_evaluations=1000000", "--set",
                             "tuning.time_limit=600"}, 1.0), 130) << read(dir / "log.txt");
  EXPECT_NE(read(dir / "log.txt").find("nothing written, the earlier folder t is kept as it was"), std::string::npos)
      << read(dir / "log.txt");
  EXPECT_EQ(read(dir / "t/gains.json"), gains);
  expect_no_leftovers(dir);
}

TEST_F(Reliability, I26_AMountPointAsOutputFolderIsRefusedBeforeAnyWork) {
  const TmpfsMount volume(dir / "vol");
  if (!volume.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here (not root, or no mount in this container)";
  // A long run: refused at once, not after computing (the rename onto a mount point fails, EBUSY).
  const auto t0 = std::chrono::steady_clock::now();
  Result r = run_fjtune("simulate --out vol --set simulation.t_end=200", dir, "PATH=/nonexistent");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_LT(seconds_since(t0), 2.0);
  EXPECT_NE(r.output.find("vol: the output folder is a mount point"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--out vol/run"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::is_empty(dir / "vol"));
  // A folder inside it works.
  r = run_fjtune("simulate --out vol/run --log-every 100", dir, "PATH=/nonexistent");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "vol/run/metrics.json"));

  // A writable mount in a read-only parent: the real reason, not "not writable".
  const TmpfsMount parent(dir / "ro");
  ASSERT_TRUE(parent.mounted());
  const TmpfsMount inner(dir / "ro/vol");
  ASSERT_TRUE(inner.mounted());
  ASSERT_EQ(std::system(("mount -o remount,ro '" + (dir / "ro").string() + "'").c_str()), 0);
  r = run_fjtune("simulate --out ro/vol", dir, "PATH=/nonexistent");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("ro/vol: the output folder is a mount point"), std::string::npos) << r.output;
  r = run_fjtune("simulate --out ro/other", dir, "PATH=/nonexistent");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("ro/other: the output folder is not writable: its lock ro/.other.lock cannot be created in the "
                          "folder around it: Read-only file system"), std::string::npos) << r.output;
  EXPECT_EQ(run_fjtune("simulate --out ro/vol/run --log-every 100", dir, "PATH=/nonexistent").code, 0);
}

TEST_F(Reliability, I26_TheSameLogTwiceIsRefusedNamingBoth) {
  const std::string cfg = std::string(FJTUNE_SOURCE_DIR) + "/configs/experiment.toml";
  ASSERT_EQ(run_fjtune("simulate --experiment --config '" + cfg + "' --out exp", dir,
                       "PATH=/nonexistent").code, 0);
  fs::copy_file(dir / "exp/experiment.csv", dir / "copy.csv");
  Result r = run_fjtune("identify --log exp/experiment.csv --log exp/experiment.csv --out id", dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--log exp/experiment.csv and --log exp/experiment.csv: the same file"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("sqrt(2)"), std::string::npos) << r.output;
  r = run_fjtune("identify --log exp/experiment.csv --log copy.csv --out id", dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--log exp/experiment.csv and --log copy.csv: byte-identical files"), std::string::npos) << r.output;
  r = run_fjtune("identify --log exp/experiment.csv --validate copy.csv --out id", dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--log exp/experiment.csv and --validate copy.csv: byte-identical files"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "id"));
}

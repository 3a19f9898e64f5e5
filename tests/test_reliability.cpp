// The defects of a red-team run (issue 11), one regression test each, named after the defect:
// every test here failed before its fix. The executable is run the way a user runs it where the
// defect was in the command line (exit codes, signals, full disks, locked folders).
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "fjtune/error.hpp"
#include "fjtune/identification/log.hpp"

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

TEST(Reliability, D01_MissingRowJitterOrRateChangeIsRefusedWhenTheFirstStampIsZero) {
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
                .rfind("log.csv:302: t must be uniform", 0), 0u);
}

TEST(Reliability, D01_ARoundStampDoesNotWidenTheTolerance) {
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
  EXPECT_EQ(log_message(csv).rfind("log.csv:1002: t must be uniform", 0), 0u) << log_message(csv);
  // Fixed decimals and %g are uniform as printed.
  EXPECT_EQ(log_message(log_rows(3000, [](int k) { return fmt::format("{:.6f}", k * 1e-4); })), "");
  EXPECT_EQ(log_message(log_rows(3000, [](int k) { return fmt::format("{:g}", 10 + k * 1e-4); })), "");
}

TEST(Reliability, D01_ASlowDriftOfTheRateIsRefused) {
  // The step grows by 1e-5 relative each row: each step is within a wobble of the one before,
  // the times leave the grid. Printed with 4 decimals (rounding 5e-5), the drift exceeds it.
  EXPECT_NE(log_message(log_rows(2000, [](int k) { return fmt::format("{:.4f}", 1e-4 * (k + 2e-4 * k * k)); }))
                .find("t must be uniform"), std::string::npos);
}

// ---- The command line: exit statuses, signals, figures, output folders ----

namespace {

struct Run {
  int code = -1;       // exit status, or 128 + signal
  std::string output;  // stdout and stderr together
};

// Runs `fjtune <args>` through the shell in `cwd` (env: assignments before the command).
Run fjtune(const std::string& args, const fs::path& cwd, const std::string& env = "") {
  const std::string cmd = "cd '" + cwd.string() + "' && " + env + " '" FJTUNE_EXE "' " + args + " 2>&1";
  Run r;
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
  const Run r = fjtune("simulate --out run", dir, "PATH=" + path);
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("I/O error"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "run")) << r.output;
  expect_no_leftovers(dir);
}

TEST_F(Reliability, D02_AFigureGnuplotFailedOnIsRemovedAndNotCounted) {
  // Degenerate data: gnuplot draws the first figure, leaves the second empty and fails.
  const std::string path = fake_gnuplot("printf '<svg>x</svg>\\n' > speed.svg; : > position.svg; echo 'all points y value undefined!' >&2; exit 1");
  const Run r = fjtune("simulate --out run", dir, "PATH=" + path);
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
  const Run second = fjtune("simulate --out run --force", dir);
  EXPECT_EQ(second.code, 2) << second.output;
  EXPECT_NE(second.output.find("PID " + std::to_string(first.pid)), std::string::npos) << second.output;
  ::kill(-first.pid, SIGTERM);
  EXPECT_EQ(first.wait(), 130);
  const Run third = fjtune("simulate --out run --log-every 100", dir);  // the lock went with the first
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
  ASSERT_EQ(fjtune("simulate --experiment --out run", dir).code, 0);
  ASSERT_TRUE(fs::exists(dir / "run/experiment.csv"));
  ASSERT_TRUE(fs::exists(dir / "run/position.svg"));
  std::ofstream(dir / "run/notes.txt") << "an earlier file";
  // Without gnuplot, no figure is drawn: none of the earlier ones may stay beside the new run.
  const Run r = fjtune("simulate --force --out run --set plant.Jm=2e-5", dir, "PATH=/nonexistent");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_FALSE(fs::exists(dir / "run/experiment.csv"));
  EXPECT_FALSE(fs::exists(dir / "run/position.svg"));
  EXPECT_FALSE(fs::exists(dir / "run/notes.txt"));
  EXPECT_NE(read(dir / "run/config.toml").find("Jm = 2e-05"), std::string::npos);
  expect_no_leftovers(dir);
}

TEST_F(Reliability, Also_TheCommitReplacesTheFolderAtOnce) {
  ASSERT_EQ(fjtune("simulate --out run --log-every 100", dir).code, 0);
  const std::string before = read(dir / "run/metrics.json");
  // While the second run draws, the folder is the first run, whole and alone.
  const std::string path = fake_gnuplot("touch ../started; sleep 1");
  const Child c = start({"simulate", "--force", "--out", "run", "--log-every", "10", "--set", "plant.Jm=2e-5"}, dir,
                        dir / "log.txt", path);
  ASSERT_TRUE(wait_for(dir / "started", 30));
  EXPECT_EQ(read(dir / "run/metrics.json"), before);
  EXPECT_EQ(read(dir / "run/trajectory.csv").size() > 0, true);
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
  const Run r = fjtune("simulate --out small/run", dir, "PATH=/nonexistent");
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
  Run r = fjtune("simulate --set simulation.t_end=1e5 --out a", dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("GB of memory"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--log-every"), std::string::npos) << r.output;
  r = fjtune("robustness --samples 100000000 --out b", dir);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("GB of memory"), std::string::npos) << r.output;
  // With a limit of 1 MB, a log of 1,000 samples (about 4.6 MB to identify) is refused.
  std::ofstream log(dir / "log.csv");
  log << "t,V,I,theta,Omega\n";
  for (int k = 0; k < 1000; ++k) log << k * 1e-4 << ",1,0,0,0\n";
  log.close();
  r = fjtune("identify --log log.csv --out c", dir, "FJTUNE_MEMORY_LIMIT=1M");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("log.csv: 1000 samples"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("(FJTUNE_MEMORY_LIMIT)"), std::string::npos) << r.output;
  EXPECT_EQ(fjtune("identify --log log.csv --out c", dir, "FJTUNE_MEMORY_LIMIT=lots").code, 2);
  for (const char* f : {"a", "b", "c"}) EXPECT_FALSE(fs::exists(dir / f)) << f;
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
    const Run r = fjtune(args, dir);
    EXPECT_EQ(r.code, 2) << args.substr(0, 40) << ": " << r.output.substr(0, 300);
    EXPECT_NE(r.output.find("unknown key"), std::string::npos) << r.output.substr(0, 300);
    EXPECT_LT(r.output.size(), 600u);  // the key is not echoed whole
  }
  EXPECT_LT(seconds_since(started), 20.0);  // no quadratic work on the key
}

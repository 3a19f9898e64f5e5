// Work split across ranks (fjtune/ranks.hpp) without MPI: K threads of this process play K ranks
// through an in-process communicator, so the split runs under the sanitizers too. Each rank's
// robustness analysis and robust tuning must be the single process's bit for bit; tests/test_mpi.sh
// checks the same of the executable under a real mpirun.
#include <gtest/gtest.h>

#include <cmath>
#include <condition_variable>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "fjtune/config.hpp"
#include "fjtune/ranks.hpp"
#include "fjtune/robustness/robustness.hpp"
#include "fjtune/tuning/tuner.hpp"

namespace {

using namespace fjtune;
namespace rb = robustness;

// What the K threads of one communicator share: an all-gather barrier and the splits made of it.
struct Hub {
  explicit Hub(int k) : size(k), slots(static_cast<std::size_t>(k)), splits(static_cast<std::size_t>(k), 0) {}
  const int size;
  std::mutex m;
  std::condition_variable cv;
  long generation = 0;
  int arrived = 0;
  std::vector<std::vector<std::byte>> slots;
  std::vector<std::byte> result;
  std::vector<long> splits;                     // per rank: splits made so far
  std::map<long, std::shared_ptr<Hub>> children;  // the i-th split of every rank

  std::vector<std::byte> exchange(int rank, std::span<const std::byte> mine) {
    std::unique_lock<std::mutex> lock(m);
    slots[static_cast<std::size_t>(rank)].assign(mine.begin(), mine.end());
    const long g = generation;
    if (++arrived == size) {
      result.clear();
      for (const auto& s : slots) result.insert(result.end(), s.begin(), s.end());
      arrived = 0;
      ++generation;
      cv.notify_all();
    } else {
      cv.wait(lock, [&] { return generation != g; });
    }
    return result;  // a rank cannot be the last of the next exchange before every rank left this one
  }
};

class ThreadRanks final : public Ranks {
 public:
  ThreadRanks(std::shared_ptr<Hub> hub, int rank) : hub_(std::move(hub)), rank_(rank) {}
  int rank() const override { return rank_; }
  int size() const override { return hub_->size; }
  std::vector<std::byte> all_gather(std::span<const std::byte> mine) const override { return hub_->exchange(rank_, mine); }
  bool any(bool flag) const override {
    const std::byte mine{static_cast<unsigned char>(flag)};
    for (std::byte b : hub_->exchange(rank_, std::span<const std::byte>(&mine, 1)))
      if (b != std::byte{0}) return true;
    return false;
  }
  std::unique_ptr<Ranks> split() const override {
    std::shared_ptr<Hub> child;
    {
      const std::lock_guard<std::mutex> lock(hub_->m);
      auto& c = hub_->children[hub_->splits[static_cast<std::size_t>(rank_)]++];
      if (!c) c = std::make_shared<Hub>(hub_->size);
      child = c;
    }
    return std::make_unique<ThreadRanks>(child, rank_);
  }

 private:
  std::shared_ptr<Hub> hub_;
  int rank_;
};

// fn(ranks) on K threads, one rank each; the results in rank order.
template <class T, class Fn>
std::vector<T> on_ranks(int k, Fn fn) {
  auto hub = std::make_shared<Hub>(k);
  std::vector<T> out(static_cast<std::size_t>(k));
  std::vector<std::thread> threads;
  for (int r = 0; r < k; ++r)
    threads.emplace_back([&, r] {
      const ThreadRanks ranks(hub, r);
      out[static_cast<std::size_t>(r)] = fn(&ranks);
    });
  for (auto& t : threads) t.join();
  return out;
}

bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_same(const rb::Outcome& a, const rb::Outcome& b, const std::string& where) {
  EXPECT_EQ(a.ran, b.ran) << where;
  EXPECT_EQ(a.status, b.status) << where;
  EXPECT_TRUE(same(a.cost, b.cost)) << where << ": " << a.cost << " vs " << b.cost;
  EXPECT_TRUE(same(a.margin, b.margin)) << where;
  for (const MetricInfo& m : kMetricInfo) EXPECT_TRUE(same(a.metrics.*m.member, b.metrics.*m.member)) << where << " " << m.name;
  EXPECT_EQ(a.loop.available, b.loop.available) << where;
  EXPECT_EQ(a.loop.stable, b.loop.stable) << where;
  EXPECT_TRUE(same(a.loop.Ms, b.loop.Ms)) << where;
  EXPECT_EQ(a.loop.phase_margin_deg, b.loop.phase_margin_deg) << where;
  EXPECT_EQ(a.loop.why_not, b.loop.why_not) << where;
}

TEST(Ranks, SharesCoverTheJobsOnceInRankOrder) {
  for (long n : {0L, 1L, 2L, 7L, 256L})
    for (int k : {1, 2, 3, 5}) {
      long next = 0;
      for (int r = 0; r < k; ++r) {
        const auto [b, e] = share_of(n, r, k);
        EXPECT_EQ(b, next);
        EXPECT_LE(e - b, n / k + 1);
        EXPECT_GE(e - b, n / k);
        next = e;
      }
      EXPECT_EQ(next, n);
    }
  // run_shared: each rank computes its share only, and every rank ends with every result.
  const auto all = on_ranks<std::vector<long>>(3, [](const Ranks* ranks) {
    std::vector<long> v(10, -1);
    long computed = 0;
    run_shared(
        10, ranks,
        [&](long b, long e) {
          for (long i = b; i < e; ++i) v[static_cast<std::size_t>(i)] = i * i, ++computed;
        },
        [&](ByteWriter& w, long i) { w.put(v[static_cast<std::size_t>(i)]); },
        [&](ByteReader& r, long i) { r.get(v[static_cast<std::size_t>(i)]); });
    EXPECT_LE(computed, 4);
    EXPECT_EQ(sum_over_ranks(ranks, computed), 10);
    return v;
  });
  for (const auto& v : all)
    for (long i = 0; i < 10; ++i) EXPECT_EQ(v[static_cast<std::size_t>(i)], i * i);
}

Config small_robustness() {
  Config c;
  c.robustness.samples = 260;  // two rounds of draws (256, then 4)
  c.robustness.threads = 1;
  c.robustness.sweep_points = 3;
  c.robustness.worst_evaluations = 12;
  c.robustness.envelope_points = 21;
  c.robustness.margin_limit = 0.5;
  return c;
}

std::vector<rb::Candidate> pi_and_smc(const Config& c) {
  rb::Candidate pi{"pi", c.scenario}, smc{"smc", c.scenario};
  pi.scenario.controller = kind_of<CascadePi>();
  smc.scenario.controller = kind_of<SlidingMode>();
  return {pi, smc};
}

TEST(Ranks, ARobustnessAnalysisOnThreeRanksIsTheSingleProcessAnalysis) {
  const Config c = small_robustness();
  const auto candidates = pi_and_smc(c);
  const rb::Analysis one = rb::analyse(candidates, c);
  const auto three = on_ranks<rb::Analysis>(3, [&](const Ranks* ranks) {
    return rb::analyse(candidates, c, nullptr, nullptr, rb::Analyses{}, ranks);
  });
  for (int r = 0; r < 3; ++r) {
    const rb::Analysis& a = three[static_cast<std::size_t>(r)];
    const std::string on = "rank " + std::to_string(r);
    EXPECT_FALSE(a.interrupted);
    ASSERT_EQ(a.samples.size(), one.samples.size()) << on;
    ASSERT_EQ(a.sweeps.size(), one.sweeps.size()) << on;
    for (std::size_t s = 0; s < one.sweeps.size(); ++s)
      for (std::size_t k = 0; k < one.labels.size(); ++k)
        for (std::size_t p = 0; p < one.sweeps[s].deltas.size(); ++p)
          expect_same(a.sweeps[s].outcomes[k][p], one.sweeps[s].outcomes[k][p], on + " sweep " + std::to_string(s));
    for (std::size_t k = 0; k < one.monte_carlo.size(); ++k) {
      for (std::size_t i = 0; i < one.monte_carlo[k].size(); ++i)
        expect_same(a.monte_carlo[k][i], one.monte_carlo[k][i], on + " draw " + std::to_string(i));
      EXPECT_TRUE(same(a.cost_summary[k].p95, one.cost_summary[k].p95)) << on;
      for (std::size_t band = 0; band < 3; ++band)
        for (std::size_t t = 0; t < one.envelope.q[k][band].size(); ++t) {
          EXPECT_TRUE(same(a.envelope.q[k][band][t], one.envelope.q[k][band][t])) << on;
          EXPECT_TRUE(same(a.envelope.motor_error[k][band][t], one.envelope.motor_error[k][band][t])) << on;
        }
      EXPECT_TRUE(a.worst_cost[k].deltas == one.worst_cost[k].deltas) << on;
      EXPECT_EQ(a.worst_cost[k].evaluations, one.worst_cost[k].evaluations) << on;
      expect_same(a.worst_cost[k].outcome, one.worst_cost[k].outcome, on + " worst cost");
      expect_same(a.worst_margin[k].outcome, one.worst_margin[k].outcome, on + " worst margin");
      for (std::size_t j = 0; j < one.margins[k].size(); ++j) {
        EXPECT_TRUE(same(a.margins[k][j].lower, one.margins[k][j].lower)) << on;
        EXPECT_TRUE(same(a.margins[k][j].upper, one.margins[k][j].upper)) << on;
        EXPECT_EQ(a.margins[k][j].computed, one.margins[k][j].computed) << on;
      }
    }
  }
}

TEST(Ranks, ARobustTuningOnThreeRanksIsTheSingleProcessTuning) {
  Config c;
  c.tuning.starts = 2;
  c.tuning.threads = 2;  // each round's share of the runs on two threads on each rank
  c.tuning.global_evaluations = 16;
  c.tuning.local_evaluations = 10;
  c.scenario.controller = kind_of<SlidingMode>();
  const tuning::Problem problem(c, c.scenario.controller, true);
  const tuning::TuneResult one = tuning::tune(problem);
  const auto three = on_ranks<tuning::TuneResult>(3, [&](const Ranks* ranks) { return tuning::tune(problem, nullptr, nullptr, ranks); });
  for (const tuning::TuneResult& r : three) {
    EXPECT_EQ(r.status, one.status);
    ASSERT_EQ(r.history.size(), one.history.size());
    for (std::size_t i = 0; i < one.history.size(); ++i) {
      EXPECT_EQ(r.history[i].gains, one.history[i].gains) << i;
      EXPECT_TRUE(same(r.history[i].assessment.cost, one.history[i].assessment.cost)) << i;
      EXPECT_TRUE(same(r.history[i].assessment.merit, one.history[i].assessment.merit)) << i;
    }
    EXPECT_EQ(r.gains, one.gains);
  }
}

}  // namespace

// The closed loop does not allocate: the number of heap allocations of a run does not grow with
// its length. A binary of its own, because it replaces the global operator new.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "fjtune/simulator.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

using namespace fjtune;

namespace {
long allocations_of(Scenario s, double t_end, long log_every) {
  s.simulation.t_end = t_end;
  const long before = g_allocations.load();
  const SimResult r = simulate(s, {log_every});
  EXPECT_EQ(r.status, RunStatus::Ok);
  return g_allocations.load() - before;
}
}  // namespace

TEST(Allocation, TheLoopAllocatesNothingPerSample) {
  for (ControllerKind c : {kind_of<CascadePi>(), kind_of<SlidingMode>()}) {
    for (long log_every : {0L, 1L, 7L}) {
      Scenario s;
      s.controller = c;
      const long short_run = allocations_of(s, 1.0, log_every);
      const long long_run = allocations_of(s, 4.0, log_every);
      EXPECT_EQ(short_run, long_run) << to_string(c) << ", log every " << log_every;
      EXPECT_LE(long_run, 32);  // set-up only: validate() builds key names, the log is reserved once
    }
  }
}

TEST(Allocation, TheCounterCounts) {
  const long before = g_allocations.load();
  auto* p = new std::vector<double>(10);
  delete p;
  EXPECT_EQ(g_allocations.load() - before, 2);
}

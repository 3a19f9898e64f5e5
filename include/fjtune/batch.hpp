#pragma once
// Batched lockstep simulation (issue 13): many independent runs of the single joint or of an arm
// (docs/model.md section 8), advanced together, B scenarios at a time, in structure-of-arrays form with the batch index innermost, on
// the widest SIMD vectors the machine has (Highway, dispatched at run time: AVX-512, AVX2, SSE4,
// …). Each lane has its own true plant and initial state, and its own controller, current-loop,
// sensor and metrics state, and its own controller gains (a tuning's candidates batch together);
// the lanes of a batch share the controller's settings (its flags and options, nominal model,
// drive, current loop), as a Monte Carlo's draws or a robust tuning's plants do, and run the law's
// own step() in SIMD lanes (src/core/lanes-inl.h), each lane with its gains. A lane that diverges stops there
// (its SimResult says Diverged, with the scalar run's message) while the others go on.
//
//   scenarios ─► batchable? ─ no ─► simulate() (the scalar reference, unchanged)
//                    │ yes
//                    ▼
//   groups sharing the chain length, the controller (its settings, nominal model, drive and
//   current loop; not its gains), Ts, the sample count, n_sub, the trajectories and the sensor options ─► batches of B lanes ─► the lockstep loop ─► one SimResult per scenario, in order
//
// simulate() stays the reference: every lane computes its scenario's loop operation for
// operation in the scalar loop's order (loop.hpp, plant.hpp, simulator.hpp's rk4_step,
// controllers.hpp, sensors.hpp, metrics.hpp), and the plant's and the load estimate's sines and
// cosines are fjtune::sine's and fjtune::cosine's (sine.hpp: SLEEF's deterministic sin and cos,
// whose vector forms give the scalar forms' bits). So every lane is bit-identical to simulate() of its scenario, logs included (tested),
// whatever B, the thread count or the instruction set dispatched to (AVX-512, AVX2, SSE4, …).
#include <atomic>
#include <span>
#include <string>
#include <vector>

#include "fjtune/simulator.hpp"

namespace fjtune {

inline constexpr int kMaxBatchLanes = 64;

struct BatchOptions {
  int lanes = 16;          // B, scenarios advanced together, 1 … kMaxBatchLanes (16: two AVX-512 vectors, interleaved)
  long threads = 1;        // batches (and scalar runs) in parallel; 0: one per core (parallel_for)
  long log_every = 0;      // as RunOptions::log_every (every logged row is filled as simulate() fills it)
  // When set and true, the batches (and scalar runs) not yet begun are skipped: their results
  // stay default SimResults, which the caller must not read as runs (a caller that set it checks
  // it after the call). A batch already running finishes.
  const std::atomic<bool>* stop = nullptr;
};

// Whether simulate_many() runs this scenario in a batch; otherwise it runs simulate(). Batched:
// every controller of the registry, any chain length (1 … 6 joints), RK4, no active [disturbance], every plant parameter the lane loop does not model at
// its default (a parameter added to params.hpp is refused until the loop models it: docs/model.md
// section 9's Tc, Tst), an ideal current sensor but for its noise (no gain, offset or delay), and
// fjtune built with Highway. Anything else the batched loop does not model (a new sensor option, say)
// must be refused here.
bool batchable(const Scenario& s);

// Runs every scenario (validate() first: InputError as simulate() throws); result i is scenario
// i's. The batched ones go in groups of options.lanes, the rest through simulate().
std::vector<SimResult> simulate_many(std::span<const Scenario> scenarios, const BatchOptions& options = {});

// Whether the batched loop was compiled in (Highway found at build time), and the instruction
// set it dispatches to on this machine ("AVX3", "AVX2", "SSE4", …; "none" without Highway).
bool batch_available();
std::string batch_target();

// The instruction sets the batched loop was compiled for that this machine runs, best first; and,
// for tests and benchmarks, dispatching to one of them only ("": the best again). False, and no
// change, for a name not in the list.
std::vector<std::string> batch_targets();
bool dispatch_batch_to(const std::string& target);

}  // namespace fjtune

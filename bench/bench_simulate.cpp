// Speed of one default closed-loop run (2 s, 20,000 samples): the library's loop with RK4 and
// with CVODE, against a hand-written scalar loop of the same equations (the physical-limit
// baseline). Goal: RK4 within 1.2x of the hand-written loop. Run: make bench.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>

#include "fjtune/config.hpp"
#include "fjtune/simulator.hpp"

using namespace fjtune;

namespace {

// docs/model.md sections 1-6 for the PI cascade, written out in plain doubles: cubic reference,
// P-PI cascade with clamping, current loop, RK4 with one substep, and every metric of section 6
// (the same work as the library's loop); returns the metrics.
// The parameters arrive at run time, as they do in any configurable simulator, so that the
// compiler cannot fold them into the code.
struct HandParams {
  double R = 0.625, L = 1.595e-3, Jm = 1e-5, m1 = 0.8619, l1 = 0.3, J1 = 0.0065, N = 74,
         eta = 0.72, f = 1.164e-3, Kt = 0.0382, KE = 0.0382, K = 50, Ds = 0, b1 = 0, g = 9.81;
  double Ts = 1e-4, tf = 1.0, qf = M_PI / 2, Vdc = 24, Imax = 8;
  double kp_theta = 78.5, kp_omega = 3.66e-3, ki_omega = 0.287;
};

Metrics hand_written_pi_run(const HandParams& hp) {
  const auto [R, L, Jm, m1, l1, J1, N, eta, f, Kt, KE, K, Ds, b1, g, Ts, tf, qf, Vdc, Imax, kp_theta,
              kp_omega, ki_omega] = hp;
  const double wc = 2 * M_PI * 500, Tmax = Kt * Imax;
  const long n = 20000;
  double q = 0, w = 0, th = 0, Om = 0, I = 0, xi_w = 0, xi_i = 0, V_prev = 0, sum_I2 = 0, over = 0;
  Metrics m;
  auto deriv = [&](double q_, double w_, double th_, double Om_, double I_, double V, double* d) {
    const double tau = K * (th_ / N - q_) + Ds * (Om_ / N - w_);
    d[0] = w_;
    d[1] = (tau - m1 * g * l1 * fjtune::sine(q_) - b1 * w_) / J1;  // the model's sine, as simulate()
    d[2] = Om_;
    d[3] = (Kt * I_ - f * Om_ - tau / (eta * N)) / Jm;
    d[4] = (V - R * I_ - KE * Om_) / L;
  };
  for (long k = 0; k <= n; ++k) {
    const double t = k * Ts;
    double qr = qf, wr = 0;
    if (t < tf) {
      qr = 3 * qf * t * t / (tf * tf) - 2 * qf * t * t * t / (tf * tf * tf);
      wr = 6 * qf * t / (tf * tf) - 6 * qf * t * t / (tf * tf * tf);
    }
    const double e = N * wr + kp_theta * (N * qr - th) - Om;
    double u = kp_omega * e + xi_w;
    const double T = std::clamp(u, -Tmax, Tmax);
    if (u == T || e * u < 0) xi_w += ki_omega * e * Ts;
    const double ei = T / Kt - I;
    u = L * wc * ei + xi_i + KE * Om;
    const double V = std::clamp(u, -Vdc, Vdc);
    if (u == V || ei * u < 0) xi_i += R * wc * ei * Ts;
    const double e_q = qr - q;
    if (k < n) {
      m.iae_q += std::abs(e_q) * Ts;
      m.ise_q += e_q * e_q * Ts;
      m.itae_q += t * std::abs(e_q) * Ts;
      m.itae_theta += t * std::abs(N * qr - th) / N * Ts;
      m.copper_energy += R * I * I * Ts;
    }
    m.max_abs_e_q = std::max(m.max_abs_e_q, std::abs(e_q));
    m.final_e_q = e_q;
    over = std::max(over, q - qf);
    if (std::abs(q - qf) > 0.02 * qf) m.settling_time = t + Ts;
    m.peak_current = std::max(m.peak_current, std::abs(I));
    sum_I2 += I * I;
    m.peak_voltage = std::max(m.peak_voltage, std::abs(V));
    if (k > 0) m.tv_voltage += std::abs(V - V_prev);
    V_prev = V;
    if (k == n) break;
    double k1[5], k2[5], k3[5], k4[5];
    deriv(q, w, th, Om, I, V, k1);
    deriv(q + 0.5 * Ts * k1[0], w + 0.5 * Ts * k1[1], th + 0.5 * Ts * k1[2], Om + 0.5 * Ts * k1[3], I + 0.5 * Ts * k1[4], V, k2);
    deriv(q + 0.5 * Ts * k2[0], w + 0.5 * Ts * k2[1], th + 0.5 * Ts * k2[2], Om + 0.5 * Ts * k2[3], I + 0.5 * Ts * k2[4], V, k3);
    deriv(q + Ts * k3[0], w + Ts * k3[1], th + Ts * k3[2], Om + Ts * k3[3], I + Ts * k3[4], V, k4);
    q += Ts / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]);
    w += Ts / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]);
    th += Ts / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]);
    Om += Ts / 6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3]);
    I += Ts / 6 * (k1[4] + 2 * k2[4] + 2 * k3[4] + k4[4]);
  }
  m.overshoot = over / qf;
  m.rms_current = std::sqrt(sum_I2 / (n + 1));
  return m;
}

void check_same_result(benchmark::State& state, const Metrics& a, const Metrics& b) {
  for (const MetricInfo& info : kMetricInfo)
    if (info.name != "residual_vibration" &&  // the hand-written loop does not compute it
        std::abs(a.*info.member - b.*info.member) > 1e-9 * std::abs(b.*info.member))
      state.SkipWithError(("the hand-written loop and the library disagree on " + std::string(info.name) + ": " + std::to_string(a.*info.member) + " vs " + std::to_string(b.*info.member)).c_str());
}

void BM_HandWrittenLoop(benchmark::State& state) {
  Metrics m;
  HandParams hp;
  benchmark::DoNotOptimize(&hp);
  for (auto _ : state) benchmark::DoNotOptimize(m = hand_written_pi_run(hp));
  check_same_result(state, m, simulate(Scenario{}).metrics);
  state.SetItemsProcessed(state.iterations() * 20001);
}

void BM_Simulate(benchmark::State& state, ControllerKind c, IntegratorKind integrator) {
  Scenario s;
  s.controller = c;
  s.simulation.integrator = integrator;
  for (auto _ : state) benchmark::DoNotOptimize(simulate(s));
  state.SetItemsProcessed(state.iterations() * 20001);
}

// The default two-joint arm (configs/arm2.toml), 2 s: goal within 3x a single-joint run.
void BM_SimulateArm(benchmark::State& state, ControllerKind c) {
  Scenario s = load_scenario(std::string(FJTUNE_SOURCE_DIR) + "/configs/arm2.toml");
  s.controller = c;
  for (auto _ : state) benchmark::DoNotOptimize(simulate(s));
  state.SetItemsProcessed(state.iterations() * 20001);
}

}  // namespace

BENCHMARK_CAPTURE(BM_SimulateArm, arm2_pi_rk4, kind_of<CascadePi>())->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SimulateArm, arm2_smc_rk4, kind_of<SlidingMode>())->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HandWrittenLoop)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Simulate, pi_rk4, kind_of<CascadePi>(), IntegratorKind::Rk4)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Simulate, smc_rk4, kind_of<SlidingMode>(), IntegratorKind::Rk4)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Simulate, pi_cvode, kind_of<CascadePi>(), IntegratorKind::Cvode)->Unit(benchmark::kMillisecond);

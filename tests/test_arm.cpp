// The n-joint arm of docs/model.md section 8: its model against closed forms and against the
// Lagrangian differentiated numerically, energy, equilibrium, integrators, the reference table,
// and a controller defined here only, run through the same loop (the open registry).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <random>

#include "fjtune/config.hpp"
#include "fjtune/error.hpp"
#include "fjtune/loop.hpp"
#include "fjtune/simulator.hpp"

namespace fjtune {
namespace {

template <int NJ>
using Arm = ArmPlant<NJ>;

// The default arm of docs/model.md section 8 (configs/arm2.toml).
Scenario default_arm() { return load_scenario(std::string(FJTUNE_SOURCE_DIR) + "/configs/arm2.toml"); }

template <int NJ>
typename Arm<NJ>::template Params<double> random_params(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.5, 1.5);
  typename Arm<NJ>::template Params<double> p;
  for (auto& j : p) {
    j.m1 *= u(rng), j.l1 *= u(rng), j.a = 0.4 * u(rng), j.K *= u(rng), j.N *= u(rng);
    j.J1 = j.m1 * j.l1 * j.l1 * (1.0 + u(rng));  // >= m lc² (docs/model.md section 8)
  }
  return p;
}

// ---- An independent model: positions of the centres of mass, then the Lagrangian ----------
// p_k = Σ_{i<k} a_i (sin phi_i, -cos phi_i) + lc_k (sin phi_k, -cos phi_k), phi_k = q_1 + … + q_k.
template <int NJ>
struct Lagrangian {
  typename Arm<NJ>::template Params<double> p;

  // Kinetic energy T(q, w) by differentiating the positions along w (central differences of
  // exact positions: T is exact to the differences' O(h²)).
  void positions(const Eigen::VectorXd& q, std::vector<Eigen::Vector2d>& com, std::vector<double>& phi) const {
    com.assign(NJ, Eigen::Vector2d::Zero());
    phi.assign(NJ, 0.0);
    Eigen::Vector2d joint = Eigen::Vector2d::Zero();
    double angle = 0.0;
    for (int k = 0; k < NJ; ++k) {
      angle += q[k];
      phi[static_cast<std::size_t>(k)] = angle;
      const Eigen::Vector2d dir(std::sin(angle), -std::cos(angle));
      com[static_cast<std::size_t>(k)] = joint + p[static_cast<std::size_t>(k)].l1 * dir;
      joint += p[static_cast<std::size_t>(k)].a * dir;
    }
  }
  double kinetic(const Eigen::VectorXd& q, const Eigen::VectorXd& w) const {
    const double h = 1e-6;
    std::vector<Eigen::Vector2d> c1, c2;
    std::vector<double> f1, f2;
    positions(q + h * w, c1, f1);
    positions(q - h * w, c2, f2);
    double T = 0.0;
    for (int k = 0; k < NJ; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      const Eigen::Vector2d v = (c1[kk] - c2[kk]) / (2 * h);
      const double rate = (f1[kk] - f2[kk]) / (2 * h);
      T += 0.5 * (p[kk].m1 * v.squaredNorm() + (p[kk].J1 - p[kk].m1 * p[kk].l1 * p[kk].l1) * rate * rate);
    }
    return T;
  }
  double potential(const Eigen::VectorXd& q) const {
    std::vector<Eigen::Vector2d> c;
    std::vector<double> f;
    positions(q, c, f);
    double U = 0.0;
    for (int k = 0; k < NJ; ++k) U += p[static_cast<std::size_t>(k)].m1 * kGravity * c[static_cast<std::size_t>(k)].y();
    return U;
  }
  // A = ∂²T/∂w² (T = ½ wᵀAw is quadratic in w: A_ij = T(e_i + e_j) - T(e_i) - T(e_j)).
  Eigen::MatrixXd mass(const Eigen::VectorXd& q) const {
    Eigen::MatrixXd A(NJ, NJ);
    for (int i = 0; i < NJ; ++i)
      for (int j = 0; j < NJ; ++j) {
        const Eigen::VectorXd ei = Eigen::VectorXd::Unit(NJ, i), ej = Eigen::VectorXd::Unit(NJ, j);
        A(i, j) = kinetic(q, ei + ej) - kinetic(q, ei) - kinetic(q, ej);
      }
    return A;
  }
  Eigen::VectorXd gravity(const Eigen::VectorXd& q) const {
    Eigen::VectorXd G(NJ);
    const double h = 1e-6;
    for (int i = 0; i < NJ; ++i) {
      const Eigen::VectorXd e = Eigen::VectorXd::Unit(NJ, i);
      G[i] = (potential(q + h * e) - potential(q - h * e)) / (2 * h);
    }
    return G;
  }
  // c = (dA/dt) w - ½ ∂(wᵀ A w)/∂q, with dA/dt = Σ_k ∂A/∂q_k w_k.
  Eigen::VectorXd coriolis(const Eigen::VectorXd& q, const Eigen::VectorXd& w) const {
    const double h = 1e-5;
    Eigen::MatrixXd Adot = Eigen::MatrixXd::Zero(NJ, NJ);
    Eigen::VectorXd dq(NJ);
    for (int k = 0; k < NJ; ++k) {
      const Eigen::VectorXd e = Eigen::VectorXd::Unit(NJ, k);
      const Eigen::MatrixXd dA = (mass(q + h * e) - mass(q - h * e)) / (2 * h);
      Adot += dA * w[k];
      dq[k] = 0.5 * w.dot(dA * w);
    }
    return Adot * w - dq;
  }
};

template <int NJ>
void expect_matches_lagrangian(unsigned seed) {
  std::mt19937 rng(seed);
  Lagrangian<NJ> L{random_params<NJ>(rng)};
  std::uniform_real_distribution<double> angle(-2.0, 2.0), rate(-3.0, 3.0);
  typename Arm<NJ>::template Vec<double> q, w;
  for (int j = 0; j < NJ; ++j) q[j] = angle(rng), w[j] = rate(rng);
  const Eigen::MatrixXd A = Arm<NJ>::template mass_matrix<double>(L.p, q);
  const Eigen::VectorXd G = Arm<NJ>::template gravity<double>(L.p, q);
  const Eigen::VectorXd c = Arm<NJ>::template coriolis<double>(L.p, q, w);
  EXPECT_LT((A - L.mass(q)).cwiseAbs().maxCoeff(), 1e-6 * A.cwiseAbs().maxCoeff()) << "n = " << NJ;
  EXPECT_LT((G - L.gravity(q)).cwiseAbs().maxCoeff(), 1e-6 * (1 + G.cwiseAbs().maxCoeff())) << "n = " << NJ;
  EXPECT_LT((c - L.coriolis(q, w)).cwiseAbs().maxCoeff(), 1e-4 * (1 + c.cwiseAbs().maxCoeff())) << "n = " << NJ;
  EXPECT_GT(A.llt().matrixLLT().diagonal().minCoeff(), 0.0);  // positive definite
  // The simulation's fused pass gives the same A and c, and derivative's link accelerations solve
  // A w' = tau_s - c - G - b w with the Lagrangian's A, c and G.
  typename Arm<NJ>::template Mat<double> A2;
  typename Arm<NJ>::template Vec<double> c2, G2;
  Arm<NJ>::template links<double>(L.p, q, w, A2, c2, G2);
  EXPECT_LT((A2 - A).cwiseAbs().maxCoeff(), 1e-13 * A.cwiseAbs().maxCoeff()) << "n = " << NJ;
  EXPECT_LT((c2 - c).cwiseAbs().maxCoeff(), 1e-12 * (1 + c.cwiseAbs().maxCoeff())) << "n = " << NJ;
  EXPECT_LT((G2 - G).cwiseAbs().maxCoeff(), 1e-12 * (1 + G.cwiseAbs().maxCoeff())) << "n = " << NJ;
  typename Arm<NJ>::template State<double> x = Arm<NJ>::template State<double>::Zero();
  std::uniform_real_distribution<double> wind(-50.0, 50.0);
  for (int j = 0; j < NJ; ++j) {
    x[Arm<NJ>::index(kQ, j)] = q[j], x[Arm<NJ>::index(kW, j)] = w[j];
    x[Arm<NJ>::index(kTheta, j)] = wind(rng), x[Arm<NJ>::index(kOmega, j)] = wind(rng);
  }
  const auto dx = Arm<NJ>::template derivative<double>(x, Arm<NJ>::template Input<double>::Zero(), L.p);
  Eigen::VectorXd tau(NJ), acc(NJ);
  for (int j = 0; j < NJ; ++j) {
    const auto& pj = L.p[static_cast<std::size_t>(j)];
    tau[j] = pj.K * (x[Arm<NJ>::index(kTheta, j)] / pj.N - q[j]) + pj.Ds * (x[Arm<NJ>::index(kOmega, j)] / pj.N - w[j]) -
             pj.b1 * w[j];
    acc[j] = dx[Arm<NJ>::index(kW, j)];
  }
  const Eigen::VectorXd expected = L.mass(q).ldlt().solve(tau - L.coriolis(q, w) - L.gravity(q));
  EXPECT_LT((acc - expected).cwiseAbs().maxCoeff(), 1e-4 * (1 + expected.cwiseAbs().maxCoeff())) << "n = " << NJ;
  // The model's own Cholesky solve (fixed summation order) is Eigen's LLT solve to rounding.
  const typename Arm<NJ>::template Vec<double> rhs = tau - c;
  const typename Arm<NJ>::template Vec<double> mine = Arm<NJ>::template cholesky_solve<double>(A2, rhs);
  const typename Arm<NJ>::template Vec<double> eigen = A2.llt().solve(rhs);
  EXPECT_LT((mine - eigen).cwiseAbs().maxCoeff(), 1e-11 * (1 + eigen.cwiseAbs().maxCoeff())) << "n = " << NJ;
}

TEST(Arm, MassMatrixCoriolisAndGravityAreTheLagrangians) {
  for (unsigned seed = 1; seed <= 3; ++seed) {
    expect_matches_lagrangian<2>(seed);
    expect_matches_lagrangian<3>(seed);
    expect_matches_lagrangian<6>(seed);
  }
}

TEST(Arm, TwoLinkTermsMatchTheClosedFormsOfModelMd) {
  std::mt19937 rng(7);
  const auto p = random_params<2>(rng);
  const double q1 = 0.7, q2 = -1.1, w1 = 1.3, w2 = -0.4, g = kGravity;
  const double m1 = p[0].m1, m2 = p[1].m1, lc1 = p[0].l1, lc2 = p[1].l1, a1 = p[0].a, J1 = p[0].J1, J2 = p[1].J1;
  const double h = m2 * a1 * lc2;
  const Eigen::Vector2d q(q1, q2), w(w1, w2);
  const Eigen::Matrix2d A = Arm<2>::mass_matrix<double>(p, q);
  const Eigen::Vector2d c = Arm<2>::coriolis<double>(p, q, w), G = Arm<2>::gravity<double>(p, q);
  EXPECT_NEAR(A(0, 0), J1 + J2 + m2 * a1 * a1 + 2 * h * std::cos(q2), 1e-12);
  EXPECT_NEAR(A(0, 1), J2 + h * std::cos(q2), 1e-12);
  EXPECT_NEAR(A(1, 0), J2 + h * std::cos(q2), 1e-12);
  EXPECT_NEAR(A(1, 1), J2, 1e-12);
  EXPECT_NEAR(c[0], -h * std::sin(q2) * (2 * w1 * w2 + w2 * w2), 1e-12);
  EXPECT_NEAR(c[1], h * std::sin(q2) * w1 * w1, 1e-12);
  EXPECT_NEAR(G[0], (m1 * lc1 + m2 * a1) * g * std::sin(q1) + m2 * lc2 * g * std::sin(q1 + q2), 1e-12);
  EXPECT_NEAR(G[1], m2 * lc2 * g * std::sin(q1 + q2), 1e-12);
}

TEST(Arm, OneJointIsTheSingleJointBitForBit) {
  // docs/model.md section 1, written out here independently of the arm's code.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  PlantParams<double> p;
  p.Ds = 0.01, p.b1 = 0.002;
  for (int trial = 0; trial < 100; ++trial) {
    State x;
    for (int i = 0; i < 5; ++i) x[i] = u(rng) * (i == kTheta ? 74.0 : 1.0);
    const double V = 10 * u(rng);
    const double tau_s = p.K * (x[kTheta] / p.N - x[kQ]) + p.Ds * (x[kOmega] / p.N - x[kW]);
    const State dx = Arm<1>::derivative<double>(x, Input{V}, std::array{p});
    EXPECT_EQ(dx[kQ], x[kW]);
    // The model's sine is fjtune::sine (sine.hpp), within a few ulp of std::sin.
    EXPECT_EQ(dx[kW], (tau_s - p.m1 * kGravity * p.l1 * sine(x[kQ]) - p.b1 * x[kW]) / p.J1);
    EXPECT_NEAR(dx[kW], (tau_s - p.m1 * kGravity * p.l1 * std::sin(x[kQ]) - p.b1 * x[kW]) / p.J1, 1e-13 * std::abs(dx[kW]) + 1e-13);
    EXPECT_EQ(dx[kTheta], x[kOmega]);
    EXPECT_EQ(dx[kOmega], (p.Kt * x[kI] - p.f * x[kOmega] - tau_s / (p.eta * p.N)) / p.Jm);
    EXPECT_EQ(dx[kI], (V - p.R * x[kI] - p.KE * x[kOmega]) / p.L);
  }
}

TEST(Arm, LosslessArmConservesEnergy) {
  std::mt19937 rng(11);
  auto p = random_params<3>(rng);
  for (auto& j : p) j.R = j.f = j.b1 = j.Ds = 0.0, j.eta = 1.0, j.Kt = j.KE;
  Arm<3>::State<double> x = Arm<3>::State<double>::Zero();
  x << 0.5, -0.8, 1.2, 0.3, -0.2, 0.9, 0.5 * p[0].N, -0.7 * p[1].N, 1.0 * p[2].N, 0, 0, 0, 0.1, -0.2, 0.05;
  const double E0 = Arm<3>::energy<double>(x, p);
  const Arm<3>::Input<double> V = Arm<3>::Input<double>::Zero();
  double drift = 0.0;
  for (int k = 0; k < 200000; ++k) {  // 1 s at 5 µs
    rk4_step<3>(x, V, 5e-6, 1, p);
    if (k % 1000 == 0) drift = std::max(drift, std::abs(Arm<3>::energy<double>(x, p) - E0));
  }
  EXPECT_LT(drift, 1e-9 * std::abs(E0));
  EXPECT_GT(std::abs(x[0] - 0.5), 1e-2);  // it moved
}

TEST(Arm, StaticEquilibriumIsHeld) {
  std::mt19937 rng(5);
  const auto p = random_params<3>(rng);
  const Eigen::Vector3d q(0.4, -0.9, 1.3);
  const Arm<3>::State<double> x = Arm<3>::equilibrium<double>(p, q);
  Arm<3>::Input<double> V;
  for (int j = 0; j < 3; ++j) V[j] = p[static_cast<std::size_t>(j)].R * x[Arm<3>::index(kI, j)];
  const Arm<3>::State<double> dx = Arm<3>::derivative<double>(x, V, p);
  EXPECT_LT(dx.cwiseAbs().maxCoeff(), 1e-10);
}

TEST(Arm, JacobianIsTheDerivativeOfTheModel) {
  std::mt19937 rng(9);
  const auto p = random_params<2>(rng);
  Arm<2>::State<double> x;
  for (int i = 0; i < 10; ++i) x[i] = 0.3 * (i + 1) * (i % 2 ? -1 : 1);
  const auto A = Arm<2>::jacobian(x, p);
  const Arm<2>::Input<double> V(3.0, -2.0);
  for (int c = 0; c < 10; ++c) {
    const double h = 1e-6 * (1 + std::abs(x[c]));
    Arm<2>::State<double> xp = x, xm = x;
    xp[c] += h, xm[c] -= h;
    const Arm<2>::State<double> fd = (Arm<2>::derivative<double>(xp, V, p) - Arm<2>::derivative<double>(xm, V, p)) / (2 * h);
    EXPECT_LT((A.col(c) - fd).cwiseAbs().maxCoeff(), 1e-5 * (1 + fd.cwiseAbs().maxCoeff())) << "column " << c;
  }
}

TEST(Arm, Rk4AgreesWithCvode) {
  Scenario s = default_arm();
  const SimResult rk4 = simulate(s, {1});
  s.simulation.integrator = IntegratorKind::Cvode;
  const SimResult cvode = simulate(s, {1});
  ASSERT_EQ(rk4.status, RunStatus::Ok);
  ASSERT_EQ(cvode.status, RunStatus::Ok);
  ASSERT_EQ(rk4.log.size(), cvode.log.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < rk4.log.size(); ++i) worst = std::max(worst, std::abs(rk4.log[i].q - cvode.log[i].q));
  EXPECT_LT(worst, 1e-7);
}

// docs/model.md section 8's reference table, joint 1 / joint 2, to 0.1 %.
TEST(Arm, DefaultArmMatchesTheReferenceTable) {
  struct Row {
    ControllerKind c;
    std::array<double, 2> itae_theta, tv_voltage, final_e_q;
  };
  for (const Row& r : {Row{kind_of<CascadePi>(), {5.918e-4, 2.665e-4}, {30.10, 9.820}, {0.1385, 0.03564}},
                       Row{kind_of<SlidingMode>(), {7.153e-2, 3.363e-4}, {38.98, 9.321}, {0.1174, 0.03156}}}) {
    Scenario s = default_arm();
    s.controller = r.c;
    const SimResult res = simulate(s);
    ASSERT_EQ(res.status, RunStatus::Ok) << res.message;
    ASSERT_EQ(res.joint_metrics.size(), 2u);
    for (std::size_t j = 0; j < 2; ++j) {
      const Metrics& m = res.joint_metrics[j];
      EXPECT_NEAR(m.itae_theta, r.itae_theta[j], 1e-3 * r.itae_theta[j]) << to_string(r.c) << " joint " << j + 1;
      EXPECT_NEAR(m.tv_voltage, r.tv_voltage[j], 1e-3 * r.tv_voltage[j]) << to_string(r.c) << " joint " << j + 1;
      EXPECT_NEAR(m.final_e_q, r.final_e_q[j], 1e-3 * r.final_e_q[j]) << to_string(r.c) << " joint " << j + 1;
    }
    // The aggregate of docs/model.md section 8.
    EXPECT_DOUBLE_EQ(res.metrics.itae_theta, res.joint_metrics[0].itae_theta + res.joint_metrics[1].itae_theta);
    EXPECT_DOUBLE_EQ(res.metrics.peak_current, std::max(res.joint_metrics[0].peak_current, res.joint_metrics[1].peak_current));
    EXPECT_DOUBLE_EQ(res.metrics.final_e_q, res.joint_metrics[0].final_e_q);  // the larger one
  }
}

TEST(Arm, ConfigNamesTheKeyAndTheJoint) {
  auto error_of = [](const std::vector<std::string>& sets) {
    try {
      load_config(std::string(FJTUNE_SOURCE_DIR) + "/configs/arm2.toml", sets);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error_of({"plant.K=[50.0, -1.0]"}), "--set plant.K=[50.0, -1.0]: plant.K[2] must be > 0, got -1");
  EXPECT_EQ(error_of({"plant.K=[1.0, 2.0, 3.0]"}),
            "--set plant.K=[1.0, 2.0, 3.0]: plant.K must have plant.joints = 2 values (one per joint, base outwards), got 3");
  EXPECT_NE(error_of({"plant.J1=[0.1, 0.001]"}).find("plant.J1[2] must be >= m1 l1^2 = 0.016"), std::string::npos);
  EXPECT_EQ(error_of({}), "");
  // A scalar sets every joint.
  const Scenario s = load_scenario(std::string(FJTUNE_SOURCE_DIR) + "/configs/arm2.toml", {"plant.K=40"});
  EXPECT_EQ(s.plant[0].K, 40.0);
  EXPECT_EQ(s.plant[1].K, 40.0);
  EXPECT_EQ(s.nominal[1].N, 50.0);  // the gear ratio is shared
  // The resolved configuration reads back to the same arm.
  const Config c = load_config(std::string(FJTUNE_SOURCE_DIR) + "/configs/arm2.toml");
  const Config back = load_config_text(to_toml(c), "resolved");
  EXPECT_EQ(to_toml(back), to_toml(c));
  EXPECT_EQ(back.scenario.plant[1].a, 0.3);
  EXPECT_EQ(back.scenario.trajectory.qf[1], c.scenario.trajectory.qf[1]);
}

// A third controller defined in this file only: a PD on the motor angle. The loop, the log and
// the metrics take it as they take the registered ones.
class MotorPd : public SampledLaw<MotorPd, 0, 1> {
 public:
  struct Gains {
    double kp = 2.0;    // N m/rad
    double kd = 0.02;   // N m s/rad
    bool deflection_comp = false;
    bool operator==(const Gains&) const = default;
  };
  static constexpr std::string_view kName = "pd";
  static constexpr std::string_view kDisplayName = "PD";
  static constexpr std::array<GainField<Gains>, 2> kGains{{{"kp", "N m/rad", "", &Gains::kp, 0.02, 200.0}, {"kd", "N m s/rad", "", &Gains::kd, 2e-4, 2.0}}};
  static constexpr std::array<FlagField<Gains>, 0> kFlags{};
  static constexpr std::array<ChannelSpec, 1> kChannels{{{"e_theta", "rad", "motor angle error"}}};
  static constexpr bool kUsesLoadEstimate = true;

  MotorPd(const Gains& g, const PlantParams<double>& nom, const DriveLimits& d, double)
      : g_(g), nom_(nom), limit_(nom.Kt * d.Imax) {}
  template <class T>
  T output(const ControlInputT<T>& in, const States<T>&) const {
    return g_.kp * (in.r.theta - in.m.theta) + g_.kd * (in.r.Omega - in.m.Omega) + in.gravity / (nom_.eta * nom_.N);
  }
  template <class T>
  States<T> advance(const ControlInputT<T>&, const States<T>&) const {
    return {};
  }
  template <class T>
  T step(const ControlInputT<T>& in, States<T>& x, Channels<T>& channels) const {
    channels[0] = in.r.theta - in.m.theta;
    return saturate(output(in, x), limit_);
  }
  static std::string no_linearisation(const Gains&) { return {}; }

 private:
  Gains g_;
  PlantParams<double> nom_;
  double limit_;
  double e_ = 0.0;
  States<double> x_{};
};
static_assert(PositionControllerType<MotorPd>);

TEST(Arm, AControllerDefinedOutsideTheRegistryRunsThroughTheSameLoop) {
  Scenario s = default_arm();
  PerJoint<MotorPd::Gains> gains{};
  const SimResult r = simulate_with<MotorPd, 2>(s, gains, {10});  // the 2-link loop only: one instantiation
  ASSERT_EQ(r.status, RunStatus::Ok) << r.message;
  ASSERT_EQ(r.channels.size(), 1u);
  EXPECT_EQ(r.channels[0].name, "e_theta");
  ASSERT_EQ(r.log.size() % 2, 0u);
  const LogRow& last = r.log[r.log.size() - 1];  // joint 2 at t_end
  EXPECT_DOUBLE_EQ(last.channels[0], last.theta_ref - last.theta_m);
  // Gravity-compensated PD: both joints end near their targets (motor side).
  for (std::size_t j = 0; j < 2; ++j) EXPECT_LT(std::abs(r.log[r.log.size() - 2 + j].theta_ref - r.log[r.log.size() - 2 + j].theta) / s.plant[j].N, 0.02);
}

}  // namespace
}  // namespace fjtune

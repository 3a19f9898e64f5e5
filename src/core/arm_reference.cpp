// The arm's inverses for the link-side laws, docs/model.md section 12.9: see
// include/fjtune/link_controllers.hpp (arm_inverse, arm_design_models).
//
// tau_r(t) = A(q) a + c(q, w) + G(q) + b∘w along the references is evaluated once on a
// second-order jet in t: each scalar carries (f, f', f''), the references enter as
// q = (q, w, a), w = (w, a, j), a = (a, j, s), and the sums, products and sines of section 8's
// A, c and G (ArmPlant::links, the simulator's own) carry the derivatives exactly. G's jet is the
// quasi-static inverse's (12.3: Omega_d, dOmega_d are the time derivatives of theta_d).
#include <array>
#include <cmath>

#include <Eigen/Core>

#include "fjtune/link_controllers.hpp"
#include "fjtune/plant.hpp"

namespace fjtune {
namespace {

// A value with its first two time derivatives.
struct TimeJet {
  double v = 0.0, d = 0.0, dd = 0.0;
  TimeJet() = default;
  TimeJet(double value) : v(value) {}  // NOLINT: a constant, as Eigen and ArmPlant write T(0), T(kGravity)
  TimeJet(double value, double rate, double acceleration) : v(value), d(rate), dd(acceleration) {}
  friend TimeJet operator+(const TimeJet& x, const TimeJet& y) { return {x.v + y.v, x.d + y.d, x.dd + y.dd}; }
  friend TimeJet operator-(const TimeJet& x, const TimeJet& y) { return {x.v - y.v, x.d - y.d, x.dd - y.dd}; }
  friend TimeJet operator*(const TimeJet& x, const TimeJet& y) {
    return {x.v * y.v, x.d * y.v + x.v * y.d, x.dd * y.v + 2.0 * x.d * y.d + x.v * y.dd};
  }
  TimeJet& operator+=(const TimeJet& y) { return *this = *this + y; }
  // Found by ArmPlant's sine()/cosine() (sine.hpp: "anything else takes its own sin").
  friend TimeJet sin(const TimeJet& x) {
    const double s = sine(x.v), c = cosine(x.v);
    return {s, c * x.d, c * x.dd - s * x.d * x.d};
  }
  friend TimeJet cos(const TimeJet& x) {
    const double s = sine(x.v), c = cosine(x.v);
    return {c, -s * x.d, -s * x.dd - c * x.d * x.d};
  }
};

}  // namespace
}  // namespace fjtune

namespace Eigen {
template <>
struct NumTraits<fjtune::TimeJet> : GenericNumTraits<double> {
  using Real = fjtune::TimeJet;
  using NonInteger = fjtune::TimeJet;
  using Nested = fjtune::TimeJet;
  using Literal = fjtune::TimeJet;
  enum { IsComplex = 0, IsInteger = 0, IsSigned = 1, RequireInitialization = 1, ReadCost = 3, AddCost = 3, MulCost = 9 };
};
}  // namespace Eigen

namespace fjtune {
namespace {

template <int NJ>
struct ArmJets {
  std::array<TimeJet, NJ> tau, G;  // tau_r and G(q) along the references, with their jets
};

template <int NJ>
ArmJets<NJ> arm_jets(const std::array<PlantParams<double>, NJ>& nominal, const std::array<ReferenceSample, NJ>& r) {
  using Plant = ArmPlant<NJ>;
  typename Plant::template Vec<TimeJet> q, w, a, c, G;
  typename Plant::template Mat<TimeJet> A;
  for (int j = 0; j < NJ; ++j) {
    const ReferenceSample& rj = r[static_cast<std::size_t>(j)];
    q[j] = {rj.q, rj.w, rj.a};
    w[j] = {rj.w, rj.a, rj.j};
    a[j] = {rj.a, rj.j, rj.s};
  }
  Plant::links(nominal, q, w, A, c, G);
  ArmJets<NJ> out;
  for (int j = 0; j < NJ; ++j) {
    TimeJet tau = c[j] + G[j] + TimeJet(nominal[static_cast<std::size_t>(j)].b1) * w[j];
    for (int k = 0; k < NJ; ++k) tau += A(j, k) * a[k];
    out.tau[static_cast<std::size_t>(j)] = tau;
    out.G[static_cast<std::size_t>(j)] = G[j];
  }
  return out;
}

}  // namespace

template <int NJ>
std::array<FlatReference, NJ> arm_inverse(ArmReference kind, const std::array<PlantParams<double>, NJ>& nominal,
                                          const std::array<ReferenceSample, NJ>& reference) {
  const ArmJets<NJ> jets = arm_jets<NJ>(nominal, reference);
  std::array<FlatReference, NJ> out{};
  for (std::size_t j = 0; j < NJ; ++j) {
    const PlantParams<double>& p = nominal[j];
    const ReferenceSample& r = reference[j];
    // The deflection K⁻¹ (spring torque): tau_r for the flat inverse, G for the quasi-static one.
    const TimeJet& spring = kind == ArmReference::Flat ? jets.tau[j] : jets.G[j];
    FlatReference& f = out[j];
    f.theta = p.N * (r.q + spring.v / p.K);
    f.Omega = p.N * (r.w + spring.d / p.K);
    f.dOmega = p.N * (r.a + spring.dd / p.K);
    f.torque = p.Jm * f.dOmega + motor_friction(p, f.Omega) + jets.tau[j].v / (p.eta * p.N);
  }
  return out;
}

template <int NJ>
std::array<JointDesignModel, NJ> arm_design_models(const std::array<PlantParams<double>, NJ>& nominal,
                                                   const std::array<double, NJ>& q0) {
  using Plant = ArmPlant<NJ>;
  std::array<JointDesignModel, NJ> out{};
  for (int j = 0; j < NJ; ++j) {
    // dG_j/dq_j: a jet whose rate is 1 in q_j alone (at rest, so no velocity terms).
    typename Plant::template Vec<TimeJet> q, w, c, G;
    typename Plant::template Mat<TimeJet> A;
    for (int k = 0; k < NJ; ++k) {
      q[k] = {q0[static_cast<std::size_t>(k)], k == j ? 1.0 : 0.0, 0.0};
      w[k] = TimeJet(0.0);
    }
    Plant::links(nominal, q, w, A, c, G);
    out[static_cast<std::size_t>(j)] = {A(j, j).v, G[j].d};
  }
  return out;
}

#define FJTUNE_ARM_REFERENCE(NJ)                                                                                    \
  template std::array<FlatReference, NJ> arm_inverse<NJ>(ArmReference, const std::array<PlantParams<double>, NJ>&, \
                                                         const std::array<ReferenceSample, NJ>&);                  \
  template std::array<JointDesignModel, NJ> arm_design_models<NJ>(const std::array<PlantParams<double>, NJ>&,     \
                                                                  const std::array<double, NJ>&);
FJTUNE_CHAIN_LENGTHS(FJTUNE_ARM_REFERENCE)
#undef FJTUNE_ARM_REFERENCE

}  // namespace fjtune

// The position controllers' linear parts at the hold (docs/model.md sections 10 and 12.8): the
// AutoDiffScalar derivatives of each law's own sample map (output<T>, advance<T>: controllers.hpp,
// link_controllers.hpp) and, for the link-side laws, of the loop's link-speed estimate
// (link_speed_step<T>, sensors.hpp). Nothing here is written per law. See analysis.hpp.
#include <fmt/format.h>

#include <array>
#include <cmath>
#include <type_traits>
#include <vector>

#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>

#include "fjtune/analysis.hpp"
#include "fjtune/plant.hpp"
#include "fjtune/sensors.hpp"

namespace fjtune::analysis {

namespace {

// The sample map of law C at the hold q_hold, differentiated:
//   states  x = (q_m,k-1, w_m,k-1 | the law's integrators),   the first two only for a link-side law,
//   inputs  y = (q_m | theta_m, Omega_m),                       q_m only for a link-side law,
//   w_m = link_speed_step(w_m,k-1, q_m,k-1, q_m),  gravity = the nominal estimate at theta_m/N,
//   T* = output(in, x),  x+ = (q_m, w_m | advance(in, x)).
// The point: the measurements at the rigid hold (q_m = q_hold, theta_m = N_nom q_hold, Omega_m = 0)
// with references equal to them and integrators at zero, so every error is zero and the SMC
// family is inside its boundary layer; section 10 linearises the load estimate at q_hold. The
// maps are otherwise linear in what they feed back, so the point sets nothing else.
// States that cannot reach T* are left out (an unused integral would be an eigenvalue at 1).
template <class C>
StateSpace law_linear_part(const Scenario& sc, double q_hold) {
  constexpr bool link = kUsesLink<C>;
  constexpr int nl = link ? 2 : 0;                     // the link-speed estimate's states
  constexpr int nc = static_cast<int>(C::kStates);     // the law's integrators
  constexpr int nx = nl + nc;
  constexpr int ny = link ? 3 : 2;
  constexpr int nv = nx + ny;
  using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, nv, 1>>;
  const PlantParams<double>& nom = sc.nominal[0];
  const double Ts = sc.simulation.Ts;
  const C law = make_controller<C>(sc.gains_of<C>(), nom, sc.drive, Ts, JointTarget{sc.trajectory.final_angle(), std::nullopt});

  const double theta0 = nom.N * q_hold;
  std::array<double, nv> at{};
  if constexpr (link) at[0] = q_hold;  // q_m,k-1
  const int y0 = nx;                    // the first input's variable
  if constexpr (link) at[y0] = q_hold;
  at[y0 + ny - 2] = theta0;
  std::array<AD, nv> v;
  for (int i = 0; i < nv; ++i) v[static_cast<std::size_t>(i)] = AD(at[static_cast<std::size_t>(i)], nv, i);

  ControlInputT<AD> in;
  in.r = MotorReference{theta0, 0.0, 0.0};
  in.link = ReferenceSample{q_hold, 0.0, 0.0, 0.0, 0.0};
  in.m.q = link ? v[static_cast<std::size_t>(y0)] : AD(q_hold);
  in.m.theta = v[static_cast<std::size_t>(y0 + ny - 2)];
  in.m.Omega = v[static_cast<std::size_t>(y0 + ny - 1)];
  if constexpr (C::kUsesLoadEstimate) {
    using Plant = ArmPlant<1>;
    typename Plant::template Vec<AD> q_hat;
    q_hat[0] = in.m.theta / nom.N;
    typename Plant::template Params<AD> p;
    p[0] = nom.cast<AD>();
    in.gravity = Plant::template gravity<AD>(p, q_hat)[0];
  }
  std::array<AD, nx> next;
  if constexpr (link) {
    const double a = LinkSpeedEstimate(sc.sensors.link_speed_hz, Ts).gain();
    in.w_m = link_speed_step<AD>(v[1], v[0], in.m.q, a, Ts);
    next[0] = in.m.q;
    next[1] = in.w_m;
  }
  typename C::template States<AD> x;
  for (int i = 0; i < nc; ++i) x[static_cast<std::size_t>(i)] = v[static_cast<std::size_t>(nl + i)];
  const AD u = law.output(in, x);
  const typename C::template States<AD> x_next = law.advance(in, x);
  for (int i = 0; i < nc; ++i) next[static_cast<std::size_t>(nl + i)] = x_next[static_cast<std::size_t>(i)];

  Eigen::MatrixXd A(nx, nx), B(nx, ny);
  for (int i = 0; i < nx; ++i) {
    A.row(i) = next[static_cast<std::size_t>(i)].derivatives().head(nx).transpose();
    B.row(i) = next[static_cast<std::size_t>(i)].derivatives().tail(ny).transpose();
  }
  const Eigen::RowVectorXd Cr = u.derivatives().head(nx).transpose();
  const Eigen::RowVectorXd Dr = u.derivatives().tail(ny).transpose();

  // The states that reach the output, directly or through one another.
  std::array<bool, nx> used{};
  for (int s = 0; s < nx; ++s) used[static_cast<std::size_t>(s)] = Cr(s) != 0.0;
  for (bool grew = true; grew;) {
    grew = false;
    for (int s = 0; s < nx; ++s)
      for (int t = 0; t < nx; ++t)
        if (!used[static_cast<std::size_t>(s)] && used[static_cast<std::size_t>(t)] && A(t, s) != 0.0)
          used[static_cast<std::size_t>(s)] = grew = true;
  }
  std::vector<Eigen::Index> keep;
  for (int s = 0; s < nx; ++s)
    if (used[static_cast<std::size_t>(s)]) keep.push_back(s);
  const auto n = static_cast<Eigen::Index>(keep.size());
  StateSpace c;
  c.A = Eigen::MatrixXd(n, n);
  c.B = Eigen::MatrixXd(n, ny);
  c.C = Eigen::MatrixXd(1, n);
  c.D = Dr;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index ki = keep[static_cast<std::size_t>(i)];
    for (Eigen::Index j = 0; j < n; ++j) c.A(i, j) = A(ki, keep[static_cast<std::size_t>(j)]);
    c.B.row(i) = B.row(ki);
    c.C(0, i) = Cr(ki);
  }
  return c;
}

}  // namespace

std::optional<StateSpace> controller_linear_part(const Scenario& sc, double q_hold, std::string* why_not) {
  if (sc.joints != 1) {
    if (why_not)
      *why_not = fmt::format("the linear analysis (docs/model.md section 10) is of one joint; this arm has plant.joints = {}", sc.joints);
    return std::nullopt;
  }
  return visit_controller(sc.controller, [&](auto tag) -> std::optional<StateSpace> {
    using C = typename decltype(tag)::type;
    const std::string reason = C::no_linearisation(sc.gains_of<C>());
    if (!reason.empty()) {
      if (why_not) *why_not = reason;
      return std::nullopt;
    }
    return law_linear_part<C>(sc, q_hold);
  });
}

}  // namespace fjtune::analysis

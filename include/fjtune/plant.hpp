#pragma once
// The plant ODE: a planar chain of n flexible joints, each driven by a BLDC motor through a
// gearbox (docs/model.md section 8, paper eqs. 1-2); n = 1 is docs/model.md section 1, number for number.
//
// State [q_1..q_n, w_1..w_n, theta_1..theta_n, Omega_1..Omega_n, I_1..I_n], input [V_1..V_n]:
//   tau_s,j = K_j (theta_j/N_j - q_j) + Ds_j (Omega_j/N_j - w_j)            spring, link side
//   A(q) w' + c(q, w) + G(q) + b∘w = tau_s                                  links
//   Jm_j Omega_j' = Kt_j I_j - f_j Omega_j - tau_s,j/(eta_j N_j)             motors + gearboxes
//   L_j I_j' = V_j - R_j I_j - KE_j Omega_j                                  windings
// with phi_k = q_1 + … + q_k the absolute link angles and, per link i (base outwards),
//   s_i = m_i lc_i + a_i Σ_{k>i} m_k                        (first mass moment carried by link i)
//   M_ii = J_i + a_i² Σ_{k>i} m_k,  M_il = a_min s_max cos(phi_i - phi_l)   (absolute-angle mass matrix)
//   A = Sᵀ M S with phi = S q (S lower-triangular ones);  G_j = Σ_{i>=j} g s_i sin(phi_i);
//   c_j = Σ_{i>=j} Σ_{l≠i} a_min s_max sin(phi_i - phi_l) phi_l'²  (from the Lagrangian of §8).
// For n = 1 this is J1 w' = tau_s - m1 g l1 sin(q) - b1 w, evaluated in the same order as ever.
// Const, stateless and templated on the scalar (double, ceres::Jet, Eigen::AutoDiffScalar).
#include <Eigen/Core>
#include <array>
#include <string>
#include <type_traits>
#include <utility>
#include <unsupported/Eigen/AutoDiff>

#include "fjtune/params.hpp"

namespace fjtune {

inline constexpr int kMaxJoints = 6;  // docs/model.md section 8: 1 <= n <= 6

// Every chain length, for the few places that must name each one (explicit instantiations and
// their extern declarations): X(1) … X(kMaxJoints).
#define FJTUNE_CHAIN_LENGTHS(X) X(1) X(2) X(3) X(4) X(5) X(6)
static_assert(kMaxJoints == 6, "FJTUNE_CHAIN_LENGTHS lists 1 .. kMaxJoints");

// The one chain-length dispatch: f(std::integral_constant<int, NJ>{}) for NJ = joints, a chain
// length in [1, Max] (checked by the caller; validate(Scenario) does). Every instantiation over
// the chain length goes through here, so that a new range is one template argument.
template <int Max = kMaxJoints, int NJ = 1, class F>
decltype(auto) with_chain_length(int joints, F&& f) {
  static_assert(NJ >= 1 && NJ <= Max);
  if constexpr (NJ < Max) {
    if (joints != NJ) return with_chain_length<Max, NJ + 1>(joints, std::forward<F>(f));
  }
  return std::forward<F>(f)(std::integral_constant<int, NJ>{});
}

// The five signals of a joint, in the state's order; joint j's signal s is at s * n + j.
enum StateIndex : int { kQ = 0, kW = 1, kTheta = 2, kOmega = 3, kI = 4 };
inline constexpr int kSignalsPerJoint = 5;
inline constexpr std::array<const char*, kSignalsPerJoint> kSignalNames{"q", "w", "theta", "Omega", "I"};

// The model's derivative is FJTUNE_ALWAYS_INLINE (params.hpp): it is the innermost call of the
// simulation (four times per RK4 step).

// The parameters of a whole chain as seen by the model: p[j] is joint j's set. Any type with
// operator[] returning a PlantParams<T> serves (std::array, or a view of one joint).
template <typename T>
struct OneJoint {
  const PlantParams<T>& p;
  const PlantParams<T>& operator[](int) const { return p; }
};

template <int NJ>
struct ArmPlant {
  static_assert(NJ >= 1 && NJ <= kMaxJoints);
  static constexpr int kJoints = NJ;
  static constexpr int kStates = kSignalsPerJoint * NJ;
  static constexpr int kInputs = NJ;
  template <typename T>
  using State = Eigen::Matrix<T, kStates, 1>;
  template <typename T>
  using Input = Eigen::Matrix<T, NJ, 1>;
  template <typename T>
  using Vec = Eigen::Matrix<T, NJ, 1>;
  template <typename T>
  using Mat = Eigen::Matrix<T, NJ, NJ>;
  template <typename T>
  using Params = std::array<PlantParams<T>, NJ>;

  static constexpr int index(int signal, int joint) { return signal * NJ + joint; }
  // "theta" for one joint, "theta_2" for joint 2 of an arm (docs/model.md section 8's log columns).
  static std::string state_name(int i) {
    const std::string base = kSignalNames[static_cast<std::size_t>(i / NJ)];
    return NJ == 1 ? base : base + "_" + std::to_string(i % NJ + 1);
  }

  // First mass moment s_i g carried by each link (N m), and the absolute angles' sines.
  template <typename T, class P>
  static Vec<T> gravity(const P& p, const Vec<T>& q) {
    Vec<T> G;
    T phi = q[0], beyond(0);
    std::array<T, NJ> phis;
    for (int i = 0; i < NJ; ++i) {
      if (i > 0) phi = phi + q[i];
      phis[static_cast<std::size_t>(i)] = phi;
    }
    // Backwards: G_j = Σ_{i>=j} g s_i sin(phi_i), the outer links' masses carried at a_i.
    for (int i = NJ - 1; i >= 0; --i) {
      const PlantParams<T>& pi = p[i];
      const T s = sine(phis[static_cast<std::size_t>(i)]);
      T Gi = pi.m1 * T(kGravity) * pi.l1 * s;
      if (i < NJ - 1) Gi = Gi + beyond * T(kGravity) * pi.a * s;
      if (i < NJ - 1) G[i] = Gi + G[i + 1];
      else G[i] = Gi;
      beyond = beyond + pi.m1;
    }
    return G;
  }

  // The mass matrix A(q) of the links (kg m²).
  template <typename T, class P>
  static Mat<T> mass_matrix(const P& p, const Vec<T>& q) {
    const Mat<T> M = absolute_mass_matrix(p, q, [](const T& d) { return cosine(d); });
    return chain_transform(M);
  }

  // Coriolis and centrifugal torques c(q, w) (N m).
  template <typename T, class P>
  static Vec<T> coriolis(const P& p, const Vec<T>& q, const Vec<T>& w) {
    Vec<T> c = Vec<T>::Zero();
    if constexpr (NJ > 1) {
      const Mat<T> H = absolute_mass_matrix(p, q, [](const T& d) { return sine(d); });  // h_il sin(phi_i - phi_l)
      Vec<T> rate;  // phi'
      rate[0] = w[0];
      for (int i = 1; i < NJ; ++i) rate[i] = rate[i - 1] + w[i];
      Vec<T> c_abs = Vec<T>::Zero();
      for (int i = 0; i < NJ; ++i)
        for (int l = 0; l < NJ; ++l)
          if (l != i) c_abs[i] = c_abs[i] + H(i, l) * rate[l] * rate[l];
      for (int j = NJ - 1; j >= 0; --j) {
        if (j < NJ - 1) c[j] = c_abs[j] + c[j + 1];
        else c[j] = c_abs[j];
      }
    }
    return c;
  }

  template <typename T, class P>
  FJTUNE_ALWAYS_INLINE static State<T> derivative(const State<T>& x, const Input<T>& u, const P& p) {
    return derivative_with<false, T, P>(x, u, p, nullptr);
  }
  // The same with a torque on every link (N m, in the +q direction; disturbance.hpp):
  // A w' + c + G + b∘w = tau_s + link_torque.
  template <typename T, class P>
  FJTUNE_ALWAYS_INLINE static State<T> derivative(const State<T>& x, const Input<T>& u, const P& p,
                                                  const Vec<T>& link_torque) {
    return derivative_with<true, T, P>(x, u, p, &link_torque);
  }

  template <bool kLinkTorque, typename T, class P>
  FJTUNE_ALWAYS_INLINE static State<T> derivative_with(const State<T>& x, const Input<T>& u, const P& p,
                                                       const Vec<T>* link_torque) {
    State<T> dx;
    Vec<T> q, rhs;
    for (int j = 0; j < NJ; ++j) q[j] = x[index(kQ, j)];
    Vec<T> G, c;
    Mat<T> A;
    if constexpr (NJ == 1) {
      G = gravity<T>(p, q);
    } else {
      Vec<T> w;
      for (int j = 0; j < NJ; ++j) w[j] = x[index(kW, j)];
      links(p, q, w, A, c, G);
    }
    for (int j = 0; j < NJ; ++j) {
      const PlantParams<T>& pj = p[j];
      const T& qj = x[index(kQ, j)];
      const T& wj = x[index(kW, j)];
      const T& th = x[index(kTheta, j)];
      const T& Om = x[index(kOmega, j)];
      const T& I = x[index(kI, j)];
      const T tau_s = pj.K * (th / pj.N - qj) + pj.Ds * (Om / pj.N - wj);
      rhs[j] = tau_s - G[j] - pj.b1 * wj;
      if constexpr (kLinkTorque) rhs[j] = rhs[j] + (*link_torque)[j];
      dx[index(kQ, j)] = wj;
      dx[index(kTheta, j)] = Om;
      dx[index(kOmega, j)] = (pj.Kt * I - motor_friction(pj, Om) - tau_s / (pj.eta * pj.N)) / pj.Jm;
      dx[index(kI, j)] = (u[j] - pj.R * I - pj.KE * Om) / pj.L;
    }
    if constexpr (NJ == 1) {
      dx[index(kW, 0)] = rhs[0] / p[0].J1;  // A = J1
    } else if constexpr (NJ == 2) {  // A w' = rhs - c by Cramer's rule (A is symmetric positive definite)
      const T r0 = rhs[0] - c[0], r1 = rhs[1] - c[1];
      const T det = A(0, 0) * A(1, 1) - A(0, 1) * A(0, 1);
      dx[index(kW, 0)] = (A(1, 1) * r0 - A(0, 1) * r1) / det;
      dx[index(kW, 1)] = (A(0, 0) * r1 - A(0, 1) * r0) / det;
    } else {
      const Vec<T> acc = cholesky_solve(A, Vec<T>(rhs - c));
      for (int j = 0; j < NJ; ++j) dx[index(kW, j)] = acc[j];
    }
    return dx;
  }

  // A x = b for a symmetric positive-definite A (the links' mass matrix): A = L Lᵀ row by row
  // (Cholesky-Banachiewicz, from A's lower triangle), then L y = b and Lᵀ x = y, every sum in
  // index order, so that the batched loop's lanes can do the same sums (batch_kernel.cpp).
  template <typename T>
  static Vec<T> cholesky_solve(const Mat<T>& A, const Vec<T>& b) {
    using std::sqrt;
    Mat<T> L = Mat<T>::Zero();
    for (int i = 0; i < NJ; ++i) {
      for (int k = 0; k < i; ++k) {
        T sum = A(i, k);
        for (int m = 0; m < k; ++m) sum = sum - L(i, m) * L(k, m);
        L(i, k) = sum / L(k, k);
      }
      T diagonal = A(i, i);
      for (int m = 0; m < i; ++m) diagonal = diagonal - L(i, m) * L(i, m);
      L(i, i) = sqrt(diagonal);
    }
    Vec<T> y, x;
    for (int i = 0; i < NJ; ++i) {
      T sum = b[i];
      for (int m = 0; m < i; ++m) sum = sum - L(i, m) * y[m];
      y[i] = sum / L(i, i);
    }
    for (int i = NJ - 1; i >= 0; --i) {
      T sum = y[i];
      for (int m = i + 1; m < NJ; ++m) sum = sum - L(m, i) * x[m];
      x[i] = sum / L(i, i);
    }
    return x;
  }

  // A(q), c(q, w) and G(q) together, as `mass_matrix`, `coriolis` and `gravity` give them, from
  // one sine and cosine per joint angle (the inner loop of the arm's simulation): the absolute
  // angles' by angle addition, the pairs' differences by the difference formulas. For n = 2,
  // two sines and two cosines instead of six transcendental calls.
  template <typename T, class P>
  static void links(const P& p, const Vec<T>& q, const Vec<T>& w, Mat<T>& A, Vec<T>& c, Vec<T>& G) {
    Vec<T> s, rate, sin_phi, cos_phi;
    T mass(0);
    Mat<T> M;
    for (int i = NJ - 1; i >= 0; --i) {
      M(i, i) = p[i].J1 + p[i].a * p[i].a * mass;
      s[i] = p[i].m1 * p[i].l1 + p[i].a * mass;
      mass = mass + p[i].m1;
    }
    sin_phi[0] = sine(q[0]), cos_phi[0] = cosine(q[0]);
    rate[0] = w[0];
    for (int i = 1; i < NJ; ++i) {
      const T sq = sine(q[i]), cq = cosine(q[i]);
      sin_phi[i] = sin_phi[i - 1] * cq + cos_phi[i - 1] * sq;
      cos_phi[i] = cos_phi[i - 1] * cq - sin_phi[i - 1] * sq;
      rate[i] = rate[i - 1] + w[i];
    }
    Vec<T> c_abs = Vec<T>::Zero();
    for (int i = 0; i < NJ; ++i)
      for (int l = i + 1; l < NJ; ++l) {
        const T h = p[i].a * s[l];
        M(i, l) = M(l, i) = h * (cos_phi[i] * cos_phi[l] + sin_phi[i] * sin_phi[l]);  // h cos(phi_i - phi_l)
        const T hs = h * (sin_phi[i] * cos_phi[l] - cos_phi[i] * sin_phi[l]);           // H(i, l) = hs, H(l, i) = -hs
        c_abs[i] = c_abs[i] + hs * rate[l] * rate[l];
        c_abs[l] = c_abs[l] - hs * rate[i] * rate[i];
      }
    A = chain_transform(M);
    for (int j = NJ - 1; j >= 0; --j) {
      const T Gj = T(kGravity) * s[j] * sin_phi[j];
      G[j] = j < NJ - 1 ? T(Gj + G[j + 1]) : Gj;
      c[j] = j < NJ - 1 ? T(c_abs[j] + c[j + 1]) : c_abs[j];
    }
  }

  // d(derivative)/dx at x, by differentiating `derivative` itself (forward-mode AD): for CVODE's
  // Newton iteration and for linearisations. Independent of the input, which enters linearly.
  static Eigen::Matrix<double, kStates, kStates> jacobian(const State<double>& x, const Params<double>& p) {
    using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, kStates, 1>>;
    State<AD> xa;
    for (int i = 0; i < kStates; ++i) xa[i] = AD(x[i], kStates, i);
    Params<AD> pa;
    for (int j = 0; j < NJ; ++j)
      for (std::size_t k = 0; k < kParamCount; ++k)
        param(pa[static_cast<std::size_t>(j)], k) = AD(param(p[static_cast<std::size_t>(j)], k), Eigen::Matrix<double, kStates, 1>::Zero());
    Input<AD> ua;
    for (int j = 0; j < NJ; ++j) ua[j] = AD(0.0, Eigen::Matrix<double, kStates, 1>::Zero());
    const State<AD> d = derivative<AD>(xa, ua, pa);
    Eigen::Matrix<double, kStates, kStates> A;
    for (int i = 0; i < kStates; ++i) A.row(i) = d[i].derivatives().transpose();
    return A;
  }

  // Static equilibrium at link angles q (docs/model.md sections 1 and 8): at rest, each spring
  // holding its gravity torque, each current holding its spring.
  template <typename T, class P>
  static State<T> equilibrium(const P& p, const Vec<T>& q) {
    const Vec<T> G = gravity<T>(p, q);
    State<T> x = State<T>::Zero();
    for (int j = 0; j < NJ; ++j) {
      const PlantParams<T>& pj = p[j];
      x[index(kQ, j)] = q[j];
      x[index(kTheta, j)] = pj.N * (q[j] + G[j] / pj.K);
      x[index(kI, j)] = G[j] / (pj.eta * pj.N * pj.Kt);
    }
    return x;
  }

  // Total stored energy, J: kinetic (links, rotors), magnetic, spring and gravity (zero hanging
  // at rest). Conserved by `derivative` when R = f = b1 = Ds = 0, eta = 1, V = 0 and Kt = KE.
  template <typename T, class P>
  static T energy(const State<T>& x, const P& p) {
    Vec<T> q, w;
    for (int j = 0; j < NJ; ++j) q[j] = x[index(kQ, j)], w[j] = x[index(kW, j)];
    T E = T(0.5) * w.dot(mass_matrix<T>(p, q) * w);
    T phi(0), beyond(0);
    for (int i = 0; i < NJ; ++i) phi = phi + q[i];
    for (int i = NJ - 1; i >= 0; --i) {  // potential: g s_i (1 - cos phi_i)
      const PlantParams<T>& pi = p[i];
      T s = pi.m1 * pi.l1;
      if (i < NJ - 1) s = s + pi.a * beyond;
      E = E + s * T(kGravity) * (T(1) - cosine(phi));
      phi = phi - q[i];
      beyond = beyond + pi.m1;
    }
    for (int j = 0; j < NJ; ++j) {
      const PlantParams<T>& pj = p[j];
      const T stretch = x[index(kTheta, j)] / pj.N - x[index(kQ, j)];
      const T Om = x[index(kOmega, j)], I = x[index(kI, j)];
      E = E + T(0.5) * pj.Jm * Om * Om + T(0.5) * pj.L * I * I + T(0.5) * pj.K * stretch * stretch;
    }
    return E;
  }

 private:
  // M_ii = J_i + a_i² Σ_{k>i} m_k and, for i != l, a_min s_max trig(phi_i - phi_l).
  template <typename T, class P, class Trig>
  static Mat<T> absolute_mass_matrix(const P& p, const Vec<T>& q, Trig trig) {
    Vec<T> phi, s, beyond;
    T mass(0);
    for (int i = NJ - 1; i >= 0; --i) {
      beyond[i] = mass;
      s[i] = p[i].m1 * p[i].l1 + p[i].a * mass;
      mass = mass + p[i].m1;
    }
    phi[0] = q[0];
    for (int i = 1; i < NJ; ++i) phi[i] = phi[i - 1] + q[i];
    Mat<T> M;
    for (int i = 0; i < NJ; ++i)
      for (int l = 0; l < NJ; ++l) {
        if (i == l) {
          M(i, i) = p[i].J1 + p[i].a * p[i].a * beyond[i];
        } else {
          const int lo = std::min(i, l), hi = std::max(i, l);
          M(i, l) = p[lo].a * s[hi] * trig(phi[i] - phi[l]);
        }
      }
    return M;
  }
  // Sᵀ M S for phi = S q: A_jk = Σ_{i>=j, l>=k} M_il.
  template <typename T>
  static Mat<T> chain_transform(const Mat<T>& M) {
    Mat<T> A;
    for (int j = 0; j < NJ; ++j)
      for (int k = 0; k < NJ; ++k) {
        T sum(0);
        for (int i = j; i < NJ; ++i)
          for (int l = k; l < NJ; ++l) sum = sum + M(i, l);
        A(j, k) = sum;
      }
    return A;
  }
};

// The single joint of docs/model.md section 1: the arm with n = 1.
using JointPlant = ArmPlant<1>;

template <typename T>
using StateT = JointPlant::State<T>;
template <typename T>
using InputT = JointPlant::Input<T>;
using State = StateT<double>;
using Input = InputT<double>;

template <typename T>
FJTUNE_ALWAYS_INLINE StateT<T> plant_derivative(const StateT<T>& x, const InputT<T>& u, const PlantParams<T>& p) {
  return JointPlant::derivative<T>(x, u, OneJoint<T>{p});
}

inline Eigen::Matrix<double, 5, 5> plant_jacobian(const State& x, const PlantParams<double>& p) {
  return JointPlant::jacobian(x, {p});
}

template <typename T>
StateT<T> equilibrium_state(const PlantParams<T>& p, const T& q) {
  return JointPlant::equilibrium<T>(OneJoint<T>{p}, JointPlant::Vec<T>::Constant(q));
}

// The voltage that holds the equilibrium at q: V = R I.
template <typename T>
T equilibrium_voltage(const PlantParams<T>& p, const T& q) {
  return p.R * equilibrium_state(p, q)[kI];
}

template <typename T>
T stored_energy(const StateT<T>& x, const PlantParams<T>& p) {
  return JointPlant::energy<T>(x, OneJoint<T>{p});
}

}  // namespace fjtune

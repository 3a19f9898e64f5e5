#pragma once
// Physical parameters of the flexible joint and its BLDC drive (MODEL.md section 1, Table I).
// One struct, templated on the scalar so the same set runs in double (simulation) and in
// ceres::Jet (identification). The true plant and the controllers' nominal model are two
// instances of it (MODEL.md section 3).
#include <array>
#include <cmath>
#include <string_view>

namespace fjtune {

inline constexpr double kGravity = 9.81;  // m/s², MODEL.md section 1

template <typename T>
struct PlantParams {
  T R{0.625};       // winding resistance, Ω
  T L{1.595e-3};    // winding inductance, H
  T Jm{1e-5};       // motor (rotor) inertia, kg·m²
  T m1{0.8619};     // link (payload) mass, kg
  T l1{0.3};        // distance of the link's centre of mass from the joint, m
  T J1{0.0065};     // link inertia about the joint, kg·m²
  T N{74.0};        // gear ratio, motor turns per link turn (known exactly, shared)
  T eta{0.72};      // gearbox efficiency, 1 (0 < eta <= 1)
  T f{1.164e-3};    // motor viscous friction, N·m·s/rad
  T Kt{0.0382};     // torque constant, N·m/A
  T KE{0.0382};     // back-EMF constant, V·s/rad
  T K{50.0};        // joint stiffness, N·m/rad (link side)
  T Ds{0.0};        // joint damping, N·m·s/rad (link side)
  T b1{0.0};        // link viscous friction, N·m·s/rad

  template <typename U>
  PlantParams<U> cast() const {
    PlantParams<U> p;
    p.R = U(R); p.L = U(L); p.Jm = U(Jm); p.m1 = U(m1); p.l1 = U(l1); p.J1 = U(J1);
    p.N = U(N); p.eta = U(eta); p.f = U(f); p.Kt = U(Kt); p.KE = U(KE); p.K = U(K);
    p.Ds = U(Ds); p.b1 = U(b1);
    return p;
  }
};

// Name, unit and meaning of each parameter, in the struct's order: drives the config schema,
// the docs and every per-parameter loop (sweeps, identification) so the list exists once.
struct ParamInfo {
  std::string_view name;
  std::string_view unit;
  std::string_view meaning;
  double PlantParams<double>::*member;
};

inline constexpr std::array<ParamInfo, 14> kParamInfo{{
    {"R", "ohm", "winding resistance", &PlantParams<double>::R},
    {"L", "H", "winding inductance", &PlantParams<double>::L},
    {"Jm", "kg m^2", "motor inertia", &PlantParams<double>::Jm},
    {"m1", "kg", "link mass", &PlantParams<double>::m1},
    {"l1", "m", "link centre-of-mass distance", &PlantParams<double>::l1},
    {"J1", "kg m^2", "link inertia about the joint", &PlantParams<double>::J1},
    {"N", "1", "gear ratio, known exactly (shared by plant and nominal)", &PlantParams<double>::N},
    {"eta", "1", "gearbox efficiency, in (0, 1]", &PlantParams<double>::eta},
    {"f", "N m s/rad", "motor viscous friction", &PlantParams<double>::f},
    {"Kt", "N m/A", "torque constant", &PlantParams<double>::Kt},
    {"KE", "V s/rad", "back-EMF constant", &PlantParams<double>::KE},
    {"K", "N m/rad", "joint stiffness", &PlantParams<double>::K},
    {"Ds", "N m s/rad", "joint damping", &PlantParams<double>::Ds},
    {"b1", "N m s/rad", "link viscous friction", &PlantParams<double>::b1},
}};

// Index of a parameter in kParamInfo by name; kParamInfo.size() when there is none.
constexpr std::size_t param_index(std::string_view name) {
  for (std::size_t i = 0; i < kParamInfo.size(); ++i)
    if (kParamInfo[i].name == name) return i;
  return kParamInfo.size();
}

// Gravity torque on the link at angle q, N·m (q = 0 hangs straight down).
template <typename T>
T gravity_torque(const PlantParams<T>& p, const T& q) {
  using std::sin;
  return p.m1 * T(kGravity) * p.l1 * sin(q);
}

}  // namespace fjtune

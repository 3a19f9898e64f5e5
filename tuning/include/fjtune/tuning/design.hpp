#pragma once
// Sliding-mode design from the uncertainty set (`fjtune tune --design bound`, docs/model.md
// "Sizing Ks from the uncertainty set"): the switching gain Ks must exceed the matched
// uncertainty that u_eq leaves uncancelled when the plant is a member of [uncertainty].
//
// With the current loop taken as ideal (the motor torque is kappa T*, kappa = Kt/Kt_nom), the
// motor equation of docs/model.md section 1 and the SMC of section 4 give, for S = K1 e_th + e_Om and
// a = dOmega_ref + K1 e_Om,
//   Jm dS/dt = Delta - kappa u_s,
//   Delta    = (Jm - kappa Jm_nom) a + (f - kappa f_nom) Omega + tau_s/(eta N) - kappa tauL,
// so that S dS/dt < 0 outside the boundary layer (u_s = Ks sign S) whenever Ks > |Delta|/kappa.
// delta = Delta/kappa, in the units of T* (N·m), is the sum of three terms:
//   inertia  (Jm/kappa - Jm_nom) a
//   friction (f/kappa - f_nom) Omega (+ the Coulomb and Stribeck terms' error, docs/model.md section 9)
//   load     tau_s/(eta N kappa) - tauL   (what the rigid-joint estimate misses: link inertia,
//            spring deflection and oscillation, gravity, eta and m1 errors; all of tau_s without
//            the load estimate)
// The ISMC's extra terms (K0 z in S, Jm_nom K0 e_th in u_eq) cancel in dS/dt: the same delta.
//
// delta is evaluated along the ideal sliding motion: the motor follows its reference exactly
// (theta = theta_ref, Omega = Omega_ref, e = 0, so a = dOmega_ref) and the link, on each
// scenario's true parameters, is driven by that motion through the spring (RK4 at Ts from the
// static equilibrium with the motor at theta_ref(0)). That motion is the one S = 0 prescribes and
// does not depend on K1, Ks or phi, which the design is for; the closed loop stays within the
// boundary layer of it.
//
// One joint only (plant.joints = 1); the SMC and the ISMC (the super-twisting law is sized from
// the derivative of delta, not from delta; the PI has no switching gain): InputError otherwise.
#include <string>
#include <vector>

#include "fjtune/config.hpp"
#include "fjtune/uncertainty.hpp"

namespace fjtune::tuning {

// delta at one sample, N·m (in the units of the torque command T*).
struct MatchedTerms {
  double t = 0.0;         // s
  double inertia = 0.0;   // (Jm/kappa - Jm_nom) dOmega_ref
  double friction = 0.0;  // (f/kappa - f_nom) Omega_ref
  double load = 0.0;      // tau_s/(eta N kappa) - tauL
  double total() const { return inertia + friction + load; }
};

// delta at every sample k = 0 … n of `scenario` (its nominal model, trajectory, Ts, t_end, and
// the load estimate and deflection flags of `controller`'s gains) when the true plant is `truth`.
std::vector<MatchedTerms> matched_uncertainty_along_reference(const Scenario& scenario, ControllerKind controller,
                                                              const PlantParams<double>& truth);

struct UncertaintyBound {
  ControllerKind controller;
  double bound = 0.0;       // max over time and scenarios of |delta|, N·m
  double at_time = 0.0;     // s, where it is reached
  long scenario = 0;        // which scenario of the set (0-based, in scenario_deltas' order)
  Deltas deltas{};          // that scenario's relative errors
  MatchedTerms terms;       // delta's terms there (their sum is ±bound)
  long scenarios = 0;       // size of the set
  std::string set;          // "corners" or "samples"
  double margin = 1.2;      // tuning.bound_margin
  double Ks = 0.0;          // margin × bound, N·m
  // The largest |T*| = |u_eq + delta| the ideal motion needs on any scenario: when it (plus Ks,
  // outside the layer) passes Kt_nom Imax, the torque limit, not Ks, decides whether the sliding
  // condition can hold there.
  double peak_torque = 0.0;  // N·m
  double torque_limit = 0.0; // Kt_nom Imax, N·m
};

// The bound of `controller` over config.uncertainty's set (the set `tune --robust` uses) and the
// Ks it implies (config.tuning.bound_margin × bound).
UncertaintyBound matched_uncertainty_bound(const Config& config, ControllerKind controller);

// config with controller.<c>.Ks = b.Ks, held fixed in the search (tuning.bounds.Ks = b.Ks): what
// `tune --design bound` searches, the other gains by the usual search.
Config with_designed_switching_gain(Config config, const UncertaintyBound& b);

// "matched uncertainty bound 0.1579 N·m at t = 0.5250 s on scenario 185 of 257
// (uncertainty.set = corners): R -0.2, …", its terms and "Ks = 1.2 × 0.1579 = 0.1895 N·m", and a note when the torque limit is in the way.
std::string bound_line(const UncertaintyBound& b);

}  // namespace fjtune::tuning

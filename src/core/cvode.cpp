// CVODE reference integrator: see include/fjtune/cvode.hpp and docs/model.md section 5.
#include "fjtune/cvode.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <stdexcept>

namespace fjtune {

template <int NJ>
struct ArmCvodeStepper<NJ>::Impl {
  static constexpr int n = Plant::kStates;
  ParamsV params;
  InputV V = InputV::Zero();
  LinkDisturbance disturbance;
  double interval_start = 0.0;  // start of the part being integrated (the step is on or off over it)
  SUNContext ctx = nullptr;
  N_Vector y = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver LS = nullptr;
  void* mem = nullptr;
  std::string error;

  static int rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
    const auto* self = static_cast<const Impl*>(user);
    const double* in = N_VGetArrayPointer(y);
    StateV x;
    for (int i = 0; i < n; ++i) x[i] = in[i];
    StateV dx;
    if (self->disturbance.active()) {
      typename Plant::template Vec<double> d = Plant::template Vec<double>::Zero();
      d[self->disturbance.joint - 1] = self->disturbance.torque(t, self->interval_start);
      dx = Plant::template derivative<double>(x, self->V, self->params, d);
    } else {
      dx = Plant::template derivative<double>(x, self->V, self->params);
    }
    double* out = N_VGetArrayPointer(ydot);
    for (int i = 0; i < n; ++i) out[i] = dx[i];
    return 0;
  }

  static int jacobian(sunrealtype, N_Vector y, N_Vector, SUNMatrix J, void* user, N_Vector,
                      N_Vector, N_Vector) {
    const auto* self = static_cast<const Impl*>(user);
    const double* in = N_VGetArrayPointer(y);
    StateV x;
    for (int i = 0; i < n; ++i) x[i] = in[i];
    const auto A = Plant::jacobian(x, self->params);
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c) SM_ELEMENT_D(J, r, c) = A(r, c);
    return 0;
  }

  ~Impl() {
    if (mem) CVodeFree(&mem);
    if (LS) SUNLinSolFree(LS);
    if (A) SUNMatDestroy(A);
    if (y) N_VDestroy(y);
    if (ctx) SUNContext_Free(&ctx);
  }
};

template <int NJ>
ArmCvodeStepper<NJ>::ArmCvodeStepper(const ParamsV& p, double rtol, double atol, const LinkDisturbance& disturbance)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.params = p;
  s.disturbance = disturbance;
  auto check = [](bool ok, const char* what) {
    if (!ok) throw std::runtime_error(std::string("CVODE set-up failed: ") + what);
  };
  check(SUNContext_Create(nullptr, &s.ctx) == 0, "SUNContext_Create");
  s.y = N_VNew_Serial(Impl::n, s.ctx);
  check(s.y != nullptr, "N_VNew_Serial");
  N_VConst(0.0, s.y);
  s.mem = CVodeCreate(CV_BDF, s.ctx);
  check(s.mem != nullptr, "CVodeCreate");
  check(CVodeInit(s.mem, &Impl::rhs, 0.0, s.y) == CV_SUCCESS, "CVodeInit");
  check(CVodeSetUserData(s.mem, &s) == CV_SUCCESS, "CVodeSetUserData");
  check(CVodeSStolerances(s.mem, rtol, atol) == CV_SUCCESS, "CVodeSStolerances");
  s.A = SUNDenseMatrix(Impl::n, Impl::n, s.ctx);
  s.LS = SUNLinSol_Dense(s.y, s.A, s.ctx);
  check(s.A && s.LS, "dense linear solver");
  check(CVodeSetLinearSolver(s.mem, s.LS, s.A) == CV_SUCCESS, "CVodeSetLinearSolver");
  check(CVodeSetJacFn(s.mem, &Impl::jacobian) == CV_SUCCESS, "CVodeSetJacFn");
  check(CVodeSetMaxNumSteps(s.mem, 100000) == CV_SUCCESS, "CVodeSetMaxNumSteps");
}

template <int NJ>
ArmCvodeStepper<NJ>::~ArmCvodeStepper() = default;

template <int NJ>
bool ArmCvodeStepper<NJ>::step(StateV& x, const InputV& V, double t, double Ts) {
  Impl& s = *impl_;
  s.V = V;
  double* y = N_VGetArrayPointer(s.y);
  for (int i = 0; i < Impl::n; ++i) y[i] = x[i];
  const double t_next = t + Ts;
  // From t0 to t1 with the step on or off throughout.
  auto part = [&](double t0, double t1) {
    s.interval_start = t0;
    // A step a rounding error away from the sample (k Ts against step_time): CVODE refuses so
    // short an interval (CV_TOO_CLOSE), and the state cannot move over it anyway.
    if (t1 - t0 < 1e-9 * Ts) return true;
    if (CVodeReInit(s.mem, t0, s.y) != CV_SUCCESS || CVodeSetStopTime(s.mem, t1) != CV_SUCCESS) {
      s.error = "CVODE could not be re-initialised at t = " + std::to_string(t0);
      return false;
    }
    sunrealtype t_reached = t0;
    const int flag = CVode(s.mem, t1, s.y, &t_reached, CV_NORMAL);
    if (flag < 0) {
      s.error = std::string("CVODE failed at t = ") + std::to_string(t_reached) + ": " +
                CVodeGetReturnFlagName(flag);
      return false;
    }
    return true;
  };
  if (s.disturbance.splits(t, t_next)) {
    if (!part(t, s.disturbance.step_time) || !part(s.disturbance.step_time, t_next)) return false;
  } else if (!part(t, t_next)) {
    return false;
  }
  for (int i = 0; i < Impl::n; ++i) x[i] = y[i];
  return true;
}

template <int NJ>
const std::string& ArmCvodeStepper<NJ>::error() const { return impl_->error; }

template class ArmCvodeStepper<1>;
template class ArmCvodeStepper<2>;
template class ArmCvodeStepper<3>;
template class ArmCvodeStepper<4>;
template class ArmCvodeStepper<5>;
template class ArmCvodeStepper<6>;

}  // namespace fjtune

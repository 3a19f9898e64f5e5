// CVODE reference integrator: see include/fjtune/cvode.hpp and MODEL.md section 5.
#include "fjtune/cvode.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <stdexcept>

namespace fjtune {

struct CvodeStepper::Impl {
  PlantParams<double> params;
  double V = 0.0;
  SUNContext ctx = nullptr;
  N_Vector y = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver LS = nullptr;
  void* mem = nullptr;
  std::string error;

  static int rhs(sunrealtype, N_Vector y, N_Vector ydot, void* user) {
    const auto* self = static_cast<const Impl*>(user);
    const double* in = N_VGetArrayPointer(y);
    State x;
    for (int i = 0; i < 5; ++i) x[i] = in[i];
    const State dx = plant_derivative<double>(x, Input{self->V}, self->params);
    double* out = N_VGetArrayPointer(ydot);
    for (int i = 0; i < 5; ++i) out[i] = dx[i];
    return 0;
  }

  static int jacobian(sunrealtype, N_Vector y, N_Vector, SUNMatrix J, void* user, N_Vector,
                      N_Vector, N_Vector) {
    const auto* self = static_cast<const Impl*>(user);
    const double* in = N_VGetArrayPointer(y);
    State x;
    for (int i = 0; i < 5; ++i) x[i] = in[i];
    const Eigen::Matrix<double, 5, 5> A = plant_jacobian<double>(x, self->params);
    for (int r = 0; r < 5; ++r)
      for (int c = 0; c < 5; ++c) SM_ELEMENT_D(J, r, c) = A(r, c);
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

CvodeStepper::CvodeStepper(const PlantParams<double>& p, double rtol, double atol)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.params = p;
  auto check = [](bool ok, const char* what) {
    if (!ok) throw std::runtime_error(std::string("CVODE set-up failed: ") + what);
  };
  check(SUNContext_Create(nullptr, &s.ctx) == 0, "SUNContext_Create");
  s.y = N_VNew_Serial(5, s.ctx);
  check(s.y != nullptr, "N_VNew_Serial");
  N_VConst(0.0, s.y);
  s.mem = CVodeCreate(CV_BDF, s.ctx);
  check(s.mem != nullptr, "CVodeCreate");
  check(CVodeInit(s.mem, &Impl::rhs, 0.0, s.y) == CV_SUCCESS, "CVodeInit");
  check(CVodeSetUserData(s.mem, &s) == CV_SUCCESS, "CVodeSetUserData");
  check(CVodeSStolerances(s.mem, rtol, atol) == CV_SUCCESS, "CVodeSStolerances");
  s.A = SUNDenseMatrix(5, 5, s.ctx);
  s.LS = SUNLinSol_Dense(s.y, s.A, s.ctx);
  check(s.A && s.LS, "dense linear solver");
  check(CVodeSetLinearSolver(s.mem, s.LS, s.A) == CV_SUCCESS, "CVodeSetLinearSolver");
  check(CVodeSetJacFn(s.mem, &Impl::jacobian) == CV_SUCCESS, "CVodeSetJacFn");
  check(CVodeSetMaxNumSteps(s.mem, 100000) == CV_SUCCESS, "CVodeSetMaxNumSteps");
}

CvodeStepper::~CvodeStepper() = default;

bool CvodeStepper::step(State& x, double V, double t, double Ts) {
  Impl& s = *impl_;
  s.V = V;
  double* y = N_VGetArrayPointer(s.y);
  for (int i = 0; i < 5; ++i) y[i] = x[i];
  const double t_next = t + Ts;
  if (CVodeReInit(s.mem, t, s.y) != CV_SUCCESS || CVodeSetStopTime(s.mem, t_next) != CV_SUCCESS) {
    s.error = "CVODE could not be re-initialised at t = " + std::to_string(t);
    return false;
  }
  sunrealtype t_reached = t;
  const int flag = CVode(s.mem, t_next, s.y, &t_reached, CV_NORMAL);
  if (flag < 0) {
    s.error = std::string("CVODE failed at t = ") + std::to_string(t_reached) + ": " +
              CVodeGetReturnFlagName(flag);
    return false;
  }
  for (int i = 0; i < 5; ++i) x[i] = y[i];
  return true;
}

const std::string& CvodeStepper::error() const { return impl_->error; }

}  // namespace fjtune

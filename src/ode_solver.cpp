#include "ode_solver.hpp"

#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <cmath>
#include <string>

#include "aldmp/error.hpp"

namespace aldmp::detail {

struct OdeSolver::Handles {
  SUNContext context = nullptr;
  N_Vector y = nullptr;
  void* memory = nullptr;
  SUNNonlinearSolver nonlinear = nullptr;
};

struct RhsCall {
  static int call(realtype t, N_Vector y, N_Vector ydot, void* self) {
    auto* solver = static_cast<OdeSolver*>(self);
    double* rate = N_VGetArrayPointer(ydot);
    solver->rhs_(t, N_VGetArrayPointer(y), rate, solver->user_);
    for (int i = 0; i < solver->size_; ++i) {
      if (!std::isfinite(rate[i])) return -1;  // unrecoverable: the caller holds its last state
    }
    return 0;
  }
};

// Replaces SUNDIALS' default handler (an fprintf to stderr from the caller's thread, which is
// the control tick): count, print nothing.
struct ErrorCall {
  static void call(int, const char*, const char*, char*, void* self) {
    ++static_cast<OdeSolver*>(self)->errors_;
  }
};

OdeSolver::OdeSolver(int size, Rhs rhs, void* user, Integrator integrator, double fixed_step,
                     int erk_order, double relative_tolerance, double absolute_tolerance)
    : handles_(new Handles), rhs_(rhs), user_(user), integrator_(integrator), size_(size) {
  auto fail = [this](const std::string& what) {
    release();
    throw Error("SUNDIALS: " + what);
  };
  if (SUNContext_Create(nullptr, &handles_->context) != 0) fail("SUNContext_Create failed");
  handles_->y = N_VNew_Serial(size, handles_->context);
  if (handles_->y == nullptr) fail("N_VNew_Serial failed");
  data_ = N_VGetArrayPointer(handles_->y);
  for (int i = 0; i < size; ++i) data_[i] = 0.0;
  ARKRhsFn callback = &RhsCall::call;
  if (integrator == Integrator::kErk) {
    handles_->memory = ERKStepCreate(callback, 0.0, handles_->y, handles_->context);
    if (handles_->memory == nullptr) fail("ERKStepCreate failed");
    if (ERKStepSetUserData(handles_->memory, this) != 0 ||
        ERKStepSetOrder(handles_->memory, erk_order) != 0 ||
        ERKStepSetFixedStep(handles_->memory, fixed_step) != 0 ||
        ERKStepSetMaxNumSteps(handles_->memory, 16) != 0 ||
        ERKStepSetErrHandlerFn(handles_->memory, &ErrorCall::call, this) != 0) {
      fail("ERKStep options rejected (order " + std::to_string(erk_order) + ")");
    }
  } else {
    handles_->memory = CVodeCreate(CV_ADAMS, handles_->context);
    if (handles_->memory == nullptr) fail("CVodeCreate failed");
    handles_->nonlinear = SUNNonlinSol_FixedPoint(handles_->y, 0, handles_->context);
    if (handles_->nonlinear == nullptr) fail("SUNNonlinSol_FixedPoint failed");
    if (CVodeInit(handles_->memory, callback, 0.0, handles_->y) != 0 ||
        CVodeSetUserData(handles_->memory, this) != 0 ||
        CVodeSStolerances(handles_->memory, relative_tolerance, absolute_tolerance) != 0 ||
        CVodeSetNonlinearSolver(handles_->memory, handles_->nonlinear) != 0 ||
        CVodeSetMaxNumSteps(handles_->memory, 100000) != 0 ||
        CVodeSetErrHandlerFn(handles_->memory, &ErrorCall::call, this) != 0) {
      fail("CVODE options rejected");
    }
  }
}

OdeSolver::~OdeSolver() { release(); }

void OdeSolver::release() noexcept {
  if (handles_ == nullptr) return;
  if (handles_->memory != nullptr) {
    if (integrator_ == Integrator::kErk) {
      ERKStepFree(&handles_->memory);
    } else {
      CVodeFree(&handles_->memory);
    }
  }
  if (handles_->nonlinear != nullptr) SUNNonlinSolFree(handles_->nonlinear);
  if (handles_->y != nullptr) N_VDestroy(handles_->y);
  if (handles_->context != nullptr) SUNContext_Free(&handles_->context);
  delete handles_;
  handles_ = nullptr;
}

void OdeSolver::reset(double t) noexcept {
  if (integrator_ == Integrator::kErk) {
    ERKStepReset(handles_->memory, t, handles_->y);
  } else {
    CVodeReInit(handles_->memory, t, handles_->y);
  }
}

int OdeSolver::advance(double t_out) noexcept {
  realtype reached = 0.0;
  if (integrator_ == Integrator::kErk) {
    ERKStepSetStopTime(handles_->memory, t_out);
    const int flag = ERKStepEvolve(handles_->memory, t_out, handles_->y, &reached, ARK_NORMAL);
    return flag < 0 ? flag : 0;
  }
  CVodeSetStopTime(handles_->memory, t_out);
  const int flag = CVode(handles_->memory, t_out, handles_->y, &reached, CV_NORMAL);
  return flag < 0 ? flag : 0;
}

}  // namespace aldmp::detail

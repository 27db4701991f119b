#pragma once
// A small owner of a SUNDIALS integrator (ARKODE ERKStep with a fixed step, or CVODE Adams
// with a fixed-point solver) for y' = f(t, y). The state lives in the solver; after the
// constructor, reset() and advance() allocate nothing and print nothing: a SUNDIALS error
// handler that only counts is installed (SUNDIALS' default one fprintf's to stderr), and a
// right-hand side that returns a non-finite value is reported to SUNDIALS as a failure.
#include "aldmp/stepper.hpp"

namespace aldmp::detail {

class OdeSolver {
 public:
  using Rhs = void (*)(double t, const double* y, double* ydot, void* user) noexcept;

  // Throws aldmp::Error if SUNDIALS cannot be set up.
  OdeSolver(int size, Rhs rhs, void* user, Integrator integrator, double fixed_step, int erk_order,
            double relative_tolerance, double absolute_tolerance);
  ~OdeSolver();
  OdeSolver(const OdeSolver&) = delete;
  OdeSolver& operator=(const OdeSolver&) = delete;

  double* state() noexcept { return data_; }
  const double* state() const noexcept { return data_; }
  int size() const noexcept { return size_; }

  // Restarts the integration at (t, state()).
  void reset(double t) noexcept;
  // Integrates from the current time to exactly t_out; state() holds y(t_out). Returns 0 on
  // success, the SUNDIALS error code (< 0) otherwise.
  int advance(double t_out) noexcept;
  // Errors SUNDIALS reported (through the counting handler) since construction.
  long error_count() const noexcept { return errors_; }

 private:
  friend struct RhsCall;
  friend struct ErrorCall;
  void release() noexcept;
  struct Handles;
  Handles* handles_;
  Rhs rhs_;
  void* user_;
  Integrator integrator_;
  int size_;
  double* data_ = nullptr;
  long errors_ = 0;
};

}  // namespace aldmp::detail

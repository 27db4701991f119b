#pragma once
// An accepted STOP is at rest within the stop time reported at it plus one speed ramp (issue
// 21, docs/daemon.md "What aldmpd guarantees"). The Stepper's stop ramps the speed scale to 0,
// but what it blends in time (the offsets of a restart or a seek, a goal filter) runs on; a
// stop that would run past its budget is handed to the supervisor's brake instead
// (SupervisorFault::kStopOverrun). One watch in the executive core, for joint and pose mode
// and for a joint-mode approach move's stop; plain values, real-time safe.
namespace aldmp {

class StopWatch {
 public:
  // A STOP accepted while moving along the path, with `budget` seconds to be at rest.
  void start(double budget) noexcept {
    watching_ = true;
    elapsed_ = 0.0;
    budget_ = budget;
  }
  // An accepted START, or a stop that is no longer the Stepper's (a brake).
  void cancel() noexcept { watching_ = false; }
  bool watching() const noexcept { return watching_; }
  // What is left of the budget [s] (0 when not watching).
  double remaining() const noexcept {
    return watching_ && budget_ > elapsed_ ? budget_ - elapsed_ : 0.0;
  }
  // Before each period of dt: true once the supervisor's brake (at most `brake_time` from the
  // published state) has to begin for the stop to be at rest within its budget. Ends the watch
  // when at rest.
  bool overrun(double dt, double brake_time, bool at_rest) noexcept {
    if (!watching_) return false;
    if (at_rest) {
      watching_ = false;
      return false;
    }
    elapsed_ += dt;
    if (elapsed_ + brake_time + dt < budget_) return false;
    watching_ = false;
    return true;
  }

 private:
  bool watching_ = false;
  double elapsed_ = 0.0;  // [s] integrated since the STOP
  double budget_ = 0.0;   // [s]
};

}  // namespace aldmp

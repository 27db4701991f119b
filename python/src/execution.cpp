// Execution in time: the real-time Stepper (one control period per step()), rollouts, the
// reproduction assessment and the spatial path. Commands that the library does not accept
// raise aldmp.CommandRejected with its reason; step() costs the C++ tick plus one call.
#include <nanobind/eigen/dense.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include <string>

#include "aldmp/error.hpp"
#include "aldmp/path.hpp"
#include "aldmp/rollout.hpp"
#include "aldmp/stepper.hpp"
#include "bindings.hpp"

namespace aldmp::python {

namespace {

// A command the Stepper did not accept (kNonFinite, kOutOfRange, kNotApplicable).
class CommandRejected : public Error {
 public:
  using Error::Error;
};

class StepFailed : public Error {
 public:
  using Error::Error;
};

void accepted(CommandResult result, const char* command, const Stepper& stepper) {
  if (result == CommandResult::kAccepted) return;
  throw CommandRejected(std::string(command) + ": " + to_string(result) + " (the stepper is " +
                        to_string(stepper.state()) + ")");
}

std::string text_of(Integrator integrator) {
  return integrator == Integrator::kErk ? "erk" : "cvode";
}
Integrator integrator_from(const std::string& text) {
  if (text == "erk") return Integrator::kErk;
  if (text == "cvode") return Integrator::kCvode;
  throw Error("integrator: '" + text + "' is not erk or cvode");
}
std::string text_of(AccelerationSource source) {
  return source == AccelerationSource::kChainRule ? "chain-rule" : "fitted-profile";
}
AccelerationSource acceleration_from(const std::string& text) {
  if (text == "chain-rule") return AccelerationSource::kChainRule;
  if (text == "fitted-profile") return AccelerationSource::kFittedProfile;
  throw Error("acceleration: '" + text + "' is not chain-rule or fitted-profile");
}

// An optional per-DOF argument of a command: None -> nullptr (the library's "keep").
struct DofArgument {
  DofArgument(nb::handle value, const char* what, const Stepper& stepper)
      : vector(to_optional_vector(value, what, stepper.primitive().dofs())) {}
  const double* get() const { return vector.size() ? vector.data() : nullptr; }
  Eigen::VectorXd vector;
};

template <class Owner, auto Member>
auto vector_view() {
  return [](nb::pointer_and_handle<Owner> self) { return view(self.p->*Member, self.h); };
}

void check_step(StepResult result) {
  switch (result) {
    case StepResult::kOk: return;
    case StepResult::kSolverFailure:
      throw StepFailed("step: the integrator failed; the setpoint holds the last position");
    case StepResult::kNonFinite:
      throw StepFailed("step: the state became non-finite; the setpoint holds the last position");
    case StepResult::kBadSetpoint:
      throw StepFailed(
          "step: the setpoint was not made by this stepper's make_setpoint() (wrong sizes)");
  }
}

}  // namespace

// NOLINTNEXTLINE(readability-function-size): a nanobind definition list, one line per binding
void bind_execution(nb::module_& m) {
  const nb::handle error = m.attr("Error");
  // NOLINTNEXTLINE(bugprone-unused-raii,bugprone-throw-keyword-missing): registers the type
  nb::exception<CommandRejected>(m, "CommandRejected", error);
  // NOLINTNEXTLINE(bugprone-unused-raii,bugprone-throw-keyword-missing): registers the type
  nb::exception<StepFailed>(m, "StepFailed", error);

  // One line per StepperOptions field: these properties are the keywords of aldmp.Stepper()
  // and aldmp.rollout().
  nb::class_<StepperOptions>(m, "StepperOptions",
                             "Options of aldmp.Stepper(); every property is one of its keywords.")
      .def(nb::init<>())
      .def_rw("period", &StepperOptions::period, "control period [s]")
      .def_prop_rw(
          "integrator", [](const StepperOptions& o) { return text_of(o.integrator); },
          [](StepperOptions& o, const std::string& v) { o.integrator = integrator_from(v); },
          "'erk' (fixed step, default) or 'cvode' (Adams, adaptive)")
      .def_rw("erk_order", &StepperOptions::erk_order, "order of the ERK table, 2..8")
      .def_rw("cvode_relative_tolerance", &StepperOptions::cvode_relative_tolerance)
      .def_rw("cvode_absolute_tolerance", &StepperOptions::cvode_absolute_tolerance)
      .def_prop_rw(
          "acceleration", [](const StepperOptions& o) { return text_of(o.acceleration); },
          [](StepperOptions& o, const std::string& v) { o.acceleration = acceleration_from(v); },
          "sddot of Eq. (38): 'chain-rule' (default) or 'fitted-profile' (Eq. 27)")
      .def_rw("start_ramp_time", &StepperOptions::start_ramp_time, "speed-scale ramp from rest [s]")
      .def_rw("speed_ramp_time", &StepperOptions::speed_ramp_time,
              "shortest ramp of pause, resume, stop and speed changes [s]")
      .def_rw("goal_time_constant", &StepperOptions::goal_time_constant,
              "shortest goal-filter time constant [s]; 0: step")
      .def_rw("finish_tolerance", &StepperOptions::finish_tolerance,
              "finished when |y - g| and T |ydot| are below this fraction of L")
      .def_prop_rw(
          "velocity_bound", [](const StepperOptions& o) { return copy(o.velocity_bound, true); },
          [](StepperOptions& o, nb::handle v) {
            o.velocity_bound = to_optional_vector(v, "velocity_bound");
          },
          "per-DOF bounds that shape transitions; None: the primitive's peaks")
      .def_prop_rw(
          "acceleration_bound",
          [](const StepperOptions& o) { return copy(o.acceleration_bound, true); },
          [](StepperOptions& o, nb::handle v) {
            o.acceleration_bound = to_optional_vector(v, "acceleration_bound");
          },
          "per-DOF bounds that shape transitions; None: the primitive's peaks")
      .def_rw("blend_min_time", &StepperOptions::blend_min_time,
              "shortest blend of a seek or re-sync offset [s]")
      .def_rw("acceleration_blend_time", &StepperOptions::acceleration_blend_time,
              "blend of an acceleration mismatch [s]");

  nb::class_<Setpoint>(m, "Setpoint",
                       "One control period's output. position, velocity and acceleration are "
                       "read-only views that the next step() into this setpoint overwrites.")
      .def_ro("time", &Setpoint::time, "[s] since the stepper was made")
      .def_ro("tick", &Setpoint::tick)
      .def_prop_ro(
          "state", [](const Setpoint& s) { return to_string(s.state); },
          "'idle', 'running', 'paused', 'settling', 'finished' or 'stopping'")
      .def_ro("phase", &Setpoint::phase, "x")
      .def_ro("arc_length", &Setpoint::arc_length, "s")
      .def_ro("arc_speed", &Setpoint::arc_speed, "sdot as executed")
      .def_ro("speed_scale", &Setpoint::speed_scale, "k as executed")
      .def_ro("speed_scale_rate", &Setpoint::speed_scale_rate, "dk/dt [1/s]")
      .def_prop_ro("position", vector_view<Setpoint, &Setpoint::position>())
      .def_prop_ro("velocity", vector_view<Setpoint, &Setpoint::velocity>())
      .def_prop_ro("acceleration", vector_view<Setpoint, &Setpoint::acceleration>());

  nb::class_<Stepper>(m, "_Stepper")
      .def(nb::init<Primitive, StepperOptions>(), "primitive"_a, "options"_a)
      .def_prop_ro("primitive", &Stepper::primitive, nb::rv_policy::copy)
      .def_prop_ro("options", &Stepper::options, nb::rv_policy::copy)
      .def("make_setpoint", &Stepper::make_setpoint,
           "A setpoint sized for this primitive, to fill with step(out).")
      .def_prop_ro(
          "peak_velocity",
          [](nb::pointer_and_handle<Stepper> s) { return view(s.p->peak_velocity(), s.h); })
      .def_prop_ro(
          "peak_acceleration",
          [](nb::pointer_and_handle<Stepper> s) { return view(s.p->peak_acceleration(), s.h); })
      .def_prop_ro(
          "velocity_bound",
          [](nb::pointer_and_handle<Stepper> s) { return view(s.p->velocity_bound(), s.h); })
      .def_prop_ro(
          "acceleration_bound",
          [](nb::pointer_and_handle<Stepper> s) { return view(s.p->acceleration_bound(), s.h); })
      .def_prop_ro("solver_errors", &Stepper::solver_errors)
      .def_prop_ro("state", [](const Stepper& s) { return to_string(s.state()); })
      .def_prop_ro("time", &Stepper::time)
      .def(
          "start",
          [](Stepper& s, nb::handle position, nb::handle velocity, nb::handle goal,
             nb::handle acceleration) {
            const DofArgument p(position, "start: position", s), v(velocity, "start: velocity", s),
                g(goal, "start: goal", s), a(acceleration, "start: acceleration", s);
            accepted(s.start(p.get(), v.get(), g.get(), a.get()), "start", s);
          },
          "position"_a = nb::none(), "velocity"_a = nb::none(), "goal"_a = nb::none(),
          "acceleration"_a = nb::none(),
          "Begin at phase 1 from `position` (None: the current setpoint) with `velocity` (None: "
          "the current one) towards `goal` (None: the primitive's).")
      .def(
          "set_goal",
          [](Stepper& s, nb::handle goal) {
            const Eigen::VectorXd g = to_vector(goal, "set_goal: goal", s.primitive().dofs());
            accepted(s.set_goal(g.data()), "set_goal", s);
          },
          "goal"_a, "Move the goal of the motion in progress (filtered: continuous acceleration).")
      .def(
          "set_speed_scale",
          [](Stepper& s, double k) { accepted(s.set_speed_scale(k), "set_speed_scale", s); },
          "scale"_a, "Multiply sdot (ramped); persists across motions.")
      .def(
          "pause", [](Stepper& s) { accepted(s.pause(), "pause", s); },
          "Ramp the speed to 0, staying on the path.")
      .def(
          "resume", [](Stepper& s) { accepted(s.resume(), "resume", s); },
          "From pausing or paused: ramp back to the speed scale.")
      .def(
          "stop", [](Stepper& s) { accepted(s.stop(), "stop", s); },
          "Decelerate along the path, then idle.")
      .def(
          "seek_phase", [](Stepper& s, double x) { accepted(s.seek_phase(x), "seek_phase", s); },
          "phase"_a, "Jump the phase to x in (0, 1], blending the offset out.")
      .def(
          "seek_arc_length",
          [](Stepper& s, double arc) { accepted(s.seek_arc_length(arc), "seek_arc_length", s); },
          "arc_length"_a, "Jump to arc length s in [0, L], blending the offset out.")
      .def(
          "reset_state",
          [](Stepper& s, nb::handle position, nb::handle velocity) {
            const long dofs = s.primitive().dofs();
            const Eigen::VectorXd p = to_vector(position, "reset_state: position", dofs);
            const Eigen::VectorXd v = to_vector(velocity, "reset_state: velocity", dofs);
            accepted(s.reset_state(p.data(), v.data()), "reset_state", s);
          },
          "position"_a, "velocity"_a,
          "Re-synchronize with a measured state (position, velocity), keeping the phase.")
      .def(
          "hold",
          [](Stepper& s, nb::handle position) {
            const Eigen::VectorXd p = to_vector(position, "hold: position", s.primitive().dofs());
            accepted(s.hold(p.data()), "hold", s);
          },
          "position"_a, "Hold `position` at rest (idle).")
      .def(
          "set_speed_cap",
          [](Stepper& s, double cap) { accepted(s.set_speed_cap(cap), "set_speed_cap", s); },
          "cap"_a, "Cap the speed scale (>= 0; inf: none).")
      .def(
          "step",
          [](Stepper& s, Setpoint& out) -> Setpoint& {
            check_step(s.step(out));
            return out;
          },
          "out"_a, nb::rv_policy::reference,
          "Advance one period into `out` (from make_setpoint()) and return it.")
      .def(
          "step",
          [](Stepper& s) {
            Setpoint out = s.make_setpoint();
            check_step(s.step(out));
            return out;
          },
          "Advance one period and return a new setpoint (allocates; step(out) does not).");

  nb::class_<RolloutOptions>(m, "RolloutOptions",
                             "Options of aldmp.rollout() beyond the stepper's.")
      .def(nb::init<>())
      .def_rw("stepper", &RolloutOptions::stepper)
      .def_prop_rw(
          "start", [](const RolloutOptions& o) { return copy(o.start, true); },
          [](RolloutOptions& o, nb::handle v) { o.start = to_optional_vector(v, "start"); },
          "None: the primitive's start")
      .def_prop_rw(
          "goal", [](const RolloutOptions& o) { return copy(o.goal, true); },
          [](RolloutOptions& o, nb::handle v) { o.goal = to_optional_vector(v, "goal"); },
          "None: the primitive's goal")
      .def_rw("speed_scale", &RolloutOptions::speed_scale)
      .def_rw("max_time", &RolloutOptions::max_time, "[s]; None: until finished, at most 3 T + 1 s")
      .def_rw("stop_within", &RolloutOptions::stop_within,
              "also stop once the path is complete and |y - goal| <= this");

  nb::class_<Trajectory>(
      m, "Trajectory", "A rollout: samples at t = 0 and every period; arrays are read-only views.")
      .def_prop_ro("t", vector_view<Trajectory, &Trajectory::time>(), "time [s]")
      .def_prop_ro("phase", vector_view<Trajectory, &Trajectory::phase>(), "x")
      .def_prop_ro("s", vector_view<Trajectory, &Trajectory::arc_length>(), "arc length")
      .def_prop_ro("sdot", vector_view<Trajectory, &Trajectory::arc_speed>(),
                   "arc-length speed as executed")
      .def_prop_ro("position", vector_view<Trajectory, &Trajectory::position>(), "samples x dofs")
      .def_prop_ro("velocity", vector_view<Trajectory, &Trajectory::velocity>(), "samples x dofs")
      .def_prop_ro("acceleration", vector_view<Trajectory, &Trajectory::acceleration>(),
                   "samples x dofs")
      .def_ro("path_end_time", &Trajectory::path_end_time,
              "when the phase reached exp(-alpha_x) [s]")
      .def_prop_ro("path_end_position", vector_view<Trajectory, &Trajectory::path_end_position>())
      .def_ro("finished", &Trajectory::finished)
      .def_prop_ro(
          "scaling_note",
          [](const Trajectory& t) { return std::string(to_string(t.scaling_note)); },
          "the spatial scaling at the start and goal: 'exact', or similarity's fallback "
          "('closed-loop', 'small-offset': translated only; 'opposite': a half turn in the "
          "plane of the motion)")
      .def_ro("length_ratio", &Trajectory::length_ratio,
              "arc length of the path over the primitive's (similarity: the offset ratio)")
      .def("__len__", &Trajectory::samples);
  m.def(
      "_rollout",
      [](const Primitive& primitive, const RolloutOptions& options) {
        nb::gil_scoped_release unlocked;
        return rollout(primitive, options);
      },
      "primitive"_a, "options"_a);

  nb::class_<Reproduction>(m, "Reproduction", "How well a primitive reproduces a demonstration.")
      .def_ro("temporal_rms", &Reproduction::temporal_rms)
      .def_ro("spatial_rms", &Reproduction::spatial_rms)
      .def_ro("goal_error", &Reproduction::goal_error)
      .def_ro("demo_arrival_time", &Reproduction::demo_arrival_time)
      .def_ro("arrival_time", &Reproduction::arrival_time)
      .def_ro("duration_error", &Reproduction::duration_error)
      .def_ro("length", &Reproduction::length);
  m.def(
      "_assess",
      [](const Primitive& primitive, nb::handle t, nb::handle y, const RolloutOptions& options,
         double tolerance) {
        const Demonstration demo = demonstration_from(t, y);
        nb::gil_scoped_release unlocked;
        return assess(primitive, demo, options, tolerance);
      },
      "primitive"_a, "t"_a, "Y"_a, "options"_a, "arrival_tolerance"_a);

  nb::class_<PathSamples>(m, "PathSamples",
                          "The spatial course of an AL-DMP (Eqs. 9-11 in arc length).")
      .def_prop_ro("arc_length", vector_view<PathSamples, &PathSamples::arc_length>())
      .def_prop_ro("phase", vector_view<PathSamples, &PathSamples::phase>())
      .def_prop_ro("position", vector_view<PathSamples, &PathSamples::position>(), "samples x dofs")
      .def_prop_ro("tangent", vector_view<PathSamples, &PathSamples::tangent>(), "samples x dofs");
  m.def(
      "evaluate_path",
      [](const Primitive& primitive, int samples, nb::handle start, nb::handle goal) {
        return evaluate_path(primitive, samples,
                             to_optional_vector(start, "start", primitive.dofs()),
                             to_optional_vector(goal, "goal", primitive.dofs()));
      },
      "primitive"_a, "samples"_a = 1001, "start"_a = nb::none(), "goal"_a = nb::none(),
      "Integrates the AL-DMP's path from s = 0 to L (samples >= 2).");
}

}  // namespace aldmp::python

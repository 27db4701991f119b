// The time-domain stepper (Eqs. 35-38): integrator accuracy, commands, continuity, real time.
#include "aldmp/stepper.hpp"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/path.hpp"
#include "aldmp/rollout.hpp"
#include "allocation_counter.hpp"
#include "test_util.hpp"

namespace aldmp {
namespace {

using test::data_file;

const Primitive& curve() {
  static const Primitive primitive = fit(read_csv(data_file("curve2d.csv")), {});
  return primitive;
}
const Primitive& arm() {
  static const Primitive primitive = [] {
    FitOptions options;
    options.basis_count = 50;
    return fit(read_csv(data_file("arm7.csv")), options);
  }();
  return primitive;
}

struct Recording {
  std::vector<double> time;
  std::vector<Eigen::VectorXd> position, velocity, acceleration;
  std::vector<MotionState> state;
  std::vector<double> phase;
  int samples() const { return static_cast<int>(time.size()); }
};

// Steps `ticks` times, calling `command(tick, stepper)` before each step.
template <typename Command>
Recording record(Stepper& stepper, int ticks, Command command) {
  Recording out;
  Setpoint setpoint = stepper.make_setpoint();
  for (int tick = 0; tick < ticks; ++tick) {
    command(tick, stepper);
    EXPECT_EQ(stepper.step(setpoint), StepResult::kOk);
    out.time.push_back(setpoint.time);
    out.position.push_back(setpoint.position);
    out.velocity.push_back(setpoint.velocity);
    out.acceleration.push_back(setpoint.acceleration);
    out.state.push_back(setpoint.state);
    out.phase.push_back(setpoint.phase);
  }
  return out;
}
Recording record(Stepper& stepper, int ticks) {
  return record(stepper, ticks, [](int, Stepper&) {});
}

void start(Stepper& stepper) {
  const Eigen::VectorXd rest = Eigen::VectorXd::Zero(stepper.primitive().dofs());
  ASSERT_EQ(stepper.start(stepper.primitive().data().start.data(), rest.data(), nullptr),
            CommandResult::kAccepted);
}

double max_step(const std::vector<Eigen::VectorXd>& series, int from, int to) {
  double largest = 0.0;
  for (int k = std::max(from, 1); k < to; ++k)
    largest = std::max(largest, (series[k] - series[k - 1]).norm());
  return largest;
}

// No hidden jumps between ticks k-1 and k in [from, to): each position step is explained by the
// velocities, each velocity step by the accelerations (trapezoid, 1 ms), to `slack`.
void expect_continuous(const Recording& r, int from, int to, double slack = 0.05) {
  const double h = 1e-3;
  for (int k = std::max(from, 1); k < std::min(to, r.samples()); ++k) {
    const Eigen::VectorXd dv = r.velocity[k] - r.velocity[k - 1];
    const Eigen::VectorXd predicted_dv = 0.5 * h * (r.acceleration[k] + r.acceleration[k - 1]);
    // 1e-5 absolute: the switch to Eqs. (39)-(40) at the end of the path steps the
    // acceleration by < 1 % of its peak (bounded in PathEndSwitchIsGentle): 0.5 h of that.
    ASSERT_LE((dv - predicted_dv).norm(), slack * predicted_dv.norm() + 5e-5)
        << "velocity jump at tick " << k;
    const Eigen::VectorXd dy = r.position[k] - r.position[k - 1];
    const Eigen::VectorXd predicted_dy = 0.5 * h * (r.velocity[k] + r.velocity[k - 1]);
    ASSERT_LE((dy - predicted_dy).norm(), slack * predicted_dy.norm() + 1e-7)
        << "position jump at tick " << k;
  }
}

// Per tick, ERK with a fixed 1 ms step against CVODE at rtol 1e-12: <= 1e-6 relative.
TEST(Integrator, ErkMatchesTightCvodeReference) {
  for (const Primitive* primitive : {&curve(), &arm()}) {
    StepperOptions erk;
    StepperOptions cvode;
    cvode.integrator = Integrator::kCvode;
    cvode.cvode_relative_tolerance = 1e-12;
    cvode.cvode_absolute_tolerance = 1e-14;
    Stepper a(*primitive, erk);
    Stepper b(*primitive, cvode);
    start(a);
    start(b);
    const int ticks = static_cast<int>(1.3 * primitive->duration() / 1e-3);
    const Recording ra = record(a, ticks);
    const Recording rb = record(b, ticks);
    double worst_position = 0.0;
    double worst_velocity = 0.0;
    const double speed = primitive->length() / primitive->duration();
    for (int k = 0; k < ticks; ++k) {
      worst_position = std::max(worst_position, (ra.position[k] - rb.position[k]).norm() /
                                                    std::max(1.0, rb.position[k].norm()));
      worst_velocity = std::max(worst_velocity, (ra.velocity[k] - rb.velocity[k]).norm() / speed);
    }
    EXPECT_LE(worst_position, 1e-6) << primitive->dofs() << " dofs";
    EXPECT_LE(worst_velocity, 1e-6) << primitive->dofs() << " dofs";
  }
}

// The tick allocates nothing: thousands of ticks with every command in between, for both
// timings (time-phase: the clock's re-synchronization on the seeks included).
TEST(RealTime, TickAndCommandsAllocateNothing) {
  if (!test::allocation_counter_available())
    GTEST_SKIP() << "allocation counter unavailable (sanitizer build)";
  FitOptions time_phase;
  time_phase.basis_count = 50;
  time_phase.timing = Timing::kTimePhase;
  const Primitive timed = fit(read_csv(data_file("arm7.csv")), time_phase);
  for (const Primitive* primitive : {&arm(), &timed}) {
    Stepper stepper(*primitive);
    Setpoint setpoint = stepper.make_setpoint();
    const Eigen::VectorXd rest = Eigen::VectorXd::Zero(7);
    const Eigen::VectorXd goal = primitive->data().goal.array() + 0.05;
    std::uint64_t allocations = 0;
    {
      test::CountAllocations count;
      stepper.start(primitive->data().start.data(), rest.data(), nullptr);
      for (int tick = 0; tick < 5000; ++tick) {
        if (tick == 500) stepper.set_goal(goal.data());
        if (tick == 900) stepper.set_speed_scale(1.5);
        if (tick == 1300) stepper.pause();
        if (tick == 1700) stepper.resume();
        if (tick == 2000) stepper.seek_phase(0.5);
        if (tick == 2150) stepper.seek_arc_length(0.3 * primitive->length());
        if (tick == 2300) stepper.set_speed_cap(0.7);
        if (tick == 2600) stepper.reset_state(setpoint.position.data(), setpoint.velocity.data());
        if (tick == 4000) stepper.stop();
        stepper.step(setpoint);
      }
      allocations = count.count();
    }
    EXPECT_EQ(allocations, 0u) << to_string(primitive->timing());
  }
}

// The counter itself works (so that the test above can fail).
TEST(RealTime, AllocationCounterCountsAllocations) {
  if (!test::allocation_counter_available()) GTEST_SKIP() << "allocation counter unavailable";
  test::CountAllocations count;
  std::vector<double> v(1000, 1.0);
  EXPECT_GE(count.count(), 1u);
  EXPECT_EQ(v.size(), 1000u);
}

// Eq. (38) acceleration is d(velocity)/dt (chain rule through Eqs. 25 and 37).
TEST(Acceleration, IsTheTimeDerivativeOfVelocity) {
  Stepper stepper(curve());
  start(stepper);
  const Recording r = record(stepper, 2200);
  const double peak = [&] {
    double m = 0.0;
    for (const auto& a : r.acceleration) m = std::max(m, a.norm());
    return m;
  }();
  // From 20 ms on (the 10 ms start ramp has a jerk that a central difference cannot follow),
  // except at the switch to Eqs. (39)-(40) where the path ends.
  const double end_phase = curve().end_phase();
  for (int k = 20; k + 1 < r.samples(); ++k) {
    if (r.phase[k - 1] > end_phase && r.phase[k + 1] <= end_phase) continue;
    const Eigen::VectorXd numeric = (r.velocity[k + 1] - r.velocity[k - 1]) / 2e-3;
    ASSERT_LE((numeric - r.acceleration[k]).norm(), 2e-3 * peak) << "tick " << k;
  }
}

// Where the path ends, the acceleration steps by less than 1 % of its peak.
TEST(Acceleration, PathEndSwitchIsGentle) {
  for (const Primitive* primitive : {&curve(), &arm()}) {
    Stepper stepper(*primitive);
    start(stepper);
    const Recording r = record(stepper, static_cast<int>(1.2 * primitive->duration() * 1e3));
    double peak = 0.0;
    for (const auto& a : r.acceleration) peak = std::max(peak, a.norm());
    int end = 1;
    while (end < r.samples() && r.phase[end] > primitive->end_phase()) ++end;
    ASSERT_LT(end + 1, r.samples());
    EXPECT_LE(max_step(r.acceleration, end, end + 2), 1e-2 * peak) << primitive->dofs() << " dofs";
  }
}

// The fitted arc-length acceleration profile (Eq. 27, the paper's option) agrees with the chain
// rule along the demonstration.
TEST(Acceleration, FittedProfileAgreesWithChainRule) {
  StepperOptions paper;
  paper.acceleration = AccelerationSource::kFittedProfile;
  Stepper a(curve());
  Stepper b(curve(), paper);
  start(a);
  start(b);
  const Recording ra = record(a, 1900);
  const Recording rb = record(b, 1900);
  double peak = 0.0;
  double worst = 0.0;
  for (int k = 100; k < 1900; ++k) {
    peak = std::max(peak, ra.acceleration[k].norm());
    worst = std::max(worst, (ra.acceleration[k] - rb.acceleration[k]).norm());
    ASSERT_EQ(ra.position[k], rb.position[k]);  // the acceleration source changes no position
  }
  EXPECT_LE(worst, 0.25 * peak);
}

// The spatial course alone (Eqs. 9-11 in the arc-length domain) is the path the time-domain
// stepper executes.
TEST(PathEvaluation, MatchesTheTimeDomainPath) {
  const PathSamples path = evaluate_path(curve(), 2001);
  const Trajectory run_ = rollout(curve());
  for (int i = 0; i < run_.samples(); i += 10) {
    const double s = run_.arc_length[i];
    if (s >= curve().length()) break;
    const double u = s / curve().length() * 2000.0;
    const int j = std::min(static_cast<int>(u), 1999);
    const Eigen::RowVectorXd on_path =
        (1 - (u - j)) * path.position.row(j) + (u - j) * path.position.row(j + 1);
    ASSERT_LE((on_path - run_.position.row(i)).norm(), 1e-5 * curve().length()) << "s = " << s;
  }
}

// Beyond the path the motion converges to g and comes to rest, also after a perturbation.
TEST(Convergence, AfterAPerturbation) {
  for (Kind kind : {Kind::kAlDmp, Kind::kDmp}) {
    FitOptions options;
    options.kind = kind;
    const Primitive primitive = fit(read_csv(data_file("curve2d.csv")), options);
    Stepper stepper(primitive);
    start(stepper);
    const int push_tick = 800;
    // A standard DMP's forcing term decays with its phase exp(-alpha_x t / tau) only: longer.
    const int ticks = kind == Kind::kAlDmp ? 8000 : 20000;
    const Recording r = record(stepper, ticks, [&](int tick, Stepper& s) {
      if (tick != push_tick) return;
      Setpoint now = s.make_setpoint();
      const Eigen::Vector2d pushed = Eigen::Vector2d(0.15, -0.1);        // ~7 % of L, at rest
      const Eigen::Vector2d position = primitive.data().start + pushed;  // far off the path
      const Eigen::Vector2d velocity = Eigen::Vector2d::Zero();
      EXPECT_EQ(s.reset_state(position.data(), velocity.data()), CommandResult::kAccepted);
    });
    const int last = r.samples() - 1;
    EXPECT_LE((r.position[last] - primitive.data().goal).norm(), 1e-6 * 2.11) << to_string(kind);
    EXPECT_LE(r.velocity[last].norm(), 1e-5) << to_string(kind);
    EXPECT_EQ(r.state[last], MotionState::kFinished) << to_string(kind);
    for (const auto& p : r.position) ASSERT_TRUE(p.allFinite());
  }
}

// A new goal mid-motion: position and velocity stay continuous, the goal filter turns the
// acceleration step (here ~30 m/s^2 in one tick) into a ramp, and the motion ends at the new goal.
TEST(Commands, GoalChangeIsContinuous) {
  const Eigen::Vector2d new_goal = curve().data().goal + Eigen::Vector2d(0.1, 0.2);
  const int change = 1000;
  const auto with_filter = [&](double time_constant) {
    StepperOptions options;
    options.goal_time_constant = time_constant;
    Stepper stepper(curve(), options);
    start(stepper);
    return record(stepper, 6000, [&](int tick, Stepper& s) {
      if (tick == change) {
        EXPECT_EQ(s.set_goal(new_goal.data()), CommandResult::kAccepted);
      }
    });
  };
  const Recording filtered = with_filter(StepperOptions{}.goal_time_constant);
  const Recording step = with_filter(0.0);
  expect_continuous(filtered, 1, filtered.samples());
  const double filtered_jump = max_step(filtered.acceleration, change - 1, change + 2);
  const double step_jump = max_step(step.acceleration, change - 1, change + 2);
  EXPECT_GT(step_jump, 10.0);
  EXPECT_LE(filtered_jump, 0.1 * step_jump);
  EXPECT_LE((filtered.position.back() - new_goal).norm(), 1e-6 * curve().length());
}

// Speed scale: the same path at 0.5x and 2x, durations scaled by 1/k.
// Both timings; the arc-phase path end moves by up to 1.5 % of T at k = 2, where the start ramp
// is shaped longer (its fitted speed at x = 1 is not 0).
TEST(Commands, SpeedScaleKeepsThePath) {
  FitOptions time_phase;
  time_phase.timing = Timing::kTimePhase;
  const Primitive timed = fit(read_csv(data_file("curve2d.csv")), time_phase);
  for (const Primitive* primitive : {&curve(), &timed}) {
    const PathSamples reference = evaluate_path(*primitive, 4001);
    const double tolerance =
        (primitive->timing() == Timing::kTimePhase ? 0.01 : 0.015) * primitive->duration();
    for (double k : {0.5, 2.0}) {
      RolloutOptions options;
      options.speed_scale = k;
      const Trajectory r = rollout(*primitive, options);
      double worst = 0.0;
      for (int i = 0; i < r.samples(); ++i) {
        const double u = std::min(r.arc_length[i] / primitive->length(), 1.0) * 4000.0;
        const int j = std::min(static_cast<int>(u), 3999);
        const Eigen::RowVectorXd p =
            (1 - (u - j)) * reference.position.row(j) + (u - j) * reference.position.row(j + 1);
        if (r.time[i] < r.path_end_time) worst = std::max(worst, (p - r.position.row(i)).norm());
      }
      const std::string what =
          std::string(to_string(primitive->timing())) + ", k = " + std::to_string(k);
      EXPECT_LE(worst, 1e-5 * primitive->length()) << what;
      EXPECT_NEAR(r.path_end_time * k, rollout(*primitive).path_end_time, tolerance) << what;
    }
  }
}

// Pause: decelerates smoothly to rest and holds exactly; resume continues on the same path.
// A second pause is an idempotent retry (accepted, changes nothing). The ramp lasts
// speed_ramp_time (0.2 s) or longer where the deceleration k' ydot / k would exceed the
// acceleration bound (here, curve2d near its peak speed: 0.37 s); the acceleration stays within
// peak |a_j| + A_j throughout.
TEST(Commands, PauseAndResume) {
  Stepper stepper(curve());
  start(stepper);
  const int pause_at = 700;
  const int resume_at = 1900;
  const Recording r = record(stepper, 6000, [&](int tick, Stepper& s) {
    if (tick == pause_at) {
      EXPECT_EQ(s.pause(), CommandResult::kAccepted);
    }
    if (tick == pause_at + 1) {
      EXPECT_EQ(s.pause(), CommandResult::kAccepted);
    }
    if (tick == resume_at) {
      EXPECT_EQ(s.resume(), CommandResult::kAccepted);
    }
  });
  int paused_from = pause_at;
  while (paused_from < resume_at && r.state[paused_from] != MotionState::kPaused) ++paused_from;
  ASSERT_LT(paused_from, resume_at - 100) << "never paused";
  EXPECT_GE(paused_from, pause_at + 200);  // at least speed_ramp_time
  for (int k = paused_from; k < resume_at; ++k) {
    ASSERT_EQ(r.velocity[k].norm(), 0.0) << "tick " << k;
    ASSERT_EQ(r.position[k], r.position[paused_from]) << "tick " << k;
    ASSERT_EQ(r.state[k], MotionState::kPaused) << "tick " << k;
  }
  for (int k = pause_at; k < r.samples(); ++k) {
    for (int j = 0; j < 2; ++j) {
      ASSERT_LE(std::abs(r.acceleration[k][j]),
                stepper.peak_acceleration()[j] + stepper.acceleration_bound()[j])
          << "tick " << k << " dof " << j;
    }
  }
  expect_continuous(r, 1, r.samples());
  EXPECT_LE((r.position.back() - curve().data().goal).norm(), 1e-6 * curve().length());
  // Same path as without a pause.
  const PathSamples path = evaluate_path(curve(), 2001);
  for (int k = 0; k < r.samples(); k += 25) {
    double nearest = INFINITY;
    for (int j = 0; j < 2001; ++j)
      nearest = std::min(nearest, (path.position.row(j).transpose() - r.position[k]).norm());
    ASSERT_LE(nearest, 2e-3 * curve().length()) << "tick " << k;
  }
}

// Stop: decelerates along the path, then idles holding the position.
TEST(Commands, StopDeceleratesThenHolds) {
  Stepper stepper(curve());
  start(stepper);
  const Recording r = record(stepper, 1500, [&](int tick, Stepper& s) {
    if (tick == 600) {
      EXPECT_EQ(s.stop(), CommandResult::kAccepted);
    }
  });
  EXPECT_EQ(r.state.back(), MotionState::kIdle);
  EXPECT_EQ(r.velocity.back().norm(), 0.0);
  EXPECT_EQ(r.position.back(), r.position[r.samples() - 100]);
  expect_continuous(r, 1, r.samples());
}

// Urgent ramps (the executive's phase stopping for a held robot): a pause ramps within the
// given bound instead of the acceleration bound and is not floored at speed_ramp_time; cleared,
// the resume ramps as usual. Continuous, on the same path.
TEST(Commands, UrgentRampsStopWithinTheirBound) {
  const auto paused_after = [](bool urgent, Recording* out) {
    Stepper stepper(curve());
    start(stepper);
    const Eigen::VectorXd bound = 4.0 * stepper.acceleration_bound();
    const Recording r = record(stepper, 6000, [&](int tick, Stepper& s) {
      if (tick == 600) {
        if (urgent) {
          EXPECT_EQ(s.set_urgent_ramps(bound.data()), CommandResult::kAccepted);
        }
        EXPECT_EQ(s.pause(), CommandResult::kAccepted);
      }
      if (tick == 1500) {
        EXPECT_EQ(s.set_urgent_ramps(nullptr), CommandResult::kAccepted);
        EXPECT_EQ(s.resume(), CommandResult::kAccepted);
      }
    });
    for (int k = 600; k < 1500; ++k) {
      for (int j = 0; j < 2; ++j) {
        EXPECT_LE(std::abs(r.acceleration[k][j]), stepper.peak_acceleration()[j] + bound[j])
            << "tick " << k;
      }
    }
    int paused = 600;
    while (paused < 1500 && r.state[paused] != MotionState::kPaused) ++paused;
    *out = r;
    return paused - 600;
  };
  Recording usual, urgent;
  const int usual_ticks = paused_after(false, &usual);
  const int urgent_ticks = paused_after(true, &urgent);
  EXPECT_GE(usual_ticks, 200) << "at least speed_ramp_time";
  EXPECT_LT(urgent_ticks, usual_ticks / 2) << "urgent: as fast as the bound allows";
  expect_continuous(urgent, 1, urgent.samples());
  EXPECT_LE((urgent.position.back() - curve().data().goal).norm(), 1e-6 * curve().length())
      << "resumed to the goal";
  const PathSamples path = evaluate_path(curve(), 2001);
  for (int k = 0; k < urgent.samples(); k += 25) {
    double nearest = INFINITY;
    for (int j = 0; j < 2001; ++j)
      nearest = std::min(nearest, (path.position.row(j).transpose() - urgent.position[k]).norm());
    ASSERT_LE(nearest, 2e-3 * curve().length()) << "tick " << k;
  }
  Stepper stepper(curve());
  const double bad[2] = {1.0, -1.0};
  const double nan[2] = {1.0, NAN};
  EXPECT_EQ(stepper.set_urgent_ramps(bad), CommandResult::kOutOfRange);
  EXPECT_EQ(stepper.set_urgent_ramps(nan), CommandResult::kNonFinite);
}

// Seek under way: through rest. The motion pauses along its path, the nominal state jumps to
// the path at the new phase once at rest, the published state moves there at rest (a straight
// line within the bounds), and the motion resumes from there: every tick continuous, the peak
// |a| within the undisturbed motion's (blended at speed it was 2x; with the stiff attractor
// pulling instead, 74.7 against 9.0 for a seek to 0.5), and the motion finishes.
TEST(Commands, SeekIsContinuousAndFinishes) {
  Stepper reference(curve());
  start(reference);
  const Recording undisturbed = record(reference, 6000);
  Stepper stepper(curve());
  start(stepper);
  const int seek_at = 500;
  const double target = std::exp(-curve().gains().alpha_x * 0.6);
  const Recording r = record(stepper, 8000, [&](int tick, Stepper& s) {
    if (tick == seek_at) {
      EXPECT_EQ(s.seek_arc_length(0.6 * curve().length()), CommandResult::kAccepted);
    }
  });
  expect_continuous(r, 1, r.samples());
  EXPECT_GT(r.phase[seek_at - 1], 0.5);  // it was well before the target
  EXPECT_GT(r.phase[seek_at], 0.5);      // and pauses first (reported running)
  EXPECT_EQ(r.state[seek_at], MotionState::kRunning);
  int jumped = seek_at;
  while (jumped < r.samples() && std::abs(r.phase[jumped] - target) > 0.01) ++jumped;
  ASSERT_LT(jumped, r.samples()) << "the seek happened";
  EXPECT_EQ(r.velocity[jumped - 1].norm(), 0.0) << "at rest";
  double peak = 0.0;
  double own = 0.0;
  for (int k = 0; k < r.samples(); ++k) peak = std::max(peak, r.acceleration[k].norm());
  // The reference has fewer ticks than the seeking run (reading past them was undefined).
  for (int k = 0; k < undisturbed.samples(); ++k)
    own = std::max(own, undisturbed.acceleration[k].norm());
  EXPECT_LE(peak, 1.05 * own);
  EXPECT_LE((r.position.back() - curve().data().goal).norm(), 1e-6 * curve().length());
}

// Seek while paused stays paused until resume.
TEST(Commands, SeekWhilePaused) {
  Stepper stepper(curve());
  start(stepper);
  const Recording r = record(stepper, 3000, [&](int tick, Stepper& s) {
    if (tick == 400) {
      EXPECT_EQ(s.pause(), CommandResult::kAccepted);
    }
    if (tick == 800) {
      EXPECT_EQ(s.seek_phase(0.5), CommandResult::kAccepted);
    }
    if (tick == 1200) {
      EXPECT_EQ(s.resume(), CommandResult::kAccepted);
    }
  });
  EXPECT_EQ(r.state[1100], MotionState::kPaused);
  EXPECT_EQ(r.phase[1100], 0.5);
  EXPECT_EQ(r.velocity[1100].norm(), 0.0);
  EXPECT_EQ(r.state[1500], MotionState::kRunning);
  expect_continuous(r, 1, r.samples());
}

// Bad commands are refused and change nothing.
TEST(Commands, BadCommandsAreRefused) {
  Stepper stepper(curve());
  const double nan_goal[2] = {NAN, 0.0};
  EXPECT_EQ(stepper.set_goal(nan_goal), CommandResult::kNonFinite);
  EXPECT_EQ(stepper.pause(), CommandResult::kNotApplicable);  // idle
  EXPECT_EQ(stepper.seek_phase(0.5), CommandResult::kNotApplicable);
  start(stepper);
  EXPECT_EQ(stepper.set_goal(nan_goal), CommandResult::kNonFinite);
  EXPECT_EQ(stepper.seek_phase(1.5), CommandResult::kOutOfRange);
  EXPECT_EQ(stepper.seek_phase(0.01), CommandResult::kOutOfRange);  // beyond the path
  EXPECT_EQ(stepper.seek_arc_length(-1.0), CommandResult::kOutOfRange);
  EXPECT_EQ(stepper.set_speed_scale(-1.0), CommandResult::kOutOfRange);
  EXPECT_EQ(stepper.set_speed_scale(INFINITY), CommandResult::kNonFinite);
  EXPECT_EQ(stepper.resume(), CommandResult::kNotApplicable);
  EXPECT_EQ(stepper.start(nan_goal, nullptr, nullptr), CommandResult::kNonFinite);
  const Recording r = record(stepper, 6000);
  EXPECT_LE((r.position.back() - curve().data().goal).norm(), 1e-6 * curve().length());
  Setpoint wrong;
  EXPECT_EQ(stepper.step(wrong), StepResult::kBadSetpoint);
}

// Idle: holds the commanded position with zero velocity on every tick.
TEST(Commands, IdleHoldsPosition) {
  Stepper stepper(curve());
  const Eigen::Vector2d here(0.3, -0.2);
  EXPECT_EQ(stepper.hold(here.data()), CommandResult::kAccepted);
  const Recording r = record(stepper, 100);
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(r.position[k], here);
    ASSERT_EQ(r.velocity[k].norm(), 0.0);
    ASSERT_EQ(r.state[k], MotionState::kIdle);
    ASSERT_NEAR(r.time[k], (k + 1) * 1e-3, 1e-15);
  }
}

// Starting from a moving state keeps the velocity continuous.
TEST(Commands, StartFromAMovingState) {
  Stepper stepper(curve());
  const Eigen::Vector2d position = curve().data().start;
  const Eigen::Vector2d velocity(0.2, -0.1);
  ASSERT_EQ(stepper.start(position.data(), velocity.data(), nullptr), CommandResult::kAccepted);
  const Recording r = record(stepper, 6000);
  // One tick later the velocity has changed by what the acceleration explains.
  EXPECT_LE((r.velocity[0] - velocity).norm(), 1.5e-3 * r.acceleration[0].norm() + 1e-9);
  EXPECT_LE((r.position.back() - curve().data().goal).norm(), 1e-6 * curve().length());
}

// A speed cap (used by the executive for limits) slows the motion along the same path.
TEST(Commands, SpeedCapSlowsAlongThePath) {
  Stepper stepper(curve());
  start(stepper);
  stepper.set_speed_cap(0.5);
  const Recording r = record(stepper, 6000);
  double peak = 0.0;
  for (const auto& v : r.velocity) peak = std::max(peak, v.norm());
  Stepper free_stepper(curve());
  start(free_stepper);
  const Recording f = record(free_stepper, 3000);
  double free_peak = 0.0;
  for (const auto& v : f.velocity) free_peak = std::max(free_peak, v.norm());
  EXPECT_NEAR(peak, 0.5 * free_peak, 0.01 * free_peak);
  EXPECT_LE((r.position.back() - curve().data().goal).norm(), 1e-6 * curve().length());
}

}  // namespace
}  // namespace aldmp

namespace aldmp {
namespace {

double peak(const std::vector<Eigen::VectorXd>& series, int from) {
  double m = 0.0;
  for (std::size_t k = static_cast<std::size_t>(from); k < series.size(); ++k)
    m = std::max(m, series[k].norm());
  return m;
}

// Restarting a primitive from a moving state near its start (how the executive chains or switches
// primitives while moving) keeps the velocity and stays within the speeds and accelerations of a
// normal run. (A restart far from the primitive's start is a large perturbation: the attractor
// corrects the offset over ~L/24 of arc length, with accelerations to match.)
TEST(Commands, RestartWhileMovingStaysBounded) {
  Stepper reference(curve());
  start(reference);
  const Recording normal = record(reference, 3000);
  for (int at : {100, 200, 250}) {
    Stepper stepper(curve());
    start(stepper);
    const Recording r = record(stepper, 6000, [&](int tick, Stepper& s) {
      if (tick == at) {
        const Eigen::VectorXd position = normal.position[at - 1];
        const Eigen::VectorXd velocity = normal.velocity[at - 1];
        EXPECT_EQ(s.start(position.data(), velocity.data(), nullptr), CommandResult::kAccepted);
      }
    });
    // Continuous velocity: the first step is explained by the acceleration.
    EXPECT_LE((r.velocity[at] - normal.velocity[at - 1]).norm(),
              1.5e-3 * r.acceleration[at].norm() + 1e-9);
    EXPECT_LE(peak(r.velocity, at), 1.2 * peak(normal.velocity, 0)) << "restart at tick " << at;
    EXPECT_LE(peak(r.acceleration, at), 3.0 * peak(normal.acceleration, 0))
        << "restart at tick " << at;
    EXPECT_LE((r.position.back() - curve().data().goal).norm(), 1e-6 * curve().length());
  }
}

// A measured state near the end of a pause ramp (k ~ 3e-4) with a little velocity noise must
// not come back amplified by 1 / k when the motion resumes.
TEST(Commands, ResetStateWhileStoppingDoesNotAmplifyNoise) {
  Stepper stepper(curve());
  start(stepper);
  Setpoint last = stepper.make_setpoint();
  const Recording r = record(stepper, 6000, [&](int tick, Stepper& s) {
    if (tick == 800) {
      EXPECT_EQ(s.pause(), CommandResult::kAccepted);
    }
    if (tick == 998) {
      const Eigen::Vector2d noisy = Eigen::Vector2d(0.01, -0.01);
      Setpoint now = s.make_setpoint();
      EXPECT_EQ(s.reset_state(now.position.data(), noisy.data()), CommandResult::kAccepted);
    }
    if (tick == 1300) {
      EXPECT_EQ(s.resume(), CommandResult::kAccepted);
    }
  });
  (void)last;
  EXPECT_LE(peak(r.velocity, 998), 1.2 * peak(r.velocity, 0));
  EXPECT_LE((r.position.back() - curve().data().goal).norm(), 1e-6 * curve().length());
}

// A pause after the end of the path is reported as paused.
TEST(Commands, PauseWhileSettlingIsReported) {
  Stepper stepper(curve());
  start(stepper);
  int end = -1;
  const Recording r = record(stepper, 3500, [&](int tick, Stepper& s) {
    if (end < 0 && s.state() == MotionState::kSettling) {
      end = tick;
      EXPECT_EQ(s.pause(), CommandResult::kAccepted);
    }
  });
  ASSERT_GT(end, 0);
  EXPECT_EQ(r.state[end + 300], MotionState::kPaused);
  EXPECT_EQ(r.velocity[end + 300].norm(), 0.0);
}

// The finish test measures in the metric: the same motion in other units finishes at the same time.
TEST(Convergence, FinishIsMeasuredInTheMetric) {
  Demonstration metres = read_csv(data_file("curve2d.csv"));
  Demonstration millimetres = metres;
  millimetres.positions.col(1) *= 1000.0;
  FitOptions metric;
  metric.metric = Eigen::Vector2d(1.0, 1e-6);
  const Trajectory a = rollout(fit(metres, {}));
  const Trajectory b = rollout(fit(millimetres, metric));
  ASSERT_TRUE(a.finished);
  ASSERT_TRUE(b.finished);
  EXPECT_NEAR(a.time[a.samples() - 1], b.time[b.samples() - 1], 0.01);
}

// A standard DMP of a closed motion (start == goal) finishes.
TEST(Convergence, ClosedStandardDmpFinishes) {
  Demonstration circle = test::sample(
      [](double u) {
        Eigen::VectorXd y(2);
        y << std::cos(2 * M_PI * u), std::sin(2 * M_PI * u);
        return y;
      },
      [](double t) { return test::minimum_jerk(t / 2.0); }, 2.0, 500.0);
  FitOptions dmp;
  dmp.kind = Kind::kDmp;
  RolloutOptions options;
  options.max_time = 30.0;
  const Trajectory run = rollout(fit(circle, dmp), options);
  EXPECT_TRUE(run.finished);
  EXPECT_LE((run.position.row(run.samples() - 1) - circle.positions.row(0)).norm(), 1e-5);
}

// goal-offset scaling with goal == start in some degree of freedom is refused when the primitive
// is made (a file written by hand or by another tool), not turned into NaN by the stepper.
TEST(Primitive, GoalOffsetNeedsGoalApartFromStart) {
  FitOptions paper;
  paper.scaling = ForcingScaling::kGoalOffset;
  PrimitiveData data = fit(read_csv(data_file("curve2d.csv")), paper).data();
  data.goal[1] = data.start[1];
  try {
    Primitive broken(data);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("goal-offset needs goal != start, but goal[1]"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace aldmp

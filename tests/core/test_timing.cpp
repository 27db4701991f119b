// Time-phase timing (issue 11): the executed motion reproduces the demonstration's timing —
// rest-to-rest starts, nonlinear warps, dwells, abrupt ends — on demonstrations generated here
// (tests/support/timing_demos.hpp), not on the bundled data. Errors are against the
// demonstration, 1 kHz rollouts with the real-time Stepper.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/rollout.hpp"
#include "aldmp/stepper.hpp"
#include "timing_demos.hpp"

namespace aldmp {
namespace {

// First time after which every later sample stays within `radius` of `goal`.
double arrival_time(const Trajectory& run, const Eigen::VectorXd& goal, double radius) {
  int k = run.samples() - 1;
  while (k > 0 && (run.position.row(k - 1).transpose() - goal).norm() <= radius) --k;
  return run.time[k];
}

FitOptions with_basis(int n, Timing timing = Timing::kTimePhase) {
  FitOptions options;
  options.basis_count = n;
  options.timing = timing;
  return options;
}

class Demonstrations : public ::testing::TestWithParam<int> {
 protected:
  Demonstration demo() const {
    switch (GetParam()) {
      case 0: return timing_demos::curved();
      case 1: return timing_demos::warped();
      case 2: return timing_demos::line();
      default: return timing_demos::dwell();
    }
  }
};

// The acceptance of issue 11 at N = 30 with time-phase timing: temporal RMS <= 0.05 % of L, arrival within
// 1e-3 L of the goal within 2 ms of the demonstration's, the path end within 1e-4 L of g.
TEST_P(Demonstrations, TimePhaseFitReproducesTheTiming) {
  const Demonstration d = demo();
  const Primitive primitive = fit(d, with_basis(30));
  ASSERT_EQ(primitive.timing(), Timing::kTimePhase);
  const Reproduction r = assess(primitive, d);
  EXPECT_LE(r.temporal_rms, 5e-4 * r.length) << d.source;
  EXPECT_LE(std::abs(r.duration_error), 0.002) << d.source << ": arrival " << r.arrival_time
                                               << " s, demonstration " << r.demo_arrival_time << " s";
  EXPECT_LE(r.goal_error, 1e-4 * r.length) << d.source;
  RecordProperty("temporal_rms_percent_of_L", std::to_string(100 * r.temporal_rms / r.length));
}

// More basis functions fit better (the arc-phase fit got worse with N, issue 11), and N = 20
// and 50 stay within 0.1 % and 0.02 % of L.
TEST_P(Demonstrations, ErrorFallsWithTheBasisCount) {
  const Demonstration d = demo();
  const double coarse = assess(fit(d, with_basis(20)), d).temporal_rms;
  const Reproduction fine = assess(fit(d, with_basis(50)), d);
  EXPECT_LT(fine.temporal_rms, coarse) << d.source;
  EXPECT_LE(coarse, 1e-3 * fine.length) << d.source;
  EXPECT_LE(fine.temporal_rms, 2e-4 * fine.length) << d.source;
  EXPECT_LE(std::abs(fine.duration_error), 0.002) << d.source;
}

// The shape weights do not depend on the timing: bit-identical for both timings.
TEST_P(Demonstrations, ShapeWeightsAreTheSameForBothTimings) {
  const Demonstration d = demo();
  const Primitive timed = fit(d, with_basis(30));
  const Primitive paper = fit(d, with_basis(30, Timing::kArcPhase));
  EXPECT_EQ((timed.data().weights - paper.data().weights).cwiseAbs().maxCoeff(), 0.0) << d.source;
  EXPECT_EQ(timed.data().start_tangent, paper.data().start_tangent);
  EXPECT_EQ(timed.length(), paper.length());
}

// The paper's arc-phase timing is kept as an option; its fit accounts for the Stepper's start
// ramp (the 5 ms lag of issue 11): arrival within 2 ms except where the arc-phase speed cannot
// hold a dwell.
TEST_P(Demonstrations, ArcPhaseTimingAccountsForTheStartRamp) {
  const Demonstration d = demo();
  const Reproduction r = assess(fit(d, with_basis(30, Timing::kArcPhase)), d);
  if (GetParam() != 3) {
    EXPECT_LE(std::abs(r.duration_error), 0.002) << d.source;
    EXPECT_LE(r.temporal_rms, 5e-3 * r.length) << d.source;
  }
  EXPECT_LE(r.goal_error, 1e-4 * r.length) << d.source;
}

std::string demonstration_name(const ::testing::TestParamInfo<int>& parameter) {
  static const char* const kNames[] = {"Curved", "Warped", "Line", "Dwell"};
  return kNames[parameter.param];
}
INSTANTIATE_TEST_SUITE_P(Issue11, Demonstrations, ::testing::Range(0, 4), demonstration_name);

// A start from rest goes through the Stepper's 10 ms start ramp of the speed scale (the fit
// accounts for its 5 ms lag): the velocity and the acceleration start at (nearly) 0, and 50 ms
// in the speed is the demonstration's.
TEST(TimePhase, StartsAtRestThroughTheStartRamp) {
  const Demonstration d = timing_demos::curved();
  const Primitive primitive = fit(d, with_basis(30));
  Stepper stepper(primitive);
  Setpoint setpoint = stepper.make_setpoint();
  const Eigen::VectorXd rest = Eigen::VectorXd::Zero(2);
  ASSERT_EQ(stepper.start(primitive.data().start.data(), rest.data(), nullptr), CommandResult::kAccepted);
  const double mean_speed = primitive.length() / primitive.duration();
  ASSERT_EQ(stepper.step(setpoint), StepResult::kOk);
  EXPECT_LT(setpoint.speed_scale, 0.05);
  EXPECT_LE(setpoint.velocity.norm(), 1e-3 * mean_speed);
  // Against the peak of a minimum-jerk start, 5.77 L / T^2.
  EXPECT_LE(setpoint.acceleration.norm(), 0.02 * 5.77 * mean_speed / primitive.duration());
  for (int tick = 2; tick <= 50; ++tick) ASSERT_EQ(stepper.step(setpoint), StepResult::kOk);
  // 50 ms in: the demonstration's speed at 50 ms within 10 %.
  const double demonstrated = (d.positions.row(51) - d.positions.row(49)).norm() / 2e-3;
  EXPECT_NEAR(setpoint.velocity.norm(), demonstrated, 0.1 * demonstrated);
}

// A dwell is a stop in time: the motion holds (|v| <= 1e-3 L / T) through the middle of the
// demonstration's 0.3 s at rest and leaves it on time.
TEST(TimePhase, HoldsADwell) {
  const Demonstration d = timing_demos::dwell();
  const Primitive primitive = fit(d, with_basis(30));
  const Trajectory run = rollout(primitive);
  const double mean_speed = primitive.length() / primitive.duration();
  for (int k = 560; k <= 740; ++k) {  // the dwell is [0.5, 0.8] s
    ASSERT_LE(run.velocity.row(k).norm(), 5e-3 * mean_speed) << "t = " << run.time[k];
  }
  EXPECT_LE((run.position.row(740) - run.position.row(560)).norm(), 2e-4 * primitive.length());
  EXPECT_GT(run.velocity.row(900).norm(), 0.5 * mean_speed);
}

// Seek by arc length re-synchronizes the timing phase at the earliest time the fitted timing
// reaches that arc length: the nominal motion's arc length follows the demonstration's from
// that time on (the position offset of the jump is blended out within the bounds, as for any
// seek). Into a dwell, the dwell starts again from its beginning.
TEST(TimePhase, SeekByArcLengthResynchronizesTheTiming) {
  for (int which = 0; which < 2; ++which) {
    const Demonstration d = which == 0 ? timing_demos::curved() : timing_demos::dwell();
    const Primitive primitive = fit(d, with_basis(30));
    const ArcLengthSamples arc = arc_length_samples(d, {});
    Stepper stepper(primitive);
    Setpoint setpoint = stepper.make_setpoint();
    const Eigen::VectorXd rest = Eigen::VectorXd::Zero(2);
    stepper.start(primitive.data().start.data(), rest.data(), nullptr);
    for (int tick = 0; tick < 200; ++tick) stepper.step(setpoint);
    // Seek to where the demonstration is at 0.6 s (the dwell's arc length for the dwell).
    const int target = 600;
    ASSERT_EQ(stepper.seek_arc_length(arc.arc_length[target]), CommandResult::kAccepted);
    // The earliest time at which the undisturbed motion is within 1e-4 L of that arc length (the
    // dwell's beginning): from there on the seeked motion is the undisturbed one.
    const Trajectory undisturbed = rollout(primitive);
    int earliest = 0;
    while (undisturbed.arc_length[earliest] < arc.arc_length[target] - 1e-4 * arc.length) ++earliest;
    for (int tick = 1; tick <= 400; ++tick) {
      ASSERT_EQ(stepper.step(setpoint), StepResult::kOk);
      const int k = std::min(earliest + tick, undisturbed.samples() - 1);
      ASSERT_NEAR(setpoint.arc_length, undisturbed.arc_length[k], 2e-4 * arc.length)
          << d.source << ": " << tick << " ms after the seek";
      if (which == 0) {  // and that is the demonstration's timing from the same arc length
        ASSERT_NEAR(setpoint.arc_length, arc.arc_length[std::min(target + tick, d.samples() - 1)],
                    5e-4 * arc.length);
      }
    }
    if (which == 1) {
      // The dwell's beginning: 1e-4 L before the stop, at the end of its minimum-jerk approach.
      EXPECT_NEAR(undisturbed.time[earliest], 0.5, 0.025);
    }
  }
}

// The speed scale acts on the timing phase as on the path: at k = 0.5 the motion is the same
// one at twice the time, and arrives at twice the time (within 2 ms). The 10 ms start ramp
// lags the clock by 5 ms at k = 1 (which the fit accounts for) and by 2.5 ms of clock (5 ms)
// at k = 0.5: real times compare as t_slow = 2 t - 5 ms.
TEST(TimePhase, SpeedScaleScalesTheTiming) {
  const Demonstration d = timing_demos::warped();
  const Primitive primitive = fit(d, with_basis(30));
  RolloutOptions half;
  half.speed_scale = 0.5;
  const Reproduction normal = assess(primitive, d);
  const Trajectory slow = rollout(primitive, half);
  const Eigen::VectorXd goal = d.positions.row(d.samples() - 1).transpose();
  const double radius = 1e-3 * normal.length;
  EXPECT_NEAR(arrival_time(slow, goal, radius), 2.0 * normal.arrival_time - 0.005, 0.002);
  // The motion at half speed is the same one at twice the time, within 1e-4 L.
  const Trajectory full = rollout(primitive);
  for (int k = 10; k < d.samples(); k += 10) {
    const Eigen::VectorXd at = slow.position.row(2 * k - 5).transpose();
    ASSERT_LE((at - full.position.row(k).transpose()).norm(), 1e-4 * normal.length) << "sample " << k;
  }
}

// The timing clock runs over L / v_ref: a v_ref scaled by 10 is the same motion 10 times faster
// (so hand edits behave as for arc-phase timing), and a clock that disagrees with the duration
// by orders of magnitude (a length of 1e300) is refused when the primitive is made. (Both
// start through the same 10 ms ramp: at clock c after it, t = c + 5 ms and c / 10 + 5 ms.)
TEST(TimePhase, ClockFollowsTheSpeedReference) {
  const Primitive primitive = fit(timing_demos::curved(), with_basis(30));
  PrimitiveData fast = primitive.data();
  fast.speed_reference *= 10.0;
  RolloutOptions options;
  options.stepper.period = 1e-4;
  const Trajectory quick = rollout(Primitive(fast), options);
  const Trajectory normal = rollout(primitive);
  for (int k = 10; k < 900; k += 10) {
    ASSERT_LE((quick.position.row(k + 45).transpose() - normal.position.row(k).transpose()).norm(),
              1e-4 * primitive.length())
        << "ms " << k;
  }
  PrimitiveData absurd = primitive.data();
  absurd.length = 1e300;
  try {
    Primitive refused(absurd);
    ADD_FAILURE() << "a length of 1e300 was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("length / speed_reference = "), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace aldmp

// Time-phase timing (issue 11): the executed motion reproduces the demonstration's timing —
// rest-to-rest starts, nonlinear warps, dwells, abrupt ends — on demonstrations generated here
// (tests/support/timing_demos.hpp), not on the bundled data. Errors are against the
// demonstration, 1 kHz rollouts with the real-time Stepper.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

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

// The acceptance of issue 11 at N = 30 with time-phase timing: temporal RMS <= 0.05 % of L, arrival
// within 1e-3 L of the goal within 2 ms of the demonstration's, the path end within 1e-4 L of g.
TEST_P(Demonstrations, TimePhaseFitReproducesTheTiming) {
  const Demonstration d = demo();
  const Primitive primitive = fit(d, with_basis(30));
  ASSERT_EQ(primitive.timing(), Timing::kTimePhase);
  const Reproduction r = assess(primitive, d);
  EXPECT_LE(r.temporal_rms, 5e-4 * r.length) << d.source;
  EXPECT_LE(std::abs(r.duration_error), 0.002)
      << d.source << ": arrival " << r.arrival_time << " s, demonstration " << r.demo_arrival_time
      << " s";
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
  ASSERT_EQ(stepper.start(primitive.data().start.data(), rest.data(), nullptr),
            CommandResult::kAccepted);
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
    // Seek to where the demonstration is at 0.6 s (the dwell's arc length for the dwell): from
    // a moving state through rest (a pause along the path, the seek at rest, a move to the path
    // at rest, the resume ramp).
    const int target = 600;
    ASSERT_EQ(stepper.seek_arc_length(arc.arc_length[target]), CommandResult::kAccepted);
    // The earliest time at which the undisturbed motion is within 1e-4 L of that arc length (the
    // dwell's beginning): from there on the seeked motion is the undisturbed one, behind it by
    // half the resume ramp (k = 0 to 1 by a cubic with flat ends lags the clock by T / 2, its
    // length planned along the profile).
    const Trajectory undisturbed = rollout(primitive);
    int earliest = 0;
    while (undisturbed.arc_length[earliest] < arc.arc_length[target] - 1e-4 * arc.length)
      ++earliest;
    int ramp_from = -1;
    int ramp_done = -1;
    for (int tick = 1; tick <= 3000 && ramp_done < 0; ++tick) {
      ASSERT_EQ(stepper.step(setpoint), StepResult::kOk);
      if (ramp_from < 0 && setpoint.speed_scale > 0.0 && setpoint.phase < 0.99 &&
          std::abs(setpoint.arc_length - arc.arc_length[target]) < 1e-3 * arc.length) {
        ramp_from = tick - 1;  // the last tick at k = 0, on the path at the target
      }
      if (ramp_from >= 0 && setpoint.speed_scale == 1.0) ramp_done = tick;
    }
    ASSERT_GT(ramp_from, 0) << d.source << ": the resume from the seeked arc length";
    ASSERT_GT(ramp_done, ramp_from) << d.source;
    const double lag = 0.5 * (ramp_done - ramp_from);  // ticks
    // Within 2e-4 L of the timing from the earliest time, and within a tick of it (the resume
    // ramp's start and end are known to a tick).
    const auto near_in_time = [&](const Eigen::VectorXd& reference, double at, int samples) {
      const auto value = [&](double t) {
        t = std::clamp(t, 0.0, samples - 1.0);
        const int k = std::min(static_cast<int>(t), samples - 2);
        return reference[k] + (t - k) * (reference[k + 1] - reference[k]);
      };
      return std::pair<double, double>{std::min(value(at - 1.0), value(at + 1.0)),
                                       std::max(value(at - 1.0), value(at + 1.0))};
    };
    for (int tick = 1; tick <= 400; ++tick) {
      ASSERT_EQ(stepper.step(setpoint), StepResult::kOk);
      const double since = ramp_done + tick - ramp_from - lag;
      const auto [low, high] =
          near_in_time(undisturbed.arc_length, earliest + since, undisturbed.samples());
      ASSERT_GE(setpoint.arc_length, low - 2e-4 * arc.length) << d.source << ": " << tick;
      ASSERT_LE(setpoint.arc_length, high + 2e-4 * arc.length) << d.source << ": " << tick;
      if (which == 0) {  // and that is the demonstration's timing from the same arc length
        const auto [first, last] = near_in_time(arc.arc_length, target + since, d.samples());
        ASSERT_GE(setpoint.arc_length, first - 5e-4 * arc.length) << tick;
        ASSERT_LE(setpoint.arc_length, last + 5e-4 * arc.length) << tick;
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
    ASSERT_LE((at - full.position.row(k).transpose()).norm(), 1e-4 * normal.length)
        << "sample " << k;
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
    EXPECT_NE(std::string(e.what()).find("length / speed_reference = "), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace aldmp

namespace aldmp {
namespace {

// The curved path entered at `entry` times its mean speed (v_ref = L / T), then minimum jerk to
// rest in 1 s: the Stepper starts from rest and its speed ramp (within the primitive's own
// acceleration) is longer than the 10 ms the fit models.
Demonstration entered_at_speed(double entry) {
  const auto parameter = [entry](double t) {
    // p(0) = 0, p'(0) = entry, p''(0) = 0, p(1) = 1, p'(1) = p''(1) = 0.
    const double a3 = 10.0 - 6.0 * entry;
    const double a4 = -15.0 + 8.0 * entry;
    const double a5 = 6.0 - 3.0 * entry;
    const double u = std::clamp(t, 0.0, 1.0);
    return u * (entry + u * u * (a3 + u * (a4 + u * a5)));
  };
  return timing_demos::sampled(timing_demos::curved_path, parameter, 1.0, 1000.0,
                               "entered at " + std::to_string(entry) + " v_ref");
}

// A demonstration that starts moving (issue 24's LASA tail: the worst recordings start at
// 0.5-1.4 v_ref). The clock starts ahead by the extra ramp lag (so the motion is not late by it
// all along) and the distance lost while speeding up from rest, ~v0 R / 2, is made up by the
// catch-up over the clock: from half of T on the rollout is on the demonstration again (the
// distance is made up within ~0.3 T at 0.3 v_ref, ~0.45 T at 0.6 v_ref, where the ramp takes
// 0.1-0.2 T). Before the catch-up the lag stayed what it was at the ramp's end (~2 % of L at
// 0.3 v_ref, AStartAtSpeedDoesNotDelayTheWholeMotion, which this test replaces), and the
// temporal RMS with it; now 0.30 % and 2.5 % of L at 0.3 and 0.6 v_ref.
TEST(TimePhase, AStartAtSpeedMakesUpTheDistanceLost) {
  for (double entry : {0.3, 0.6}) {
    const Demonstration d = entered_at_speed(entry);
    const Primitive primitive = fit(d, with_basis(30));
    const Trajectory run = rollout(primitive);
    const ArcLengthSamples arc = arc_length_samples(d, {});
    const auto lag = [&](int k) { return arc.arc_length[k] - run.arc_length[k]; };  // 1 kHz both
    double lost = 0.0;
    for (int k = 0; k < 300; ++k) lost = std::max(lost, lag(k));
    EXPECT_GT(lost, 0.0) << "from rest the motion lags a demonstration that starts moving";
    // The ramp to the entry speed v0 lasts R ~ 0.1-0.2 s: lost at most ~ v0 R / 2.
    EXPECT_LE(lost, entry * arc.length * 0.12) << entry;
    for (int k = 500; k <= 900; k += 100) {
      EXPECT_LE(std::abs(lag(k)), 2e-4 * arc.length) << "at " << k << " ms, entry " << entry;
    }
    const Reproduction r = assess(primitive, d);
    EXPECT_LE(r.temporal_rms, 0.5 * lost) << entry;
    if (entry < 0.5) {
      EXPECT_LE(r.temporal_rms, 5e-3 * r.length);
    }
    EXPECT_LE(std::abs(r.duration_error), 0.002) << entry;
    // Velocity and acceleration continuous through the catch-up (the acceleration is the
    // chain rule's, factor_rate): the central difference of the velocity is the acceleration
    // but for the jerk steps where the start ramp and the catch-up end (~h / 4 of them: 0.9 %
    // of the peak at 1 v_ref; an acceleration step of 2 % would show), and within the bounds it
    // was planned for: the start ramp and the catch-up each add at most A_j, the primitive's own
    // peak with the default bounds (measured: 2.2 times it at 0.3 v_ref, in the first 60 ms).
    Stepper stepper(primitive);
    double peak = 0.0;
    for (int k = 0; k < run.samples(); ++k) peak = std::max(peak, run.acceleration.row(k).norm());
    for (int k = 20; k + 1 < run.samples() && run.arc_length[k + 1] < 0.99 * arc.length; ++k) {
      const Eigen::VectorXd numeric =
          (run.velocity.row(k + 1) - run.velocity.row(k - 1)).transpose() / 2e-3;
      ASSERT_LE((numeric - run.acceleration.row(k).transpose()).norm(), 1e-2 * peak)
          << "tick " << k << ", entry " << entry;
    }
    for (int j = 0; j < primitive.dofs(); ++j) {
      EXPECT_LE(run.acceleration.col(j).cwiseAbs().maxCoeff(), 3.0 * stepper.peak_acceleration()[j])
          << "DOF " << j << ", entry " << entry;
    }
    RecordProperty("temporal_rms_percent_of_L_entry_" + std::to_string(entry),
                   std::to_string(100 * r.temporal_rms / r.length));
  }
}

// The catch-up runs on the timing clock: at half speed the rollout makes up the same distance
// in twice the time, and a pause in the middle of it neither loses nor gains any.
TEST(TimePhase, TheCatchUpScalesWithTheSpeedScaleAndStopsInAPause) {
  const Demonstration d = entered_at_speed(0.6);
  const Primitive primitive = fit(d, with_basis(30));
  const ArcLengthSamples arc = arc_length_samples(d, {});
  RolloutOptions slow;
  slow.speed_scale = 0.5;
  const Trajectory half = rollout(primitive, slow);
  for (int k = 1005; k <= 1805; k += 200) {
    // The fit models the 10 ms start ramp's lag at k = 1 (5 ms); at k = 0.5 the demonstration's
    // time (k - 5 ms) / 2 + 5 ms.
    const int demo_k = (k - 5) / 2 + 5;
    EXPECT_LE(std::abs(arc.arc_length[demo_k] - half.arc_length[k]), 2e-4 * arc.length)
        << "at " << k << " ms at half speed";
  }
  // Paused at 80 ms (in the start ramp and the catch-up), resumed at 600 ms: once the resume's
  // ramp is over (~0.7 s: planned along the profile) the rollout is the uninterrupted one, late
  // by the pause and the ramps' lag (0.83 s).
  Stepper stepper(primitive);
  Setpoint sp = stepper.make_setpoint();
  ASSERT_EQ(stepper.start(nullptr, nullptr, nullptr), CommandResult::kAccepted);
  std::vector<double> s_paused;
  for (int k = 1; k <= 2500; ++k) {
    if (k == 80) {
      ASSERT_EQ(stepper.pause(), CommandResult::kAccepted);
    }
    if (k == 600) {
      ASSERT_EQ(stepper.resume(), CommandResult::kAccepted);
    }
    ASSERT_EQ(stepper.step(sp), StepResult::kOk);
    s_paused.push_back(sp.arc_length);
  }
  EXPECT_EQ(s_paused[450], s_paused[598]) << "the catch-up moves nothing while paused";
  // Where the paused rollout is at 1.5 s, the demonstration was a fixed delay earlier: find it.
  const double s_match = s_paused[1500 - 1];
  int demo_k = 0;
  while (demo_k + 1 < static_cast<int>(arc.arc_length.size()) && arc.arc_length[demo_k] < s_match)
    ++demo_k;
  const int delay = 1500 - demo_k;
  EXPECT_GT(delay, 500) << "the pause delays the motion";
  for (int k = 1350; k <= 1700; k += 50) {
    // Within a tick's travel (~1.5e-3 L, the delay is found to the tick); without the catch-up
    // ~6 % of L.
    EXPECT_LE(std::abs(arc.arc_length[k - delay] - s_paused[k - 1]), 3e-3 * arc.length)
        << "at " << k << " ms after a pause";
  }
}

// Planning limits (Stepper::set_planning_limits): a motion whose own peaks exceed them slows
// along its path ahead of time, by C1 ramps: within the limits on every tick, the velocity
// always what the accelerations explain (no step), and the same path.
TEST(PlanningLimits, SlowTheMotionAheadWithoutSteps) {
  const Demonstration d = timing_demos::curved();
  for (Timing timing : {Timing::kTimePhase, Timing::kArcPhase}) {
    const Primitive primitive = fit(d, with_basis(30, timing));
    Stepper free(primitive);
    Stepper planned(primitive);
    const Eigen::VectorXd velocity = 0.6 * free.peak_velocity();
    const Eigen::VectorXd acceleration = 0.5 * free.peak_acceleration();
    planned.set_planning_limits(velocity, acceleration);
    const Eigen::VectorXd rest = Eigen::VectorXd::Zero(2);
    planned.start(primitive.data().start.data(), rest.data(), nullptr);
    Setpoint now = planned.make_setpoint();
    Setpoint before = planned.make_setpoint();
    double worst_v = 0.0, worst_a = 0.0, worst_residual = 0.0, lowest_k = 1.0;
    const Trajectory path = rollout(primitive);
    double off_path = 0.0;
    for (int tick = 0; tick < 4000 && planned.state() != MotionState::kFinished; ++tick) {
      before = now;
      ASSERT_EQ(planned.step(now), StepResult::kOk);
      lowest_k = std::min(lowest_k, now.speed_scale);
      for (int j = 0; j < 2; ++j) {
        worst_v = std::max(worst_v, std::abs(now.velocity[j]) / velocity[j]);
        worst_a = std::max(worst_a, std::abs(now.acceleration[j]) / acceleration[j]);
        if (tick > 0) {
          const double residual = (now.velocity[j] - before.velocity[j]) / 1e-3 -
                                  0.5 * (now.acceleration[j] + before.acceleration[j]);
          worst_residual = std::max(worst_residual, std::abs(residual) / acceleration[j]);
        }
      }
      double nearest = INFINITY;  // to the polyline of the unlimited rollout
      for (int k = 0; k + 1 < path.samples(); ++k) {
        const Eigen::VectorXd a = path.position.row(k).transpose();
        const Eigen::VectorXd b = path.position.row(k + 1).transpose();
        const double length2 = (b - a).squaredNorm();
        const double w =
            length2 > 0.0 ? std::clamp((now.position - a).dot(b - a) / length2, 0.0, 1.0) : 0.0;
        nearest = std::min(nearest, (a + w * (b - a) - now.position).norm());
      }
      off_path = std::max(off_path, nearest);
    }
    const std::string what(to_string(timing));
    EXPECT_EQ(planned.state(), MotionState::kFinished) << what;
    EXPECT_LT(lowest_k, 0.9) << what << ": the limits were binding";
    EXPECT_LE(worst_v, 1.001) << what;  // the profile's nodes are 1 ms of clock apart
    // The ramps add up to the shaping share on top of the planned acceleration.
    EXPECT_LE(worst_a, 1.5) << what;
    EXPECT_LE(worst_residual, 0.02) << what << ": a velocity step (in units of the limit x 1 s)";
    EXPECT_LE(off_path, 1e-5 * primitive.length()) << what;
    EXPECT_TRUE(std::isinf(free.speed_limit_ahead())) << "off without planning limits";
  }
}

// A seek back against the direction of motion at speed goes through rest: the stepper pauses,
// seeks once at rest and resumes; no published velocity exceeds the larger of the one at the
// command and the motion's own peak at that speed, and the motion then finishes. A pause
// during it keeps it paused after the seek.
TEST(SeekThroughRest, AReversingSeekAtSpeedPausesFirst) {
  const Demonstration d = timing_demos::curved();
  const Primitive primitive = fit(d, with_basis(30));
  for (bool pause_meanwhile : {false, true}) {
    Stepper stepper(primitive);
    const Eigen::VectorXd rest = Eigen::VectorXd::Zero(2);
    stepper.set_speed_scale(2.0);
    stepper.start(primitive.data().start.data(), rest.data(), nullptr);
    Setpoint now = stepper.make_setpoint();
    for (int tick = 0; tick < 330; ++tick) stepper.step(now);  // near the path's fastest part
    const double speed_at_command = now.velocity.norm();
    ASSERT_EQ(stepper.seek_phase(0.999), CommandResult::kAccepted);  // back to the start
    EXPECT_EQ(stepper.state(), MotionState::kRunning) << "pausing first, reported running";
    double fastest = 0.0;
    bool reached_rest = false;
    bool seeked = false;
    for (int tick = 0; tick < 3000; ++tick) {
      if (pause_meanwhile && tick == 20) {
        ASSERT_EQ(stepper.pause(), CommandResult::kAccepted);
      }
      ASSERT_EQ(stepper.step(now), StepResult::kOk);
      fastest = std::max(fastest, now.velocity.norm());
      if (now.velocity.norm() == 0.0) reached_rest = true;
      if (now.phase > 0.99) seeked = true;
      if (stepper.state() == MotionState::kFinished) break;
    }
    EXPECT_TRUE(reached_rest);
    EXPECT_TRUE(seeked) << "the seek happened once at rest";
    EXPECT_LE(fastest, std::max(speed_at_command, 2.0 * stepper.peak_velocity().norm()) * 1.05);
    if (pause_meanwhile) {
      EXPECT_EQ(stepper.state(), MotionState::kPaused) << "a pause during it stays";
    } else {
      EXPECT_EQ(stepper.state(), MotionState::kFinished) << "resumed after the seek and finished";
    }
  }
}

}  // namespace
}  // namespace aldmp

namespace aldmp {
namespace {

Stepper& started(Stepper& s, double speed = 1.0) {
  const Eigen::VectorXd rest = Eigen::VectorXd::Zero(s.primitive().dofs());
  s.set_speed_scale(speed);
  s.start(s.primitive().data().start.data(), rest.data(), nullptr);
  return s;
}

// A second seek while pausing for a seek through rest replaces the first; the resume it stands
// for still happens (and a resume acknowledged meanwhile too): the motion finishes.
TEST(SeekThroughRest, ASecondSeekWhilePendingKeepsTheResume) {
  const Primitive p = fit(timing_demos::curved(), with_basis(30));
  for (bool resume_meanwhile : {false, true}) {
    Stepper s(p);
    started(s, 2.0);
    Setpoint now = s.make_setpoint();
    for (int t = 0; t < 330; ++t) s.step(now);
    ASSERT_EQ(s.seek_phase(0.999), CommandResult::kAccepted);
    if (resume_meanwhile) {
      s.step(now);
      EXPECT_EQ(s.resume(), CommandResult::kAccepted);
    }
    bool reissued = false;
    for (int t = 0; t < 4000 && s.state() != MotionState::kFinished; ++t) {
      s.step(now);
      if (!reissued && now.speed_scale < 0.3) {
        reissued = true;
        ASSERT_EQ(s.seek_phase(0.999), CommandResult::kAccepted);
      }
    }
    EXPECT_TRUE(reissued);
    EXPECT_EQ(s.state(), MotionState::kFinished) << "resume meanwhile " << resume_meanwhile;
  }
}

// Not taken through rest: a tiny seek (its offset blends out within blend_min_time adding at
// most 5 % of the bounds) of a goal-offset primitive running towards a mirrored goal (its path,
// and its velocity, scaled by -1), blended at speed; and a seek from rest after the motion
// finished, which runs at once.
TEST(SeekThroughRest, NotForATinySeekNorFromRest) {
  FitOptions options = with_basis(30);
  options.scaling = ForcingScaling::kGoalOffset;
  const Primitive p = fit(timing_demos::curved(), options);
  const Eigen::VectorXd start = p.data().start;
  const Eigen::VectorXd mirrored = start - (p.data().goal - start);
  const Eigen::VectorXd rest = Eigen::VectorXd::Zero(2);
  Stepper s(p);
  s.set_speed_scale(2.0);
  s.start(start.data(), rest.data(), mirrored.data());
  Setpoint now = s.make_setpoint();
  for (int t = 0; t < 330; ++t) s.step(now);
  s.seek_phase(std::min(1.0, now.phase * 1.0001));
  double lowest = INFINITY;
  for (int t = 0; t < 300; ++t) {
    s.step(now);
    lowest = std::min(lowest, now.speed_scale);
  }
  EXPECT_GT(lowest, 1.9) << "a tiny seek paused the motion";
  Stepper f(fit(timing_demos::curved(), with_basis(30)));
  started(f, 2.5);
  for (int t = 0; t < 4000 && f.state() != MotionState::kFinished; ++t) f.step(now);
  ASSERT_EQ(f.state(), MotionState::kFinished);
  ASSERT_EQ(f.seek_phase(std::exp(-f.primitive().gains().alpha_x * 0.5)), CommandResult::kAccepted);
  for (int t = 0; t < 300; ++t) f.step(now);
  EXPECT_GT(now.speed_scale, 2.4) << "from rest the seek runs at once";
}

// The planned limit follows the planning limits: switched off mid-motion it is lifted (k rises
// above it again), it reads Inf at rest, and a start ramps to it directly (not first to the
// speed scale and then down by a 0.2 s ramp).
TEST(PlanningLimits, AreLiftedAndStartedWith) {
  const Primitive p = fit(timing_demos::curved(), with_basis(30));
  Stepper s(p);
  s.set_planning_limits(0.5 * s.peak_velocity(), 1e3 * s.peak_acceleration());
  started(s);
  Setpoint now = s.make_setpoint();
  for (int t = 0; t < 20; ++t) s.step(now);
  const double limit = s.speed_limit_ahead();
  EXPECT_LT(limit, 0.9);
  EXPECT_GT(now.speed_scale, 0.9 * limit) << "the start ramp (10 ms) went to the limit";
  for (int t = 0; t < 280; ++t) s.step(now);
  const double bound = s.speed_limit_ahead();
  s.set_planning_limits(Eigen::VectorXd(), Eigen::VectorXd());
  EXPECT_TRUE(std::isinf(s.speed_limit_ahead()));
  double highest = 0.0;
  for (int t = 0; t < 300; ++t) {
    s.step(now);
    highest = std::max(highest, now.speed_scale);
  }
  EXPECT_GT(highest, bound + 0.1);
  Stepper h(p);
  h.set_planning_limits(0.5 * h.peak_velocity(), 0.5 * h.peak_acceleration());
  started(h);
  for (int t = 0; t < 300; ++t) h.step(now);
  EXPECT_TRUE(std::isfinite(h.speed_limit_ahead()));
  h.hold(now.position.data());
  h.step(now);
  EXPECT_TRUE(std::isinf(h.speed_limit_ahead())) << "at rest";
}

// The look-ahead covers the ramps as the acceleration bound stretches them (short speed ramps,
// tight bounds: the robot loop's setting): the velocity stays within the planning limit.
TEST(PlanningLimits, HoldWithRampsStretchedByTheAccelerationBound) {
  const Primitive p = fit(timing_demos::curved(), with_basis(30));
  for (double fraction : {1.0, 0.3, 0.1}) {
    Stepper probe(p);
    StepperOptions o;
    o.acceleration_bound = fraction * probe.peak_acceleration();
    o.speed_ramp_time = 0.05;
    Stepper s(p, o);
    const Eigen::VectorXd limit = 0.5 * s.peak_velocity();
    s.set_planning_limits(limit, 1e3 * s.peak_acceleration());
    started(s);
    Setpoint now = s.make_setpoint();
    double worst = 0.0;
    for (int t = 0; t < 6000 && s.state() != MotionState::kFinished; ++t) {
      s.step(now);
      for (int j = 0; j < 2; ++j) worst = std::max(worst, std::abs(now.velocity[j]) / limit[j]);
    }
    EXPECT_LE(worst, 1.01) << "acceleration bound " << fraction << " x the peak";
  }
}

}  // namespace
}  // namespace aldmp

namespace aldmp {
namespace {

// The automatic timing basis (FitOptions::timing_basis_count = 0) on demonstrations the issue's
// acceptance names but the repository's four do not cover: dwells of 0.1-0.8 s at 30-80 % of the
// path and warps over 0.6-3 s (tests/support/timing_demos.hpp, sweep()). At the default N = 30,
// every dwell that comes to rest and every exponential warp is within 0.05 % of L and 2 ms of
// the demonstration's arrival; a timing basis of N functions misses both on some of them.
TEST(AutomaticTimingBasis, ResolvesDwellsAndWarpsAtTheDefaultBasisCount) {
  int fixed_misses = 0;
  for (const Demonstration& d : timing_demos::sweep()) {
    if (d.source.rfind("dwell", 0) != 0 && d.source.rfind("exp warp", 0) != 0) continue;
    FitOptions options;
    const Primitive primitive = fit(d, options);
    const Reproduction r = assess(primitive, d);
    EXPECT_LE(r.temporal_rms, 5e-4 * r.length)
        << d.source << ", N_t = " << primitive.timing_basis_count();
    // Arrival is measured in whole 1 ms ticks: -2.0 ms is within 2 ms.
    EXPECT_LE(std::abs(r.duration_error), 0.002 + 1e-9)
        << d.source << ", N_t = " << primitive.timing_basis_count();
    EXPECT_LE(primitive.timing_basis_count(), kMaxAutoTimingBasis);
    options.timing_basis_count = options.basis_count;
    const Reproduction fixed = assess(fit(d, options), d);
    if (fixed.temporal_rms > 5e-4 * fixed.length || std::abs(fixed.duration_error) > 0.002)
      ++fixed_misses;
  }
  EXPECT_GE(fixed_misses, 3) << "the sweep no longer needs a larger timing basis: make it harder";
}

// A smooth rest-to-rest motion keeps N_t = N (no extra fitting cost), an explicit count is kept,
// and a count outside 2..kMaxBasisCount is refused naming it.
TEST(AutomaticTimingBasis, KeepsNForASmoothMotionAndHonoursAnExplicitCount) {
  const Demonstration d = timing_demos::curved();
  EXPECT_EQ(fit(d, with_basis(30)).timing_basis_count(), 30);
  FitOptions options = with_basis(30);
  options.timing_basis_count = 77;
  const Primitive explicit_count = fit(d, options);
  EXPECT_EQ(explicit_count.timing_basis_count(), 77);
  EXPECT_EQ(explicit_count.data().accel_weights.size(), 77);
  EXPECT_LE(assess(explicit_count, d).temporal_rms, 5e-4 * explicit_count.length());
  options.timing_basis_count = 1;
  try {
    fit(d, options);
    ADD_FAILURE() << "a timing basis of 1 was accepted";
  } catch (const Error& e) {
    EXPECT_NE(
        std::string(e.what()).find("timing basis count must be 0 (automatic) or 2..500, got 1"),
        std::string::npos)
        << e.what();
  }
}

// A primitive whose timing basis is larger than its path basis runs in the Stepper like any
// other: the offline rollout of a dwell reaches the goal at the demonstration's time.
TEST(AutomaticTimingBasis, ALargerTimingBasisRunsInTheStepper) {
  const std::vector<Demonstration> sweep = timing_demos::sweep();
  const auto dwell = std::find_if(sweep.begin(), sweep.end(), [](const Demonstration& d) {
    return d.source == "dwell 0.8 s at 80 %";
  });
  ASSERT_NE(dwell, sweep.end());
  const Primitive primitive = fit(*dwell, with_basis(20));
  ASSERT_GT(primitive.timing_basis_count(), 40) << "this dwell needs more than the path's 20";
  const Trajectory run = rollout(primitive);
  const double radius = 1e-3 * primitive.length();
  const Eigen::VectorXd goal = primitive.data().goal;
  EXPECT_NEAR(arrival_time(run, goal, radius), assess(primitive, *dwell).demo_arrival_time, 0.002);
  EXPECT_TRUE(run.position.allFinite());
}

}  // namespace
}  // namespace aldmp

namespace aldmp {
namespace {

// 51 samples of a fast-ending motion (100 Hz, 0.5 s, exponential warp, 3 DOF): the last stretch
// of the path has basis functions only the tails of the samples reach. Their weights were 1e13
// and the rollout left for 1e8 (the Moore-Penrose solution without a rank threshold); now they
// are left out (BandedLeastSquares::kMinRelativeSingular) and the motion stays on the path.
TEST(SparseSamples, AFastEndDoesNotBlowTheWeightsUp) {
  Demonstration d;
  const int samples = 51;
  d.time = Eigen::VectorXd::LinSpaced(samples, 0.0, 0.5);
  d.positions.resize(samples, 3);
  for (int k = 0; k < samples; ++k) {
    const double w = (std::exp(2.0 * d.time[k] / 0.5) - 1.0) / (std::exp(2.0) - 1.0);
    const double u = timing_demos::minimum_jerk(w);
    for (int j = 0; j < 3; ++j)
      d.positions(k, j) = std::sin((1.3 + 0.4 * j) * 2.0 * u) + 0.2 * j * u * u;
  }
  const Primitive primitive = fit(d, FitOptions{});
  EXPECT_LE(primitive.data().weights.cwiseAbs().maxCoeff(), 1e6);
  const Reproduction r = assess(primitive, d);
  EXPECT_LE(r.spatial_rms, 0.01 * r.length);
  const Trajectory run = rollout(primitive);
  ASSERT_TRUE(run.position.allFinite());
  EXPECT_LE(run.position.cwiseAbs().maxCoeff(), 2.0 * d.positions.cwiseAbs().maxCoeff());
}

}  // namespace
}  // namespace aldmp

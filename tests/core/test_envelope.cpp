// Motion envelopes and the refusal of implausible primitives (issue 9, item 3).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/envelope.hpp"
#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "test_util.hpp"

namespace aldmp {
namespace {

// A straight rest-to-rest minimum-jerk motion from y0 to g in T: along DOF j,
// peak |v_j| = 15/8 |g_j - y0_j| / T (at T/2) and peak |a_j| = 10 sqrt(3)/3 |g_j - y0_j| / T^2
// (at t = T (1/2 -+ sqrt(3)/6)).
Demonstration line_demo(const Eigen::Vector2d& start, const Eigen::Vector2d& goal,
                        double duration) {
  return test::sample([&](double u) -> Eigen::VectorXd { return start + u * (goal - start); },
                      [&](double t) { return test::minimum_jerk(t / duration); }, duration, 500.0);
}

std::string refusal(const Primitive& primitive) {
  try {
    check_plausible(primitive, "test.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

Primitive with(const Primitive& base, const std::function<void(PrimitiveData&)>& change) {
  PrimitiveData data = base.data();
  change(data);
  return Primitive(data);
}

// A DMP without forcing is the critically damped spring of Eqs. (1)-(2) (alpha_z = 4 beta_z):
// from rest at y0, e(t) = g - y = e0 (1 + w t) exp(-w t) with w = sqrt(alpha_z beta_z) / T, so
// y stays between y0 and g, |ydot| = e0 w^2 t exp(-w t) peaks at e0 w / e (t = 1 / w), and
// |yddot| = e0 w^2 |1 - w t| exp(-w t) peaks at the first sample after t = 0, t = h.
TEST(Envelope, SpringWithoutForcingMatchesTheClosedForm) {
  PrimitiveData d;
  d.name = "spring";
  d.kind = Kind::kDmp;
  const Basis basis = Basis::paper_layout(10, d.gains.alpha_x);
  d.centers = basis.centers();
  d.widths = basis.widths();
  d.start = Eigen::Vector2d(0.5, -1.0);
  d.goal = Eigen::Vector2d(-0.25, 1.0);
  d.duration = 2.0;
  d.weights = Eigen::MatrixXd::Zero(2, 10);
  const Primitive primitive(d);
  const MotionEnvelope envelope = motion_envelope(primitive);
  const double w = std::sqrt(d.gains.alpha_z * d.gains.beta_z) / d.duration;  // 12 / s
  const double h = d.duration / kEnvelopeStepsPerDuration;
  for (int j = 0; j < 2; ++j) {
    SCOPED_TRACE("DOF " + std::to_string(j));
    const double e0 = std::abs(d.goal[j] - d.start[j]);
    // The rollout ends once within finish_tolerance (1e-6) of |g - y0| of the goal.
    EXPECT_NEAR(envelope.position_min[j], std::min(d.start[j], d.goal[j]), 2e-6 * e0);
    EXPECT_NEAR(envelope.position_max[j], std::max(d.start[j], d.goal[j]), 2e-6 * e0);
    // Sampled every h = 5 ms next to the peak at 83 ms: the sampled maximum is within
    // (w h / 2)^2 / 2 = 4.5e-4 of the true one; RK4 adds ~(w h)^4 / 120 = 1e-7.
    EXPECT_NEAR(envelope.velocity_peak[j], e0 * w / std::exp(1.0), 5e-4 * e0 * w / std::exp(1.0));
    const double first = e0 * w * w * (1.0 - w * h) * std::exp(-w * h);
    EXPECT_NEAR(envelope.acceleration_peak[j], first, 1e-5 * first);
  }
  EXPECT_NEAR(envelope.duration, d.duration, h);  // the phase reaches exp(-alpha_x) at t = T
}

// A fitted straight rest-to-rest minimum-jerk motion from y0 to g in T: along DOF j,
// peak |v_j| = 15/8 |g_j - y0_j| / T (at T/2) and peak |a_j| = 10 sqrt(3)/3 |g_j - y0_j| / T^2.
TEST(Envelope, FittedMinimumJerkLineMatchesTheAnalyticPeaks) {
  const Eigen::Vector2d start(0.1, 0.2);
  const Eigen::Vector2d goal(0.4, -0.2);  // chord 0.5
  const double duration = 2.0;
  for (const Kind kind : {Kind::kAlDmp, Kind::kDmp}) {
    FitOptions options;
    options.kind = kind;
    const Primitive primitive = fit(line_demo(start, goal, duration), options);
    const MotionEnvelope envelope = motion_envelope(primitive);
    for (int j = 0; j < 2; ++j) {
      const double distance = std::abs(goal[j] - start[j]);
      const double velocity = 15.0 / 8.0 * distance / duration;
      const double acceleration = 10.0 * std::sqrt(3.0) / 3.0 * distance / (duration * duration);
      SCOPED_TRACE("kind " + std::string(to_string(kind)) + ", DOF " + std::to_string(j));
      EXPECT_NEAR(envelope.position_min[j], std::min(start[j], goal[j]), 2e-3 * distance);
      EXPECT_NEAR(envelope.position_max[j], std::max(start[j], goal[j]), 2e-3 * distance);
      EXPECT_NEAR(envelope.velocity_peak[j], velocity, 0.02 * velocity);
      if (kind == Kind::kDmp) {
        EXPECT_NEAR(envelope.acceleration_peak[j], acceleration, 0.05 * acceleration);
      } else {
        // The AL-DMP leaves rest through the Stepper's 10 ms start ramp to the floored speed
        // of its fit, a short acceleration peak of ~3 times the demonstration's; it is what
        // the daemon executes, so the envelope keeps it.
        EXPECT_GE(envelope.acceleration_peak[j], 0.95 * acceleration);
        EXPECT_LE(envelope.acceleration_peak[j], 4.0 * acceleration);
      }
    }
    EXPECT_NEAR(envelope.duration, duration, 0.05 * duration);
    EXPECT_NO_THROW(check_plausible(primitive, "line"));
  }
}

// Every fit of the bundled data passes with a margin of at least 10 on each bound; the
// measured ratios are the ones quoted in src/envelope.cpp.
TEST(Envelope, BundledDataHasWideMargins) {
  double box = 0.0, velocity = 0.0, acceleration = 0.0;
  for (const char* name : {"arm7.csv", "curve2d.csv", "fig1_fast.csv", "fig1_slow.csv",
                           "pause2d.csv", "viapoint3d.csv"}) {
    for (const Kind kind : {Kind::kAlDmp, Kind::kDmp}) {
      FitOptions options;
      options.kind = kind;
      const Primitive primitive = fit(read_csv(test::data_file(name)), options);
      EXPECT_NO_THROW(check_plausible(primitive, name)) << to_string(kind);
      const MotionEnvelope envelope = motion_envelope(primitive);
      const Eigen::VectorXd lengths = reference_lengths(primitive);
      const PrimitiveData& d = primitive.data();
      const double t = primitive.duration();
      double file_box = 0.0, file_velocity = 0.0, file_acceleration = 0.0;
      for (int j = 0; j < primitive.dofs(); ++j) {
        const double below = std::min(d.start[j], d.goal[j]) - envelope.position_min[j];
        const double above = envelope.position_max[j] - std::max(d.start[j], d.goal[j]);
        file_box = std::max(file_box, std::max({below, above, 0.0}) / lengths[j]);
        file_velocity = std::max(file_velocity, envelope.velocity_peak[j] * t / lengths[j]);
        file_acceleration =
            std::max(file_acceleration, envelope.acceleration_peak[j] * t * t / lengths[j]);
      }
      std::printf("%-16s %-6s box/L %.3g  v T/L %.3g  a T^2/L %.3g\n", name,
                  std::string(to_string(kind)).c_str(), file_box, file_velocity, file_acceleration);
      box = std::max(box, file_box);
      velocity = std::max(velocity, file_velocity);
      acceleration = std::max(acceleration, file_acceleration);
    }
  }
  EXPECT_LT(box, kBoxFactor / 10.0);
  EXPECT_LT(velocity, kVelocityFactor / 10.0);
  EXPECT_LT(acceleration, kAccelerationFactor / 10.0);
}

class Refusal : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    FitOptions options;
    // Arc-phase timing: a length of 1e300 must reach check_plausible (with time-phase timing
    // the Primitive refuses it already, TimePhase.ClockFollowsTheSpeedReference).
    options.timing = Timing::kArcPhase;
    options.name = "curve";
    curve_ = new Primitive(fit(read_csv(test::data_file("curve2d.csv")), options));
    options.kind = Kind::kDmp;
    options.name = "curve_dmp";
    curve_dmp_ = new Primitive(fit(read_csv(test::data_file("curve2d.csv")), options));
  }
  static void TearDownTestSuite() {
    delete curve_;
    delete curve_dmp_;
  }
  static Primitive* curve_;
  static Primitive* curve_dmp_;
};
Primitive* Refusal::curve_ = nullptr;
Primitive* Refusal::curve_dmp_ = nullptr;

// Refused, naming the file and the primitive, with a reason containing one of `reasons`.
void expect_refused(const Primitive& primitive, const std::vector<std::string>& reasons) {
  const std::string message = refusal(primitive);
  ASSERT_FALSE(message.empty()) << "accepted: " << primitive.name();
  EXPECT_EQ(message.rfind("test.yaml: ", 0), 0u) << message;
  EXPECT_NE(message.find("'" + primitive.name() + "'"), std::string::npos) << message;
  EXPECT_TRUE(std::any_of(reasons.begin(), reasons.end(), [&](const std::string& r) {
    return message.find(r) != std::string::npos;
  })) << message;
}
void expect_refused(const Primitive& primitive, const std::string& reason) {
  expect_refused(primitive, std::vector<std::string>{reason});
}

TEST_F(Refusal, WeightsOf1e308) {
  // The case: finite weights that Primitive accepts, setpoints of 3e302. The state
  // overflows: a non-finite value in the rollout, or a step the Stepper reports as failed.
  const std::vector<std::string> overflow = {"is inf at t = ", "step failed at t = "};
  expect_refused(with(*curve_, [](PrimitiveData& d) { d.weights(0, 10) = 1e308; }), overflow);
  expect_refused(with(*curve_dmp_, [](PrimitiveData& d) { d.weights.setConstant(1e308); }),
                 overflow);
}

TEST_F(Refusal, WeightsOf1e6) {
  // Finite all along, but 1e6 / (alpha_z beta_z) ~ 1700 path lengths away from the path.
  expect_refused(with(*curve_, [](PrimitiveData& d) { d.weights(1, 5) = 1e6; }),
                 "position of DOF 1 reaches");
  expect_refused(with(*curve_, [](PrimitiveData& d) { d.weights(1, 5) = 1e6; }),
                 "(start and goal widened by 10 L_j, L_j = ");
  // A DMP's reference length grows with its weights: 1e9 is still refused by the absolute bound.
  expect_refused(with(*curve_dmp_, [](PrimitiveData& d) { d.weights.setConstant(1e9); }),
                 "beyond +-1e+06");
}

TEST_F(Refusal, FiniteButAbsurdFields) {
  // A speed profile 300 times the fitted one: the path stays, its speed does not.
  expect_refused(with(*curve_, [](PrimitiveData& d) { d.speed_weights.setConstant(300.0); }),
                 "peak arc-length speed");
  // 30 times faster (peak sdot ~57 L / T) is within the speed bound, but the acceleration
  // grows with the square of the speed: 900 x 17 L / T^2 on DOF 1.
  expect_refused(with(*curve_, [](PrimitiveData& d) { d.speed_reference *= 30.0; }),
                 "peak |acceleration| of DOF 1 is ");
  // 10 times faster is accepted, rolled out with a shorter period, along the same path.
  // (For an AL-DMP |v_j| <= sdot L_j / L, so the arc-length bound is the velocity bound that
  // binds; the per-DOF one guards the DMP.)
  const Primitive fast = with(*curve_, [](PrimitiveData& d) { d.speed_reference *= 10.0; });
  EXPECT_EQ(refusal(fast), "");
  const MotionEnvelope slow_envelope = motion_envelope(*curve_);
  const MotionEnvelope fast_envelope = motion_envelope(fast);
  EXPECT_LT((fast_envelope.position_max - slow_envelope.position_max).cwiseAbs().maxCoeff(), 0.02);
  EXPECT_LT((fast_envelope.position_min - slow_envelope.position_min).cwiseAbs().maxCoeff(), 0.02);
  EXPECT_NEAR(fast_envelope.velocity_peak.maxCoeff(), 10.0 * slow_envelope.velocity_peak.maxCoeff(),
              0.1 * 10.0 * slow_envelope.velocity_peak.maxCoeff());
  // A stored length of 1e300 (the relative bounds with it are huge).
  expect_refused(with(*curve_, [](PrimitiveData& d) { d.length = 1e300; }), "motion envelope of");
  expect_refused(with(*curve_, [](PrimitiveData& d) { d.goal[1] = -3e7; }),
                 "goal[1] = -3e+07 is beyond +-1e+06");
  // A spring far too stiff for any control loop.
  expect_refused(with(*curve_, [](PrimitiveData& d) { d.gains.alpha_z = 1e12; }),
                 "too stiff to integrate");
}

TEST_F(Refusal, DurationOf1e300IsRefusedWithoutRollingOut) {
  const auto begin = std::chrono::steady_clock::now();
  expect_refused(with(*curve_, [](PrimitiveData& d) { d.duration = 1e300; }),
                 "duration 1e+300 s is outside [0.001, 100000] s");
  expect_refused(with(*curve_, [](PrimitiveData& d) { d.duration = 1e-9; }), "duration 1e-09 s");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count(), 0.1);
}

// A daemon loads up to ~100 primitives: the check must cost milliseconds. Measured here on
// the 7-DOF, N = 30 arm primitive (T = 3 s, 1000 steps): see the printed time.
TEST(Envelope, CheckIsFast) {
  const Primitive arm = fit(read_csv(test::data_file("arm7.csv")));
  check_plausible(arm, "warm-up");
  const int repeats = 20;
  const auto begin = std::chrono::steady_clock::now();
  for (int k = 0; k < repeats; ++k) check_plausible(arm, "arm7");
  const double each =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count() / repeats;
  std::printf("check_plausible(arm7): %.2f ms\n", each * 1e3);
  // 5 ms is the aim on an idle machine; the bound leaves room for shared cores, and ten times
  // that for AddressSanitizer (125 ms measured there).
#if defined(__SANITIZE_ADDRESS__)
  constexpr double kBound = 1.0;
#else
  constexpr double kBound = 0.1;
#endif
  EXPECT_LT(each, kBound);
}

}  // namespace
}  // namespace aldmp

// The safety supervisor on its own (executive/supervisor.hpp): its brake from states a motion
// really has (smooth generators tripped at random ticks) ends at rest within stop_time(),
// within a_max and j_max, without turning back further than the jerk limit forces, and
// inside the position limits whenever the state passed the braking reserve; an acceleration
// step is bounded to j_max dt.
#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "aldmp/executive/supervisor.hpp"

namespace aldmp {
namespace {

constexpr double kDt = 1e-3;
constexpr double kSlack = 1.0 + 1e-9;

// A smooth motion per component from rest: p = c - P cos(w t), its exact derivatives (its
// acceleration steps from 0 to P w^2 at t = 0, which the supervisor ramps at the jerk limit).
struct Wave {
  double centre = 0.0, amplitude = 1.0, frequency = 1.0;
  double p(double t) const { return centre - amplitude * std::cos(frequency * t); }
  double v(double t) const { return amplitude * frequency * std::sin(frequency * t); }
  double a(double t) const { return amplitude * frequency * frequency * std::cos(frequency * t); }
};

struct Case {
  int size = 1;
  double velocity = 0.0, acceleration = 0.0, jerk = 0.0;
  std::array<Wave, 3> waves{};
  // A supervisor of one group with these limits.
  Supervisor supervisor() const {
    Supervisor s;
    s.set_period(kDt);
    EXPECT_EQ(s.add_group(size, velocity, acceleration, jerk, true), 0);
    return s;
  }
  // The waves at tick `tick` into p, v, a.
  void sample(int tick, std::array<double, 3>& p, std::array<double, 3>& v,
              std::array<double, 3>& a) const {
    for (std::size_t k = 0; k < static_cast<std::size_t>(size); ++k) {
      p[k] = waves[k].p(tick * kDt);
      v[k] = waves[k].v(tick * kDt);
      a[k] = waves[k].a(tick * kDt);
    }
  }
};

// Random waves and limits between 1.05 and 3 times what the waves need (norms over the group).
Case random_case(std::mt19937& random, int size) {
  const auto uniform = [&](double a, double b) {
    return std::uniform_real_distribution<double>(a, b)(random);
  };
  Case c;
  c.size = size;
  double v = 0.0, a = 0.0, j = 0.0;
  for (int i = 0; i < size; ++i) {
    Wave& w = c.waves[static_cast<std::size_t>(i)];
    w = {uniform(-1.0, 1.0), uniform(0.05, 1.0), uniform(1.0, 30.0)};
    v += std::pow(w.amplitude * w.frequency, 2);
    a += std::pow(w.amplitude * w.frequency * w.frequency, 2);
    j += std::pow(w.amplitude * std::pow(w.frequency, 3), 2);
  }
  c.velocity = uniform(1.05, 3.0) * std::sqrt(v);
  c.acceleration = uniform(1.05, 3.0) * std::sqrt(a);
  c.jerk = uniform(1.05, 3.0) * std::sqrt(j);
  return c;
}

double norm(const double* x, int size) {
  double sum = 0.0;
  for (int i = 0; i < size; ++i) sum += x[i] * x[i];
  return std::sqrt(sum);
}

TEST(Supervisor, TheBrakeEndsAtRestWithinItsTimeAndEveryLimit) {
  std::mt19937 random(7);
  int braked = 0;
  double longest = 0.0;  // the longest brake as a share of its stop_time()
  for (int trial = 0; trial < 2000; ++trial) {
    const int size = trial % 2 == 0 ? 1 : 3;
    const Case c = random_case(random, size);
    Supervisor s = c.supervisor();
    std::array<double, 3> p{}, v{}, a{};
    c.sample(0, p, v, a);
    s.reset(p.data());
    // Up to a random tick the wave (its first ticks from rest are bounded, not faults).
    const int trip_at = std::uniform_int_distribution<int>(50, 1500)(random);
    for (int tick = 1; tick <= trip_at; ++tick) {
      c.sample(tick, p, v, a);
      ASSERT_EQ(s.admit(p.data(), v.data(), a.data()), SupervisorFault::kNone)
          << "trial " << trial << " tick " << tick;
    }
    if (s.at_rest()) continue;
    std::array<double, 3> p0{}, v0{}, a0{};
    for (int i = 0; i < size; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      p0[k] = s.position()[k];
      v0[k] = s.velocity()[k];
      a0[k] = s.acceleration()[k];
    }
    const double bound = s.stop_time();
    s.trip(SupervisorFault::kBrakeRequested);
    int ticks = 0;
    while (!s.at_rest()) {
      ASSERT_LT(++ticks, 100000) << "trial " << trial << ": no rest";
      // Whatever the generator offers is ignored while braking.
      std::array<double, 3> q{1e9, 1e9, 1e9}, w{1e9, 1e9, 1e9}, b{1e9, 1e9, 1e9};
      ASSERT_EQ(s.admit(q.data(), w.data(), b.data()), SupervisorFault::kBrakeRequested);
      std::array<double, 3> jerk{};
      for (int i = 0; i < size; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        const std::string at =
            "trial " + std::to_string(trial) + " brake tick " + std::to_string(ticks);
        // The trapezoid: positions as the velocities say, velocities as the accelerations say
        // (the last tick ends at rest from within one tick's ramp).
        ASSERT_NEAR(q[k], p0[k] + 0.5 * (v0[k] + w[k]) * kDt, 1e-12) << at;
        if (w[k] != 0.0) {
          ASSERT_NEAR(w[k], v0[k] + 0.5 * (a0[k] + b[k]) * kDt, 1e-12) << at;
        }
        ASSERT_LE(std::abs(w[k] - v0[k]), c.acceleration * kDt * kSlack) << at;
        jerk[k] = (b[k] - a0[k]) / kDt;
        p0[k] = q[k];
        v0[k] = w[k];
        a0[k] = b[k];
      }
      const std::string at =
          "trial " + std::to_string(trial) + " brake tick " + std::to_string(ticks);
      ASSERT_LE(norm(v0.data(), size), c.velocity * kSlack) << at;
      ASSERT_LE(norm(a0.data(), size), c.acceleration * kSlack) << at;
      ASSERT_LE(norm(jerk.data(), size), c.jerk * kSlack + 1e-6) << at;
    }
    longest = std::max(longest, ticks * kDt / bound);
    ASSERT_LE(ticks * kDt, bound * kSlack)
        << "trial " << trial << ": the brake took longer than stop_time()";
    ++braked;
  }
  std::printf("%d brakes, the longest %.2f of its stop_time()\n", braked, longest);
  EXPECT_GE(braked, 1900);
}

TEST(Supervisor, ABrakeFromAnAdmittedStateStaysInsideThePositionLimits) {
  std::mt19937 random(11);
  int braked = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const int size = trial % 2 == 0 ? 1 : 3;
    const Case c = random_case(random, size);
    Supervisor s = c.supervisor();
    // An upper limit cutting into the wave's range: it runs into it, and the reserve trips the
    // brake before.
    const auto low = [&](int i) {
      return c.waves[static_cast<std::size_t>(i)].centre -
             1.5 * c.waves[static_cast<std::size_t>(i)].amplitude;
    };
    const auto high = [&](int i) {
      return c.waves[static_cast<std::size_t>(i)].centre +
             0.6 * c.waves[static_cast<std::size_t>(i)].amplitude;
    };
    for (int i = 0; i < size; ++i) s.set_position_limits(i, low(i), high(i));
    std::array<double, 3> p{}, v{}, a{};
    c.sample(0, p, v, a);
    s.reset(p.data());
    for (int tick = 1; tick <= 3000; ++tick) {
      c.sample(tick, p, v, a);
      const SupervisorFault fault = s.admit(p.data(), v.data(), a.data());
      ASSERT_TRUE(fault == SupervisorFault::kNone || fault == SupervisorFault::kPositionLimit)
          << "trial " << trial << " tick " << tick << ": " << to_string(fault);
      for (int i = 0; i < size; ++i) {
        // The clamp in the brake never acts: the reserve keeps the position strictly inside.
        ASSERT_GT(p[static_cast<std::size_t>(i)], low(i)) << "trial " << trial << " tick " << tick;
        ASSERT_LT(p[static_cast<std::size_t>(i)], high(i)) << "trial " << trial << " tick " << tick;
      }
      if (s.holding()) break;
    }
    ASSERT_TRUE(s.holding()) << "trial " << trial << ": the wave never neared a limit";
    ++braked;
  }
  EXPECT_EQ(braked, 2000);
}

// One DOF at rest at 0 with these limits (a_max 100, j_max 1000).
Supervisor one_dof(double velocity_limit) {
  Case c;
  c.velocity = velocity_limit;
  c.acceleration = 100.0;
  c.jerk = 1000.0;
  Supervisor s = c.supervisor();
  const double at = 0.0;
  s.reset(&at);
  return s;
}

TEST(Supervisor, AnAccelerationStepIsBoundedToTheJerkLimit) {
  Supervisor s = one_dof(10.0);
  // A standard DMP from rest steps its acceleration (Eq. 1 at t = 0): 50 in one tick.
  double p = 0.5 * 50.0 * kDt * kDt * 0.5, v = 50.0 * kDt * 0.5, a = 50.0;
  EXPECT_EQ(s.admit(&p, &v, &a), SupervisorFault::kNone);
  EXPECT_TRUE(s.bounded());
  EXPECT_DOUBLE_EQ(a, 1000.0 * kDt);      // one tick's change at the jerk limit
  EXPECT_DOUBLE_EQ(v, 50.0 * kDt * 0.5);  // the velocity and the position are the generator's
}

TEST(Supervisor, AnAccelerationThatWouldCarryTheBrakePastTheVelocityLimitIsAFault) {
  Supervisor s = one_dof(1.0);
  // Accelerating at 30 (reached at the jerk limit): ramping that out adds 30^2 / 2000 = 0.45 to
  // the speed, so from above 0.55 the brake would pass v_max = 1.
  double p = 0.0, v = 0.0, a = 0.0, fault_speed = 0.0;
  for (int tick = 1; tick <= 2000; ++tick) {
    const double previous_v = v, previous_a = a;
    a = std::min(30.0, 1000.0 * tick * kDt);
    v = previous_v + 0.5 * (previous_a + a) * kDt;
    p += 0.5 * (previous_v + v) * kDt;
    double q = p, w = v, b = a;
    if (s.admit(&q, &w, &b) != SupervisorFault::kNone && fault_speed == 0.0) fault_speed = v;
    EXPECT_LE(w, 1.0 * kSlack) << "tick " << tick;
  }
  EXPECT_EQ(s.last_fault(), SupervisorFault::kVelocityLimit);
  EXPECT_GT(fault_speed, 0.5);
  EXPECT_LT(fault_speed, 0.59);  // 0.03 a tick
  EXPECT_TRUE(s.holding());
}

}  // namespace
}  // namespace aldmp

// Pose primitives (issue 15): quaternion math, fit, rollout, reproduction, invariances, files.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "aldmp/error.hpp"
#include "aldmp/pose.hpp"
#include "aldmp/pose_io.hpp"
#include "aldmp/pose_rollout.hpp"
#include "aldmp/primitive_io.hpp"
#include "aldmp/quaternion.hpp"
#include "pose_test_util.hpp"

namespace aldmp {
namespace {

using test::axis_angle;
using test::curved_demo;
using test::max_row_norm;
using test::max_step;

constexpr double kDeg = M_PI / 180.0;

PosePrimitive fitted(const PoseDemonstration& demo, Kind kind = Kind::kAlDmp) {
  PoseFitOptions options;
  options.kind = kind;
  options.name = "test";
  return fit_pose(demo, options);
}

TEST(Quaternion, LogExpRoundTripAndBranch) {
  std::mt19937 generator(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int i = 0; i < 1000; ++i) {
    Eigen::Quaterniond q(uniform(generator), uniform(generator), uniform(generator),
                         uniform(generator));
    q.normalize();
    const Eigen::Vector3d v = quaternion_log(q);
    EXPECT_LE(v.norm(), M_PI + 1e-15);
    EXPECT_LT((quaternion_exp(v).coeffs() - q.coeffs()).norm(), 1e-14);
    EXPECT_NEAR(quaternion_exp(v).norm(), 1.0, 1e-15);
  }
  // Near the identity, the series: log(exp(v)) = v to round-off for tiny v.
  const Eigen::Vector3d tiny(1e-10, -2e-10, 3e-10);
  EXPECT_LT((quaternion_log(quaternion_exp(tiny)) - tiny).norm(), 1e-25);
  // The double cover: -q has the logarithm of the other branch.
  const Eigen::Quaterniond q = axis_angle(0.5, Eigen::Vector3d::UnitY());
  EXPECT_NEAR(quaternion_log(Eigen::Quaterniond(-q.coeffs())).norm(), M_PI - 0.25, 1e-14);
  EXPECT_NEAR(angle_between(q, Eigen::Quaterniond(-q.coeffs())), 0.0, 1e-7);
  EXPECT_NEAR(
      orientation_error(q, Eigen::Quaterniond(-Eigen::Quaterniond::Identity().coeffs())).norm(),
      0.5, 1e-14);
}

TEST(Quaternion, JacobiansMatchFiniteDifferences) {
  const Eigen::Quaterniond reference = axis_angle(0.7, Eigen::Vector3d(1, 2, 3));
  for (const Eigen::Vector3d& r0 :
       {Eigen::Vector3d(1e-4, 2e-4, -1e-4), Eigen::Vector3d(0.3, -0.2, 0.5),
        Eigen::Vector3d(2.0, 1.5, -1.0), Eigen::Vector3d(0.0, 0.0, 4.5)}) {
    const Eigen::Vector3d r_dot(0.3, -0.7, 0.4), r_ddot(-1.0, 0.5, 2.0);
    const auto r_at = [&](double t) {
      return Eigen::Vector3d(r0 + t * r_dot + 0.5 * t * t * r_ddot);
    };
    const auto q_at = [&](double t) {
      return Eigen::Quaterniond(quaternion_exp(0.5 * r_at(t)) * reference);
    };
    // omega from q_dot = 1/2 omega q: omega = 2 q_dot conj(q).
    const auto omega_at = [&](double t, double h) {
      Eigen::Quaterniond dq((q_at(t + h).coeffs() - q_at(t - h).coeffs()) / (2 * h));
      return Eigen::Vector3d(2.0 * (dq * q_at(t).conjugate()).vec());
    };
    const double h = 1e-5;
    const Eigen::Vector3d omega = so3_left_jacobian(r0) * r_dot;
    EXPECT_LT((omega - omega_at(0.0, h)).norm(), 1e-8) << r0.transpose();
    const Eigen::Vector3d alpha =
        so3_left_jacobian(r0) * r_ddot + so3_left_jacobian_rate(r0, r_dot) * r_dot;
    const Eigen::Vector3d alpha_fd = (omega_at(1e-3, h) - omega_at(-1e-3, h)) / 2e-3;
    EXPECT_LT((alpha - alpha_fd).norm(), 1e-5) << r0.transpose();
    EXPECT_LT((so3_left_jacobian_inverse(r0) * so3_left_jacobian(r0) - Eigen::Matrix3d::Identity())
                  .norm(),
              1e-13);
  }
}

TEST(PoseFit, ReproducesAGeneratedDemonstration) {
  const PoseDemonstration demo = curved_demo();
  for (Kind kind : {Kind::kAlDmp, Kind::kDmp}) {
    const PosePrimitive primitive = fitted(demo, kind);
    const PoseReproduction r = assess_pose(primitive, demo);
    const double position_percent = 100.0 * r.position_spatial_rms / r.position_path_length;
    std::printf(
        "%s: path %.4f m, rotation %.2f deg; position rms spatial %.4f %% (temporal %.4f %%), "
        "angle rms spatial %.4f deg (temporal %.4f deg), goal %.2e m %.2e deg\n",
        std::string(to_string(kind)).c_str(), r.position_path_length, r.rotation_angle / kDeg,
        position_percent, 100.0 * r.position_temporal_rms / r.position_path_length,
        r.angle_spatial_rms / kDeg, r.angle_temporal_rms / kDeg, r.position_goal_error,
        r.angle_goal_error / kDeg);
    // Measured (both kinds): spatial 0.0008-0.0010 % and 0.0009-0.0011 deg, temporal
    // 0.0016-0.0022 % and 0.0017-0.0025 deg, goal 3e-8 to 2e-6 m and 5e-6 to 5e-4 deg.
    EXPECT_LT(position_percent, 0.01);
    EXPECT_LT(r.angle_spatial_rms / kDeg, 0.01);
    EXPECT_LT(100.0 * r.position_temporal_rms / r.position_path_length, 0.05);
    EXPECT_LT(r.angle_temporal_rms / kDeg, 0.05);
    EXPECT_LT(r.position_goal_error, 1e-5);
    EXPECT_LT(r.angle_goal_error / kDeg, 0.002);
  }
}

// Norm and continuity of a rollout: |q| = 1, q's sign continuous, per-tick changes of the
// orientation and of the angular velocity within what the angular velocity and acceleration allow.
void expect_continuous(const PoseRollout& run, double period) {
  const double omega_max = max_row_norm(run.angular_velocity);
  const double alpha_max = max_row_norm(run.angular_acceleration);
  for (int k = 1; k < run.samples(); ++k) {
    const auto& q0 = run.orientation[static_cast<std::size_t>(k - 1)];
    const auto& q1 = run.orientation[static_cast<std::size_t>(k)];
    ASSERT_NEAR(q1.norm(), 1.0, 1e-12) << "tick " << k;
    ASSERT_GT(q1.dot(q0), 0.0) << "sign flip at tick " << k;
    ASSERT_LE(angle_between(q0, q1), 1.01 * omega_max * period + 1e-12) << "tick " << k;
  }
  EXPECT_LE(max_step(run.angular_velocity), 1.01 * alpha_max * period + 1e-9);
}

TEST(PoseFit, SignFlipsInTheRecordingChangeNothing) {
  const PoseDemonstration demo = curved_demo();
  PoseDemonstration flipped = demo;
  std::mt19937 generator(3);
  for (auto& pose : flipped.poses) {
    if (generator() % 2) pose.orientation.coeffs() *= -1.0;
  }
  const PosePrimitive a = fitted(demo), b = fitted(flipped);
  const double goal_side = a.chart_reference().dot(b.chart_reference()) < 0 ? -1.0 : 1.0;
  // The fits differ only by the sign of the whole recording: the same chart, the same weights.
  EXPECT_LT((a.data().weights - b.data().weights).norm(), 1e-9 * a.data().weights.norm());
  EXPECT_LT((a.chart_reference().coeffs() - goal_side * b.chart_reference().coeffs()).norm(),
            1e-15);
  const PoseRollout run = rollout_pose(b);
  expect_continuous(run, 1e-3);
}

// A half turn and a three-quarter turn about z (the latter passes the half turn on its way;
// the chart of the goal holds it at |r| = 3 pi / 2 < 2 pi).
TEST(PoseFit, ContinuousThroughHalfAndThreeQuarterTurns) {
  for (double turn : {M_PI, 1.5 * M_PI}) {
    const auto path = [&](double u) {
      Pose pose;
      pose.position = Eigen::Vector3d(0.1 * u, 0.0, 0.0);
      pose.orientation = axis_angle(turn * u, Eigen::Vector3d(0.0, 0.2, 1.0));
      return pose;
    };
    PoseDemonstration demo = test::sample_poses(
        path, [](double t) { return test::min_jerk(t / 1.5); }, 1.5, 200.0);
    // Recorded the way a sensor gives them: the hemisphere w >= 0.
    for (auto& pose : demo.poses) {
      if (pose.orientation.w() < 0) pose.orientation.coeffs() *= -1.0;
    }
    const PosePrimitive primitive = fitted(demo);
    const PoseRollout run = rollout_pose(primitive);
    expect_continuous(run, 1e-3);
    const PoseReproduction r = assess_pose(primitive, demo);
    std::printf("turn %.0f deg: angle rms spatial %.4f deg, temporal %.4f deg, goal %.2e deg\n",
                turn / kDeg, r.angle_spatial_rms / kDeg, r.angle_temporal_rms / kDeg,
                r.angle_goal_error / kDeg);
    EXPECT_NEAR(r.rotation_angle, turn, 1e-9);
    EXPECT_LT(r.angle_spatial_rms / kDeg, 0.01);   // measured < 1e-4 deg
    EXPECT_LT(r.angle_temporal_rms / kDeg, 0.05);  // 0.0056 and 0.0084 deg
    EXPECT_LT(r.angle_goal_error / kDeg, 0.001);   // 1e-5 deg
  }
}

TEST(PoseFit, PureRotationInPlace) {
  const auto path = [](double u) {
    Pose pose;
    pose.position = Eigen::Vector3d(0.3, -0.2, 0.5);
    pose.orientation = axis_angle(2.0 * u, Eigen::Vector3d(1, 0, 1)) *
                       axis_angle(0.4 * std::sin(M_PI * u), Eigen::Vector3d::UnitY());
    return pose;
  };
  const PoseDemonstration demo = test::sample_poses(
      path, [](double t) { return test::min_jerk(t / 1.0); }, 1.0, 200.0);
  const PosePrimitive primitive = fitted(demo);
  EXPECT_GT(primitive.length(), 0.0);
  const PoseReproduction r = assess_pose(primitive, demo);
  std::printf(
      "rotation in place: L = %.4f (rho theta = %.4f), angle rms spatial %.4f deg, temporal %.4f "
      "deg\n",
      primitive.length(), kDefaultAngularScale * r.rotation_angle, r.angle_spatial_rms / kDeg,
      r.angle_temporal_rms / kDeg);
  EXPECT_NEAR(primitive.length(), kDefaultAngularScale * r.rotation_angle,
              0.03 * primitive.length());        // |dr| in the chart vs the angle
  EXPECT_LT(r.angle_spatial_rms / kDeg, 0.01);   // measured 0.0011 deg
  EXPECT_LT(r.angle_temporal_rms / kDeg, 0.05);  // 0.0077 deg
  EXPECT_LT(r.angle_goal_error / kDeg, 0.001);
  const PoseRollout run = rollout_pose(primitive);
  double drift = 0.0;
  for (int k = 0; k < run.samples(); ++k)
    drift = std::max(drift, (run.position.row(k).transpose() - demo.poses[0].position).norm());
  EXPECT_LT(drift, 1e-12);
  expect_continuous(run, 1e-3);
}

// A rigid transform (R, t) of the demonstration gives R, t of the rollout.
TEST(PoseFit, EquivariantUnderRigidTransforms) {
  const PoseDemonstration demo = curved_demo();
  const Eigen::Quaterniond rotation = axis_angle(2.1, Eigen::Vector3d(0.3, -1.0, 0.6));
  const Eigen::Vector3d translation(0.5, -1.2, 0.8);
  PoseDemonstration moved = demo;
  for (auto& pose : moved.poses) {
    pose.position = rotation * pose.position + translation;
    pose.orientation = rotation * pose.orientation;
  }
  for (Kind kind : {Kind::kAlDmp, Kind::kDmp}) {
    const PoseRollout a = rollout_pose(fitted(demo, kind));
    const PoseRollout b = rollout_pose(fitted(moved, kind));
    ASSERT_EQ(a.samples(), b.samples());
    double position = 0.0, angle = 0.0, omega = 0.0;
    for (int k = 0; k < a.samples(); ++k) {
      const Eigen::Vector3d expected = rotation * a.position.row(k).transpose() + translation;
      position = std::max(position, (expected - b.position.row(k).transpose()).norm());
      angle = std::max(angle, angle_between(rotation * a.orientation[static_cast<std::size_t>(k)],
                                            b.orientation[static_cast<std::size_t>(k)]));
      omega = std::max(omega, (rotation * a.angular_velocity.row(k).transpose() -
                               b.angular_velocity.row(k).transpose())
                                  .norm());
    }
    std::printf("%s equivariance: position %.2e m, angle %.2e rad, angular velocity %.2e rad/s\n",
                std::string(to_string(kind)).c_str(), position, angle, omega);
    EXPECT_LT(position, 1e-9);
    EXPECT_LT(angle, 1e-9);
    EXPECT_LT(omega, 1e-8);
  }
}

// The "Fig. 1 on a pose path": the same pose path at two timings (minimum jerk over
// 2 s, and the paper's nonlinear speed-up of it), the same AL-DMP shape weights.
TEST(PoseFit, SpeedInvariantShapeWeights) {
  const double duration = 2.0;
  const PoseDemonstration slow = curved_demo(duration, 500.0);
  // Fig. 1's factor 2 (t + 1) exp((t + 1)^2 - 2) on the time axis of the faster demonstration:
  // a monotone warp sigma(t) of [0, T_fast] onto [0, duration].
  const double t_fast = 0.5345;
  const auto warp = [&](double t) {  // integral of the speed factor, scaled to end at `duration`
    const auto integral = [](double x) { return std::exp((x + 1) * (x + 1) - 2.0); };
    return duration * (integral(t) - integral(0.0)) / (integral(t_fast) - integral(0.0));
  };
  const PoseDemonstration fast = test::sample_poses(
      test::curved_pose, [&](double t) { return test::min_jerk(warp(t) / duration); }, t_fast,
      2000.0);
  for (Kind kind : {Kind::kAlDmp, Kind::kDmp}) {
    const PosePrimitive a = fitted(slow, kind), b = fitted(fast, kind);
    const double difference =
        (a.data().weights - b.data().weights).norm() / a.data().weights.norm();
    std::printf("%s: relative difference of the shape weights %.3e\n",
                std::string(to_string(kind)).c_str(), difference);
    if (kind == Kind::kAlDmp) {
      EXPECT_LT(difference, 2e-3);  // measured 2.8e-4 (numerical differentiation)
    } else {
      EXPECT_GT(difference, 0.3);  // 0.85: the standard DMP's weights carry the timing
    }
  }
}

TEST(PoseFit, NoisyRecordingIsSmoothed) {
  const PoseDemonstration clean = curved_demo(2.0, 500.0);
  PoseDemonstration noisy = clean;
  std::mt19937 generator(11);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (auto& pose : noisy.poses) {
    pose.position += 2e-4 * Eigen::Vector3d(noise(generator), noise(generator), noise(generator));
    pose.orientation =
        quaternion_exp(0.5 * 2e-3 *
                       Eigen::Vector3d(noise(generator), noise(generator), noise(generator))) *
        pose.orientation;
  }
  PoseFitOptions off;
  off.smoothing = 0.0;
  const PoseReproduction automatic = assess_pose(fit_pose(noisy, {}), clean);
  const PoseReproduction raw = assess_pose(fit_pose(noisy, off), clean);
  std::printf(
      "noise 0.2 mm / 0.11 deg: automatic smoothing %.4f mm %.4f deg, none %.4f mm %.4f deg "
      "(temporal rms "
      "against the clean path)\n",
      1e3 * automatic.position_temporal_rms, automatic.angle_temporal_rms / kDeg,
      1e3 * raw.position_temporal_rms, raw.angle_temporal_rms / kDeg);
  // Measured: automatic 0.32 mm (0.057 % of the path) and 0.28 deg; none 6.9 mm and 4.4 deg.
  EXPECT_LT(automatic.angle_temporal_rms, 0.2 * raw.angle_temporal_rms);
  EXPECT_LT(automatic.position_temporal_rms, 0.2 * raw.position_temporal_rms);
  EXPECT_LT(automatic.position_temporal_rms / automatic.position_path_length, 2e-3);
  EXPECT_LT(automatic.angle_temporal_rms / kDeg, 0.5);
}

TEST(PoseFit, ArcPhaseTimingAlsoWorks) {
  const PoseDemonstration demo = curved_demo();
  PoseFitOptions options;
  options.timing = Timing::kArcPhase;
  const PoseReproduction r = assess_pose(fit_pose(demo, options), demo);
  EXPECT_LT(100.0 * r.position_spatial_rms / r.position_path_length, 0.05);
  EXPECT_LT(r.angle_spatial_rms / kDeg, 0.05);
}

TEST(PoseFit, RefusesBadInput) {
  PoseDemonstration demo = curved_demo();
  PoseFitOptions options;
  options.angular_scale = -1.0;
  EXPECT_THROW(fit_pose(demo, options), Error);
  demo.poses[5].orientation.coeffs() *= 1.1;
  EXPECT_THROW(fit_pose(demo, {}), Error);
  demo.poses[5].orientation.coeffs() /= 1.1;
  demo.poses[7].position.x() = std::nan("");
  EXPECT_THROW(fit_pose(demo, {}), Error);
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

TEST(PoseCsv, ReadsColumnsFlipsAndNormalizes) {
  std::string text = "# a pose recording\ntime,qx,qy,qz,qw,px,py,pz,extra\n";
  const PoseDemonstration demo = curved_demo(1.0, 50.0);
  for (int k = 0; k < demo.samples(); ++k) {
    const Pose& p = demo.poses[static_cast<std::size_t>(k)];
    const double sign = k % 3 == 0 ? -1.0 : 1.0;
    const double scale = k == 4 ? 1.0 + 5e-4 : 1.0;
    char line[400];
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,0\n",
                  demo.time[k], sign * scale * p.orientation.x(), sign * scale * p.orientation.y(),
                  sign * scale * p.orientation.z(), sign * scale * p.orientation.w(),
                  p.position.x(), p.position.y(), p.position.z());
    text += line;
  }
  const std::string path = write_temp("poses.csv", text);
  const PoseDemonstration read =
      read_pose_csv(path, {"time", "px", "py", "pz", "qw", "qx", "qy", "qz"});
  ASSERT_EQ(read.samples(), demo.samples());
  ASSERT_EQ(read.warnings.size(), 1u);
  EXPECT_NE(read.warnings[0].find("1 quaternion"), std::string::npos) << read.warnings[0];
  for (int k = 0; k < read.samples(); ++k) {
    const auto& q = read.poses[static_cast<std::size_t>(k)].orientation;
    EXPECT_NEAR(q.norm(), 1.0, 1e-15);
    if (k > 0) {
      EXPECT_GT(q.dot(read.poses[static_cast<std::size_t>(k - 1)].orientation), 0.0);
    }
    EXPECT_NEAR(angle_between(q, demo.poses[static_cast<std::size_t>(k)].orientation), 0.0, 1e-7);
  }
  // Default columns are missing here: the error names the file and the column.
  try {
    read_pose_csv(path);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'t'"), std::string::npos) << e.what();
  }
}

TEST(PoseCsv, RefusesNonUnitQuaternionsNamingTheLine) {
  const std::string path = write_temp(
      "bad.csv",
      "t,x,y,z,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n\n# note\n0.1,0,0,0,0.9,0,0,0\n0.2,0,0,0,1,0,0,0\n");
  try {
    read_pose_csv(path);
    FAIL();
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path + ":5"), std::string::npos) << message;
    EXPECT_NE(message.find("0.9"), std::string::npos) << message;
    EXPECT_NE(message.find("qw"), std::string::npos) << message;
  }
}

TEST(PoseIo, RoundTripsExactlyAndTellsTheSpacesApart) {
  const PoseDemonstration demo = curved_demo();
  for (Kind kind : {Kind::kAlDmp, Kind::kDmp}) {
    const PosePrimitive primitive = fitted(demo, kind);
    const std::string text = to_yaml(primitive);
    EXPECT_EQ(pose_primitive_from_yaml(text), primitive);
    const std::string path = ::testing::TempDir() + "pose_primitive.yaml";
    save_pose_primitive(primitive, path);
    EXPECT_EQ(load_pose_primitive(path), primitive);
    const AnyPrimitive any = load_any_primitive(path);
    ASSERT_TRUE(std::holds_alternative<PosePrimitive>(any));
    EXPECT_EQ(std::get<PosePrimitive>(any), primitive);
    EXPECT_EQ(primitive_space_of(text), PrimitiveSpace::kPose);
    // The joint-space loader refuses it by name.
    try {
      load_primitive(path);
      FAIL();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("space"), std::string::npos) << e.what();
    }
    // A joint-space file: the other way round.
    const std::string joint = ::testing::TempDir() + "joint_primitive.yaml";
    save_primitive(primitive.chart_primitive(), joint);
    EXPECT_TRUE(std::holds_alternative<Primitive>(load_any_primitive(joint)));
    EXPECT_THROW(load_pose_primitive(joint), Error);
  }
}

TEST(PoseIo, RefusesBadFilesNamingTheKey) {
  const std::string text = to_yaml(fitted(curved_demo()));
  const auto refused = [&](const std::string& from, const std::string& to,
                           const std::string& expected) {
    std::string bad = text;
    const auto at = bad.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    bad.replace(at, from.size(), to);
    try {
      pose_primitive_from_yaml(bad, "bad.yaml");
      FAIL() << "accepted " << to;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
  };
  refused("orientation: [", "orientation: [2, ", "start.orientation");
  refused("space: pose", "space: hand", "space");
  refused("angular_scale: ", "angular_scale: -", "angular_scale");
  refused("length: ", "length: x", "length");
}

}  // namespace
}  // namespace aldmp

// Spatial scaling (issue 25): the similarity transform and rollouts to a grid of new goals.
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/path.hpp"
#include "aldmp/pose.hpp"
#include "aldmp/pose_io.hpp"
#include "aldmp/pose_rollout.hpp"
#include "aldmp/rollout.hpp"
#include "aldmp/spatial_scaling.hpp"
#include "aldmp/stepper.hpp"
#include "allocation_counter.hpp"
#include "goal_grid.hpp"
#include "pose_test_util.hpp"
#include "test_util.hpp"

namespace aldmp {
namespace {

using goal_grid::Goal;

Primitive fitted(const Demonstration& demo, Kind kind, ForcingScaling scaling) {
  FitOptions options;
  options.kind = kind;
  options.scaling = scaling;
  return fit(demo, options);
}

Primitive with_scaling(const Primitive& p, ForcingScaling scaling) {
  PrimitiveData d = p.data();
  d.scaling = scaling;
  return Primitive(d);
}

Trajectory rollout_to(const Primitive& p, const Eigen::VectorXd& goal) {
  RolloutOptions options;
  options.goal = goal;
  return rollout(p, options);
}

// S maps the demonstrated offset to the new one, preserves the metric up to s^2, is the identity
// at the primitive's own goal and on the complement of the plane of the two offsets.
TEST(SpatialScaling, IsTheScaledMinimalRotationInTheMetric) {
  PrimitiveData d =
      fitted(goal_grid::bump_reach(3), Kind::kAlDmp, ForcingScaling::kSimilarity).data();
  d.metric = Eigen::Vector3d(1.0, 4.0, 0.25);  // a metric that is not the identity
  const Primitive p(d);
  const SpatialScaling spatial(p);
  const Eigen::VectorXd y0 = d.start;
  const Eigen::Vector3d offset(0.3, -1.1, 0.7);
  ScalingNote note = ScalingNote::kClosedLoop;
  double ratio = 0.0;
  const Eigen::MatrixXd S = spatial.matrix(y0, y0 + offset, &note, &ratio);
  EXPECT_EQ(note, ScalingNote::kExact);
  const Eigen::MatrixXd M = d.metric.asDiagonal();
  const Eigen::VectorXd demo_offset = d.goal - d.start;
  const double s = std::sqrt(offset.dot(M * offset) / demo_offset.dot(M * demo_offset));
  EXPECT_NEAR(ratio, s, 1e-14);
  EXPECT_LT((S * demo_offset - offset).norm(), 1e-14);
  EXPECT_LT((S.transpose() * M * S - s * s * M).norm(), 1e-13);  // M-orthogonal up to s
  EXPECT_NEAR((S / s).determinant(), 1.0, 1e-13);                // a rotation, no reflection
  // A vector M-orthogonal to both offsets is only scaled.
  const Eigen::Vector3d a = M * demo_offset;
  const Eigen::Vector3d b = M * offset;
  const Eigen::Vector3d normal = a.cross(b);  // v with v.M a = v.M b = 0: M v = normal
  const Eigen::Vector3d v = normal;
  EXPECT_LT((S * v - s * v).norm(), 1e-13 * v.norm());
  EXPECT_LT((spatial.matrix(d.start, d.goal) - Eigen::MatrixXd::Identity(3, 3)).norm(), 1e-14);
}

TEST(SpatialScaling, HalfTurnIsInThePlaneOfTheMotion) {
  const Primitive p = fitted(goal_grid::bump_reach(3), Kind::kAlDmp, ForcingScaling::kSimilarity);
  const SpatialScaling spatial(p);
  const Eigen::VectorXd y0 = p.data().start;
  const Eigen::VectorXd back = y0 - 2.0 * (p.data().goal - y0);
  ScalingNote note = ScalingNote::kExact;
  const Eigen::MatrixXd S = spatial.matrix(y0, back, &note);
  EXPECT_EQ(note, ScalingNote::kOpposite);
  EXPECT_LT((S * (p.data().goal - y0) - (back - y0)).norm(), 1e-13);
  // The bump (y) flips with the half turn in the x-y plane; the out-of-plane z is kept.
  EXPECT_NEAR(S(1, 1), -2.0, 1e-2);
  EXPECT_NEAR(S(2, 2), 2.0, 1e-2);
  // In 2-D the half turn is -s I, the limit of the minimal rotation from either side.
  const Primitive planar =
      fitted(goal_grid::bump_reach(2), Kind::kDmp, ForcingScaling::kSimilarity);
  const SpatialScaling flat(planar);
  const Eigen::Vector2d start = planar.data().start;
  const Eigen::Vector2d d = planar.data().goal - start;
  for (const double tilt : {-1e-4, 0.0, 1e-4}) {
    const Eigen::Vector2d turned(-d.x(), tilt);
    const Eigen::MatrixXd S2 = flat.matrix(start, start + turned);
    EXPECT_LT((S2 + Eigen::Matrix2d::Identity() * turned.norm() / d.norm()).norm(), 2e-4) << tilt;
  }
}

// A new offset near zero blends into translation only, continuously; a closed loop is
// translation only; neither explodes.
TEST(SpatialScaling, GuardsAreContinuousAndNeverExplode) {
  const Primitive p = fitted(goal_grid::bump_reach(2), Kind::kAlDmp, ForcingScaling::kSimilarity);
  const SpatialScaling spatial(p);
  const Eigen::VectorXd y0 = p.data().start;
  const Eigen::VectorXd e = (p.data().goal - y0).normalized();
  Eigen::MatrixXd previous = spatial.matrix(y0, y0 + 0.05 * e);
  double largest_step = 0.0;
  for (int k = 1; k <= 1000; ++k) {
    const double r = 0.05 * (1.0 - k / 1000.0);  // down to an offset of zero
    ScalingNote note = ScalingNote::kExact;
    const Eigen::MatrixXd S = spatial.matrix(y0, y0 + r * e, &note);
    ASSERT_TRUE(S.allFinite());
    EXPECT_LE(S.norm(), 1.5);
    largest_step = std::max(largest_step, (S - previous).norm());
    previous = S;
    if (r <= kSimilarityMinRatio) {
      EXPECT_EQ(note, ScalingNote::kSmallOffset);
      EXPECT_LT((S - Eigen::MatrixXd::Identity(2, 2)).norm(), 1e-15);
    }
  }
  // 1000 steps of 5e-5 in the offset: a C1 blend of slope <= 1.5 |s R - I| / 0.01, no jump (a
  // switch to the identity would step by |s R - I| ~ 1.4).
  EXPECT_LT(largest_step, 1.5e-2);
  // The rollout to a goal at the start: the demonstrated shape, translated (no explosion).
  const Trajectory run = rollout_to(p, y0);
  EXPECT_EQ(run.scaling_note, ScalingNote::kSmallOffset);
  EXPECT_TRUE(run.finished);
  EXPECT_LT(run.position.cwiseAbs().maxCoeff(), 2.0);
  // A closed loop: start = goal.
  Demonstration loop = test::arc_demo(0.3, 2.0 * M_PI, 1.0, 1000.0);
  loop.positions.row(loop.samples() - 1) = loop.positions.row(0);
  const Primitive closed = fitted(loop, Kind::kAlDmp, ForcingScaling::kSimilarity);
  EXPECT_TRUE(SpatialScaling(closed).closed_loop());
  const Eigen::Vector2d moved = closed.data().goal + Eigen::Vector2d(0.2, -0.1);
  const Trajectory shifted = rollout_to(closed, moved);
  EXPECT_EQ(shifted.scaling_note, ScalingNote::kClosedLoop);
  const Trajectory fixed_run = rollout_to(with_scaling(closed, ForcingScaling::kFixed), moved);
  EXPECT_LT(goal_grid::rms_difference(shifted.position, fixed_run.position), 1e-12);
}

// The goal-offset refusal suggests similarity, which fits the same demonstration.
TEST(SpatialScaling, GoalOffsetRefusalSuggestsSimilarity) {
  const Demonstration demo = goal_grid::bump_reach(2);
  try {
    fitted(demo, Kind::kAlDmp, ForcingScaling::kGoalOffset);
    FAIL() << "goal-offset fitted a demonstration with g - y0 = 0 in y";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("use scaling similarity"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(fitted(demo, Kind::kAlDmp, ForcingScaling::kSimilarity));
}

struct GridCase {
  std::string name;
  Demonstration demo;
};

std::vector<GridCase> grid_cases() {
  return {{"2-D reach", goal_grid::bump_reach(2)},
          {"3-D reach", goal_grid::bump_reach(3)},
          {"7-DOF arm", read_csv(test::data_file("arm7.csv"))}};
}

// Issue 25, "Done when": over the grid, a similarity rollout is within 0.1 % of the new path
// length (RMS) of the transformed own rollout, on its schedule, and does not move away from the
// goal by more than 1 % of the new offset beyond what the transformed rollout does.
TEST(SpatialScaling, GridRolloutsAreTheTransformedDemonstration) {
  for (const GridCase& c : grid_cases()) {
    for (const Kind kind : {Kind::kAlDmp, Kind::kDmp}) {
      const Primitive p = fitted(c.demo, kind, ForcingScaling::kSimilarity);
      const Trajectory own = rollout(p);
      const goal_grid::Frame frame = goal_grid::frame_of(own.position);
      double worst_rms = 0.0;
      double worst_time = 0.0;
      double worst_away = 0.0;
      for (const Goal& g :
           goal_grid::goals(p.data().start, p.data().goal, frame, goal_grid::default_ratios())) {
        const Trajectory run = rollout_to(p, g.goal);
        const Eigen::MatrixXd expected = goal_grid::transformed(p, own, p.data().start, g.goal);
        const double offset = (g.goal - p.data().start).norm();
        worst_rms = std::max(worst_rms, goal_grid::rms_difference(run.position, expected) /
                                            goal_grid::path_length(expected));
        worst_time = std::max(worst_time, std::abs(run.path_end_time - own.path_end_time));
        worst_away = std::max(worst_away, (goal_grid::away_from_goal(run.position, g.goal) -
                                           goal_grid::away_from_goal(expected, g.goal)) /
                                              offset);
        // (a standard DMP's phase still forces past 3 T + 1 s: neither finishes in a rollout)
        EXPECT_EQ(run.finished, own.finished)
            << c.name << " " << to_string(kind) << " ratio " << g.ratio << " turn " << g.degrees;
        EXPECT_NEAR(run.length_ratio, g.ratio, 1e-9);
      }
      const std::string what = c.name + (kind == Kind::kAlDmp ? " AL-DMP" : " DMP");
      EXPECT_LT(worst_rms, 1e-3) << what;
      EXPECT_LE(worst_time, 1.5e-3) << what;  // the demonstration's schedule, within a tick
      EXPECT_LT(worst_away, 1e-2) << what;
    }
  }
}

// Eqs. (9)-(11) in arc length: the path to a new goal is the transformed own path, s L long.
TEST(SpatialScaling, ArcLengthScalesWithThePath) {
  const Primitive p = fitted(goal_grid::bump_reach(3), Kind::kAlDmp, ForcingScaling::kSimilarity);
  const PathSamples own = evaluate_path(p, 501);
  const Eigen::VectorXd y0 = p.data().start;
  const Eigen::Vector3d goal = y0 + Eigen::Vector3d(-0.5, 1.2, 0.9);
  const PathSamples moved = evaluate_path(p, 501, {}, goal);
  const Eigen::MatrixXd S = SpatialScaling(p).matrix(y0, goal);
  const double s = (goal - y0).norm() / (p.data().goal - y0).norm();
  EXPECT_NEAR(moved.arc_length[500], s * p.length(), 1e-12 * p.length());
  double worst = 0.0;
  for (int i = 0; i <= 500; ++i) {
    const Eigen::VectorXd expected = y0 + S * (own.position.row(i).transpose() - y0);
    worst = std::max(worst, (moved.position.row(i).transpose() - expected).norm());
    EXPECT_NEAR(moved.tangent.row(i).norm(), own.tangent.row(i).norm(), 1e-9);
  }
  EXPECT_LT(worst, 1e-10 * s * p.length());
}

// With the default scaling, no goal of the grid makes the reach go backwards by more than 5 % of
// the new offset, and no fit is refused for a small per-DOF offset (the reach's y, the loop).
TEST(SpatialScaling, DefaultScalingNeverGoesBackwards) {
  const FitOptions defaults;
  EXPECT_EQ(defaults.scaling, ForcingScaling::kSimilarity);
  for (const int dofs : {2, 3}) {
    for (const Kind kind : {Kind::kAlDmp, Kind::kDmp}) {
      FitOptions options;
      options.kind = kind;
      const Primitive p = fit(goal_grid::bump_reach(dofs), options);
      const goal_grid::Frame frame = goal_grid::frame_of(rollout(p).position);
      double worst = 0.0;
      for (const Goal& g :
           goal_grid::goals(p.data().start, p.data().goal, frame, goal_grid::default_ratios())) {
        worst = std::max(
            worst, goal_grid::backwards(rollout_to(p, g.goal).position, p.data().start, g.goal));
      }
      EXPECT_LT(worst, 0.05) << dofs << "-D " << to_string(kind);
    }
  }
  Demonstration loop = test::arc_demo(0.3, 2.0 * M_PI, 1.0, 1000.0);
  EXPECT_NO_THROW(fit(loop));
}

// The issue's table: fixed scaling goes backwards where similarity does not.
TEST(SpatialScaling, IssueTableFixedAgainstSimilarity) {
  const Demonstration demo = goal_grid::bump_reach(2);
  const Primitive similarity = fitted(demo, Kind::kAlDmp, ForcingScaling::kSimilarity);
  const Primitive fixed = with_scaling(similarity, ForcingScaling::kFixed);
  const Eigen::Vector2d start = similarity.data().start;
  const Eigen::Vector2d closer(0.3, 0.0);
  EXPECT_GT(goal_grid::backwards(rollout_to(fixed, closer).position, start, closer), 1.0);
  EXPECT_LT(goal_grid::backwards(rollout_to(similarity, closer).position, start, closer), 1e-3);
}

// A goal changed mid-motion under similarity: positions and velocities continuous tick by tick
// (every step explained by the reported accelerations), no allocation, and the motion ends on
// the new goal. Property test over random goals and change times (fixed seed).
TEST(SpatialScaling, MidMotionGoalChangeIsContinuous) {
  const Primitive p = fitted(goal_grid::bump_reach(3), Kind::kAlDmp, ForcingScaling::kSimilarity);
  std::mt19937 generator(25);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> when(0.05, 0.9);
  for (int trial = 0; trial < 20; ++trial) {
    StepperOptions options;
    Stepper stepper(p, options);
    const Eigen::VectorXd y0 = p.data().start;
    const Eigen::VectorXd rest = Eigen::VectorXd::Zero(3);
    stepper.hold(y0.data());
    ASSERT_EQ(stepper.start(y0.data(), rest.data(), p.data().goal.data()),
              CommandResult::kAccepted);
    Eigen::Vector3d goal(unit(generator), unit(generator), unit(generator));
    goal = y0 + goal.normalized() * (0.2 + 2.0 * std::abs(unit(generator)));
    const int change = static_cast<int>(when(generator) / options.period);
    Setpoint previous = stepper.make_setpoint();
    Setpoint now = stepper.make_setpoint();
    stepper.step(previous);
    double worst_velocity_step = 0.0;
    double worst_position_step = 0.0;
    double peak_speed = 0.0;
    bool finished = false;
    std::uint64_t allocations = 0;
    // (a far goal is filtered slowly, within the acceleration bounds, and the motion settles
    // onto it after its path, as with fixed scaling: allow 20 s)
    for (int tick = 1; tick < 20000 && !finished; ++tick) {
      const test::CountAllocations counter;
      if (tick == change) {
        ASSERT_EQ(stepper.set_goal(goal.data()), CommandResult::kAccepted);
      }
      stepper.step(now);
      allocations += counter.count();
      const double h = options.period;
      // Trapezoidal consistency: the velocity step is the mean acceleration, the position step
      // the mean velocity, within the second-order terms of one tick.
      worst_velocity_step = std::max(
          worst_velocity_step,
          (now.velocity - previous.velocity - 0.5 * h * (now.acceleration + previous.acceleration))
              .cwiseAbs()
              .maxCoeff());
      worst_position_step =
          std::max(worst_position_step,
                   (now.position - previous.position - 0.5 * h * (now.velocity + previous.velocity))
                       .cwiseAbs()
                       .maxCoeff());
      peak_speed = std::max(peak_speed, now.velocity.norm());
      finished = now.state == MotionState::kFinished;
      previous = now;
    }
    if (test::allocation_counter_available()) {
      EXPECT_EQ(allocations, 0u) << trial;
    }
    EXPECT_TRUE(finished) << trial;
    EXPECT_LT((previous.position - goal).norm(), 1e-5) << trial;
    EXPECT_LT(worst_position_step, 1e-5 * std::max(1.0, peak_speed)) << trial;
    EXPECT_LT(worst_velocity_step, 1e-2 * std::max(1.0, peak_speed)) << trial;
  }
}

}  // namespace
}  // namespace aldmp

namespace aldmp {
namespace {

// The position part of a pose primitive under similarity: the position path turned and scaled
// onto the new start-to-goal vector (the orientation as with fixed scaling), the file records it
// and a fixed pose file has no scaling key (older files stay byte for byte).
TEST(SpatialScaling, PosePositionIsTurnedAndScaled) {
  PoseFitOptions options;
  options.scaling = ForcingScaling::kSimilarity;
  const PosePrimitive pose = fit_pose(test::curved_demo(), options);
  EXPECT_EQ(pose.data().scaling, ForcingScaling::kSimilarity);
  EXPECT_NE(to_yaml(pose).find("scaling: similarity"), std::string::npos);
  EXPECT_EQ(pose_primitive_from_yaml(to_yaml(pose), "pose"), pose);
  PoseFitOptions fixed_options;
  const PosePrimitive fixed = fit_pose(test::curved_demo(), fixed_options);
  EXPECT_EQ(to_yaml(fixed).find("scaling"), std::string::npos);
  EXPECT_EQ(fixed.data().weights, pose.data().weights);

  const PoseRollout own = rollout_pose(pose);
  PoseRolloutOptions moved;
  Pose goal = pose.data().goal;
  const Eigen::Vector3d y0 = pose.data().start.position;
  const Eigen::Vector3d d_ref = goal.position - y0;
  goal.position = y0 + 1.7 * Eigen::Vector3d(-d_ref.y(), d_ref.x(), 0.3 * d_ref.norm());
  moved.goal = goal;
  const PoseRollout run = rollout_pose(pose, moved);
  const PoseRollout translated = rollout_pose(fixed, moved);
  // S of the position: the 3 x 3 block of the chart's transform.
  Eigen::VectorXd chart_goal = pose.chart_primitive().data().goal;
  chart_goal.head<3>() = goal.position;
  const Eigen::MatrixXd S = SpatialScaling(pose.chart_primitive(), 3)
                                .matrix(pose.chart_primitive().data().start, chart_goal)
                                .topLeftCorner(3, 3);
  Eigen::MatrixXd expected(own.samples(), 3);
  for (int k = 0; k < own.samples(); ++k) {
    expected.row(k) = (y0 + S * (own.position.row(k).transpose() - y0)).transpose();
  }
  const double length = goal_grid::path_length(expected);
  EXPECT_LT(goal_grid::rms_difference(run.position, expected), 1e-6 * length);
  EXPECT_GT(goal_grid::rms_difference(translated.position, expected), 1e-2 * length);
  EXPECT_LT((run.position.row(run.samples() - 1).transpose() - goal.position).norm(), 1e-5);
  // The orientation is not turned: the same as with fixed scaling.
  double worst = 0.0;
  for (int k = 0; k < std::min(run.samples(), translated.samples()); ++k) {
    worst = std::max(worst, run.orientation[k].angularDistance(translated.orientation[k]));
  }
  EXPECT_LT(worst, 1e-9);
}

}  // namespace
}  // namespace aldmp

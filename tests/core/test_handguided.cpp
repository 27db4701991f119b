// Hand-guided-like recordings (issue 24; tests/support/handguided_demos.hpp): rests at both ends
// trimmed and reported, pauses held with no arc length, the noise at rest and in motion, and the
// default fit's figures against the noise-free motion (the report: bench/handguided.cpp,
// docs/reproduction.md).
#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "aldmp/demonstration.hpp"
#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/rollout.hpp"
#include "handguided_demos.hpp"

namespace aldmp {
namespace {

using handguided::Recording;

struct Figures {
  double temporal = 0.0;  // RMS / L against the truth, from the fitted demonstration's start
  double spatial = 0.0;   // RMS / L
  double late = 0.0;      // [s] after the recorded motion's end until within 1 mm for good
  double growth = 0.0;    // largest growth of |y - g| after s = L, / L
};

// As `aldmp fit rec.csv -o rec.yaml` does: preprocess(), then fit() of the prepared recording.
Figures measure(const Recording& rec, Kind kind, Preprocessed* prepared = nullptr) {
  const Preprocessed pre = preprocess(rec.recording);
  FitOptions options;
  options.kind = kind;
  options.smoothing = 0.0;
  options.min_arc_step = pre.min_arc_step;
  const Primitive primitive = fit(pre.demo, options);
  const double t0 = pre.demo.time[0];
  const int first = static_cast<int>(std::lround(t0 * 1000.0));
  Demonstration truth;
  truth.time = rec.truth.time.tail(rec.truth.samples() - first);
  truth.positions = rec.truth.positions.bottomRows(rec.truth.samples() - first);
  const Reproduction r = assess(primitive, truth);
  Figures f;
  f.temporal = r.temporal_rms / rec.length;
  f.spatial = r.spatial_rms / rec.length;
  RolloutOptions rollout;
  rollout.max_time = rec.truth.time[rec.truth.samples() - 1] - t0 + 2.0;
  const Trajectory run = aldmp::rollout(primitive, rollout);
  double last_outside = 0.0;
  double smallest = 1e300;
  for (int i = 0; i < run.samples(); ++i) {
    if ((run.position.row(i).transpose() - rec.goal).norm() > 1e-3) last_outside = run.time[i];
    if (run.time[i] >= run.path_end_time) {
      const double to_goal = (run.position.row(i).transpose() - primitive.data().goal).norm();
      f.growth = std::max(f.growth, (to_goal - smallest) / rec.length);
      smallest = std::min(smallest, to_goal);
    }
  }
  f.late = t0 + last_outside - rec.motion_end;
  if (prepared != nullptr) *prepared = pre;
  return f;
}

// The figures on the generator's family (4-30 s recordings, 0-2 pauses, 4 shapes):
// temporal RMS <= 0.2 % of L and at most the standard DMP's, spatial <= 0.11 % of L, within
// 1 mm of the goal by the recorded motion's end + 50 ms, and the distance to the goal after
// s = L growing by at most 0.025 % of L (before: up to 6.2 mm, 2.1 % of L, and 5 s late).
TEST(HandGuided, DefaultFitsReproduceTheMotionAndArriveOnTime) {
  for (const auto& c : handguided::family()) {
    const Recording rec = handguided::recording(c.seed, c.shape, c.motion);
    const Figures al = measure(rec, Kind::kAlDmp);
    const Figures dmp = measure(rec, Kind::kDmp);
    const std::string name = rec.recording.source;
    EXPECT_LE(al.temporal, 2e-3) << name;
    EXPECT_LE(al.temporal, dmp.temporal) << name;
    EXPECT_LE(al.spatial, 1.1e-3) << name;
    EXPECT_LE(al.late, 0.05) << name;
    EXPECT_LE(al.growth, 2.5e-4) << name;
  }
}

// Rests at the ends are found and trimmed (their durations within 0.7 s of the generator's:
// the final creep below 1 % of the peak speed counts as rest), pauses are held: the path length
// is within 1 % of the truth's (jitter at rest adds no arc length; the raw polyline is several
// times too long), and the noise at rest and in motion are each within 25 % of the generator's.
TEST(HandGuided, RestsAreTrimmedPausesHeldAndNoiseSplitBySpeed) {
  for (const auto& c : handguided::family()) {
    const Recording rec = handguided::recording(c.seed, c.shape, c.motion);
    const Preprocessed pre = preprocess(rec.recording);
    const std::string name = rec.recording.source;
    const double duration = rec.recording.time[rec.recording.samples() - 1];
    EXPECT_NEAR(pre.leading_rest, rec.motion_start, 0.7) << name;
    EXPECT_NEAR(pre.trailing_rest, duration - rec.motion_end, 0.7) << name;
    EXPECT_GT(pre.leading_rest, 0.5) << name;
    EXPECT_GT(pre.trailing_rest, 0.5) << name;
    EXPECT_EQ(pre.pauses, static_cast<int>(rec.pauses.size())) << name;
    EXPECT_NEAR(pre.length, rec.length, 0.01 * rec.length) << name;
    double raw = 0.0;
    for (int k = 1; k < rec.recording.samples(); ++k)
      raw += (rec.recording.positions.row(k) - rec.recording.positions.row(k - 1)).norm();
    EXPECT_GT(raw, 2.0 * rec.length) << name << ": the jitter must make the raw path long";
    const double sqrt3 = std::sqrt(3.0);
    EXPECT_NEAR(pre.noise_at_rest_norm, sqrt3 * rec.sigma_rest, 0.25 * sqrt3 * rec.sigma_rest)
        << name;
    EXPECT_NEAR(pre.noise_in_motion_norm, sqrt3 * rec.sigma_motion, 0.25 * sqrt3 * rec.sigma_motion)
        << name;
  }
}

// A pause mid-path is in the timing: the rollout's speed stays below 1 % of its peak for at
// least half of the recorded pause.
TEST(HandGuided, APauseIsHeldInTheRollout) {
  const Recording rec = handguided::recording(1, 0, 2.0);  // one pause of 1.14 s
  ASSERT_EQ(rec.pauses.size(), 1u);
  const Primitive primitive = fit(rec.recording);
  const Trajectory run = rollout(primitive);
  double peak = 0.0;
  for (int i = 0; i < run.samples(); ++i) peak = std::max(peak, run.velocity.row(i).norm());
  int longest = 0;
  int current = 0;
  for (int i = 0; i < run.samples() && run.time[i] < run.path_end_time; ++i) {
    current = run.velocity.row(i).norm() < 0.01 * peak && run.time[i] > 0.1 ? current + 1 : 0;
    longest = std::max(longest, current);
  }
  EXPECT_GE(longest * 1e-3, 0.5 * rec.pauses[0]);
}

// On request the leading rest stays as the start delay: held still (no arc length), so the
// rollout is 1 mm away from its start within 0.1 s of when the hand's motion is.
TEST(HandGuided, TheLeadingRestCanBeKeptAsTheStartDelay) {
  const Recording rec = handguided::recording(4, 3, 9.0);
  FitOptions options;
  options.keep_start_delay = true;
  const Preprocessed pre = preprocess(rec.recording, {{}, {}, {}, true});
  EXPECT_EQ(pre.leading_rest, 0.0);
  EXPECT_GT(pre.trailing_rest, 0.5);
  EXPECT_EQ(pre.demo.time[0], rec.recording.time[0]);
  const Primitive primitive = fit(rec.recording, options);
  const Trajectory run = rollout(primitive);
  const auto leaves = [](const Eigen::VectorXd& time, const Eigen::MatrixXd& positions) {
    for (int i = 0; i < time.size(); ++i) {
      if ((positions.row(i) - positions.row(0)).norm() > 1e-3) return time[i];
    }
    return time[time.size() - 1];
  };
  const double hand = leaves(rec.truth.time, rec.truth.positions);
  EXPECT_GT(hand, rec.motion_start);
  EXPECT_NEAR(leaves(run.time, run.position), hand, 0.1);
}

// Degenerate: a recording that only rests (jitter and drift, no motion; its first 1 s) is not
// trimmed away, and its jitter does not become a path: the prepared path is at most the drift
// long, and the fit refuses it (an aldmp::Error naming the problem)
// or fits a path as short.
TEST(HandGuided, ARecordingThatOnlyRestsHasNoPathOfJitter) {
  Recording rec = handguided::recording(3, 2, 6.0);
  const int rest = static_cast<int>(rec.motion_start * 1000.0) - 1;
  Demonstration still;
  still.time = rec.recording.time.head(rest);
  still.positions = rec.recording.positions.topRows(rest);
  const Preprocessed pre = preprocess(still);
  EXPECT_EQ(pre.demo.samples(), still.samples());
  EXPECT_LE(pre.length, 1e-4) << "the drift is at most 2 x 40 um per coordinate";
  try {
    const Primitive primitive = fit(still);
    EXPECT_LE(primitive.length(), 1e-4);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("path length"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace aldmp

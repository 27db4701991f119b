// Noisy recordings (issue 12): the noise estimate, the automatic smoothing against the clean
// fit, units warnings, and the honest spatial error of assess().
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/demonstration.hpp"
#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/rollout.hpp"
#include "goal_grid.hpp"
#include "test_util.hpp"

namespace aldmp {
namespace {

using test::data_file;

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

FitOptions smoothing_off() {
  FitOptions options;
  options.smoothing = 0.0;
  return options;
}

// White noise of known sigma is estimated within 10 % on a smooth motion, per DOF; a clean
// recording reads as (almost) noise-free.
TEST(Noise, EstimateMatchesTheAddedNoise) {
  const Demonstration clean = test::arc_demo(0.4, 2.5, 2.0, 1000.0);
  for (const double sigma : {1e-4, 1e-3, 5e-3}) {
    const Eigen::VectorXd estimate = estimate_noise(test::with_noise(clean, sigma, 7));
    for (int j = 0; j < 2; ++j) EXPECT_NEAR(estimate[j], sigma, 0.1 * sigma) << "sigma " << sigma;
  }
  EXPECT_LT(estimate_noise(clean).maxCoeff(), 1e-8);
}

// Non-uniform stamps: the divided differences do not mistake the spacing for noise.
TEST(Noise, NonUniformCleanRecordingIsClean) {
  const Demonstration dense = test::arc_demo(1.0, 1.0, 1.0, 1000.0);
  Demonstration sparse;
  std::vector<int> keep;
  for (int k = 0; k < dense.samples(); k += (k % 3 == 0 ? 1 : 4)) keep.push_back(k);
  sparse.time.resize(static_cast<int>(keep.size()));
  sparse.positions.resize(static_cast<int>(keep.size()), 2);
  for (std::size_t i = 0; i < keep.size(); ++i) {
    sparse.time[static_cast<int>(i)] = dense.time[keep[i]];
    sparse.positions.row(static_cast<int>(i)) = dense.positions.row(keep[i]);
  }
  const Preprocessed pre = preprocess(sparse);
  EXPECT_EQ(pre.smoothing, 0.0);
  EXPECT_FALSE(pre.min_arc_step.has_value());
  EXPECT_TRUE(pre.warnings.empty());
}

// Clean data: the default (automatic) fit does not move the weights by more than 0.5 %
// against smoothing off, on every bundled demonstration (it leaves them exactly unchanged).
TEST(Noise, CleanDataAreNotSmoothed) {
  for (const char* name :
       {"curve2d.csv", "arm7.csv", "fig1_slow.csv", "fig1_fast.csv", "viapoint3d.csv",
        "pause2d.csv", "noisy/scurve_clean.csv", "noisy/loops_clean.csv", "noisy/hook_clean.csv",
        "noisy/angle_clean.csv", "noisy/spiral_clean.csv"}) {
    const Demonstration demo = read_csv(data_file(name));
    const Primitive automatic = fit(demo);
    const Primitive off = fit(demo, smoothing_off());
    EXPECT_LE(test::relative_difference(off.data().weights, automatic.data().weights), 5e-3)
        << name;
    EXPECT_TRUE(preprocess(demo).warnings.empty()) << name;
  }
}

// The targets of issue 12 on the bundled strokes (data/generate.py) with white noise of 0.5 %
// of L: the default fit's rollout within 0.5 % of L of the clean demonstration (spatial and
// temporal, median; 1 % worst) and weights within 10 % of the clean fit (median); with smoothing
// off it is far worse (which is what the default is for).
TEST(Noise, DefaultFitOfNoisyStrokesFollowsTheCleanOne) {
  std::vector<double> spatial, temporal, weights, spatial_off;
  for (const char* shape : {"scurve", "loops", "hook", "angle", "spiral"}) {
    const Demonstration clean = read_csv(data_file(std::string("noisy/") + shape + "_clean.csv"));
    const Demonstration noisy = read_csv(data_file(std::string("noisy/") + shape + "_noise05.csv"));
    const Primitive reference = fit(clean, smoothing_off());
    const Primitive automatic = fit(noisy);
    const Reproduction r = assess(automatic, clean);
    spatial.push_back(r.spatial_rms / r.length);
    temporal.push_back(r.temporal_rms / r.length);
    weights.push_back(
        test::relative_difference(reference.data().weights, automatic.data().weights));
    const Reproduction off = assess(fit(noisy, smoothing_off()), clean);
    spatial_off.push_back(off.spatial_rms / off.length);
    EXPECT_TRUE(preprocess(noisy).warnings.empty()) << shape;
    EXPECT_FALSE(preprocess(noisy, {0.0, std::nullopt, {}}).warnings.empty()) << shape;
  }
  EXPECT_LE(median(spatial), 5e-3);
  EXPECT_LE(*std::max_element(spatial.begin(), spatial.end()), 1e-2);
  EXPECT_LE(median(temporal), 5e-3);
  EXPECT_LE(*std::max_element(temporal.begin(), temporal.end()), 1e-2);
  EXPECT_LE(median(weights), 0.10);
  EXPECT_GE(median(spatial_off), 4.0 * median(spatial));
  RecordProperty("median_spatial_percent", std::to_string(100 * median(spatial)));
  RecordProperty("median_weights_percent", std::to_string(100 * median(weights)));
}

// The LASA-like shapes of goal_grid.hpp, rest-to-rest in 2 s at 500 Hz, and the bundled strokes.
std::vector<Demonstration> lasa_like_shapes() {
  std::vector<Demonstration> shapes = goal_grid::lasa_like(1001, 2.0);
  for (const char* stroke : {"scurve", "loops", "hook", "angle", "spiral"})
    shapes.push_back(read_csv(data_file(std::string("noisy/") + stroke + "_clean.csv")));
  return shapes;
}

// Issue 24, part 4: with white noise of 0.5 % of L the default fit's shape weights move at most
// 5 % from the clean fit's (median over the shapes, 3 noise seeds each): 4.88 % with the shape
// fit's smoothness penalty (5.32 % without), the rollouts 0.110 % of L. The real LASA
// recordings move far more (scripts/lasa_weights.py: 17.8 %, nearly all of it the last weight
// per DOF); see docs/design.md, "Shape weights under noise".
TEST(Noise, ShapeWeightsAreStableUnderNoise) {
  std::vector<double> weights, paths;
  for (const Demonstration& clean : lasa_like_shapes()) {
    const Primitive reference = fit(clean);
    const double length = reference.length();
    for (const unsigned seed : {1u, 2u, 3u}) {
      const Primitive noisy = fit(test::with_noise(clean, 5e-3 * length, seed));
      const double moved =
          test::relative_difference(reference.data().weights, noisy.data().weights);
      const Reproduction r = assess(noisy, clean);
      weights.push_back(moved);
      paths.push_back(r.spatial_rms / length);
      std::printf("%-12s seed %u: weights moved %.2f %%, spatial %.3f %% of L\n",
                  clean.source.substr(clean.source.find_last_of('/') + 1).c_str(), seed,
                  100.0 * moved, 100.0 * r.spatial_rms / length);
    }
  }
  std::printf("median: weights moved %.2f %%, spatial %.3f %% of L\n", 100.0 * median(weights),
              100.0 * median(paths));
  EXPECT_LE(median(weights), 0.05);
  EXPECT_LE(median(paths), 5e-3);
  RecordProperty("median_weights_percent", std::to_string(100 * median(weights)));
}

// An explicit sigma is honoured as given, 0 turns smoothing off.
TEST(Noise, ExplicitSmoothingIsHonoured) {
  const Demonstration noisy = read_csv(data_file("noisy/loops_noise05.csv"));
  EXPECT_DOUBLE_EQ(preprocess(noisy, {0.02, std::nullopt, {}}).smoothing, 0.02);
  const Preprocessed off = preprocess(noisy, {0.0, std::nullopt, {}});
  EXPECT_EQ(off.smoothing, 0.0);
  EXPECT_EQ(off.demo.positions, noisy.positions);
  const Preprocessed automatic = preprocess(noisy);
  EXPECT_TRUE(automatic.automatic);
  EXPECT_GT(automatic.smoothing, 0.0);
  EXPECT_GT(*automatic.min_arc_step, 1e-3 * automatic.length);
}

TEST(Units, MillisecondsAndMixedRangesAreFlagged) {
  Demonstration demo = read_csv(data_file("curve2d.csv"));
  EXPECT_TRUE(units_warnings(demo, false).empty());
  Demonstration ms = demo;
  ms.time *= 1e3;
  const auto warnings = units_warnings(ms, false);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("milliseconds"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("--time-scale 1e-3"), std::string::npos) << warnings[0];
  Demonstration us = demo;
  us.time *= 1e6;
  EXPECT_NE(units_warnings(us, false).at(0).find("--time-scale 1e-6"), std::string::npos);
  Demonstration mixed = demo;
  mixed.positions.col(1) *= 1000.0;
  const auto mixed_warnings = units_warnings(mixed, false);
  ASSERT_EQ(mixed_warnings.size(), 1u);
  EXPECT_NE(mixed_warnings[0].find("--metric 1,1e-06"), std::string::npos) << mixed_warnings[0];
  EXPECT_TRUE(units_warnings(mixed, true).empty());
  for (const char* name :
       {"arm7.csv", "fig1_slow.csv", "fig1_fast.csv", "viapoint3d.csv", "pause2d.csv"}) {
    EXPECT_TRUE(units_warnings(read_csv(data_file(name)), false).empty()) << name;
  }
}

// A planar symbol in metres (x, y; L ~ 0.25 m) over 3 s at 1 kHz, with z = z_of(x, y, u) and
// white noise of `noise` m on every axis (seed fixed): issue 24's hand-guided recordings.
Demonstration planar_symbol(const std::function<double(double, double, double)>& z_of,
                            double noise) {
  Demonstration demo = test::sample(
      [&](double u) {
        Eigen::VectorXd y(3);
        y[0] = 0.06 * std::sin(2.0 * M_PI * u) + 0.02 * u;
        y[1] = 0.15 * u;
        y[2] = z_of(y[0], y[1], u);
        return y;
      },
      [](double t) { return test::minimum_jerk(t / 3.0); }, 3.0, 1000.0);
  demo.names = {"x", "y", "z"};
  return noise > 0.0 ? test::with_noise(demo, noise, 11) : demo;
}

// Issue 24: one unit (positions in metres of a planar or nearly planar motion, joints in
// radians) is not flagged whatever the ratio of the ranges; a column in other units is.
TEST(Units, OnlyUnitsThatDifferAreFlagged) {
  const auto flat = [](double, double, double) { return 0.3; };
  const auto tilt = [](double x, double y, double) { return 0.3 + 0.004 * x + 0.006 * y; };
  // Hand wobble: 1 mm of slow drift off the plane, smooth, not a tilt.
  const auto wobble = [](double, double, double u) { return 0.3 + 5e-4 * std::sin(3.0 * u); };
  struct Case {
    const char* what;
    Demonstration demo;
  };
  std::vector<Case> one_unit = {{"plane + 50 um noise", planar_symbol(flat, 5e-5)},
                                {"tilted plane, clean", planar_symbol(tilt, 0.0)},
                                {"tilted plane + 10 um noise", planar_symbol(tilt, 1e-5)},
                                {"1 mm wobble + 50 um noise", planar_symbol(wobble, 5e-5)},
                                {"1 mm wobble + 10 um noise", planar_symbol(wobble, 1e-5)}};
  for (const Case& c : one_unit) {
    const Eigen::VectorXd range =
        c.demo.positions.colwise().maxCoeff() - c.demo.positions.colwise().minCoeff();
    ASSERT_GE(range.maxCoeff() / range.minCoeff(), 100.0) << c.what;  // the old rule warned
    EXPECT_TRUE(units_warnings(c.demo, false).empty())
        << c.what << ": " << units_warnings(c.demo, false).at(0);
  }
  const auto scaled = [](Demonstration demo, int column, double factor) {
    demo.positions.col(column) *= factor;
    return demo;
  };
  const Demonstration arm = read_csv(data_file("arm7.csv"));
  std::vector<Case> mixed = {
      {"x in mm, clean", scaled(planar_symbol(tilt, 0.0), 0, 1e3)},
      {"x in mm, 50 um noise", scaled(planar_symbol(flat, 5e-5), 0, 1e3)},
      {"y in mm beside a curve in m", scaled(read_csv(data_file("curve2d.csv")), 1, 1e3)},
      {"joint 4 in degrees", scaled(arm, 3, 180.0 / M_PI)},
      {"joint 1 in degrees, 1e-4 rad noise",
       scaled(test::with_noise(arm, 1e-4, 3), 0, 180.0 / M_PI)}};
  for (const Case& c : mixed) {
    const auto warnings = units_warnings(c.demo, false);
    ASSERT_EQ(warnings.size(), 1u) << c.what;
    EXPECT_NE(warnings[0].find("--metric"), std::string::npos) << c.what << ": " << warnings[0];
    const std::string suggestion = warnings[0].substr(warnings[0].rfind("--metric ") + 9);
    EXPECT_EQ(suggestion.find("e+"), std::string::npos) << c.what << ": no DOF weighed up";
    EXPECT_TRUE(units_warnings(c.demo, true).empty()) << c.what;
  }
  // Joint recordings in radians, clean and noisy.
  EXPECT_TRUE(units_warnings(arm, false).empty());
  EXPECT_TRUE(units_warnings(test::with_noise(arm, 1e-4, 3), false).empty());
}

// A demonstration that hooks back near its start (a loop of radius 0.03 in the first 5 % of
// the path, sampled at 50 Hz): the forward-only windowed search of the first implementation
// reported 1.08 % of L here, more than the temporal error beside it (0.13 %), which a distance
// to the path can never exceed; the true distance is 0.09 % of L.
TEST(Assess, HookBackNearTheStart) {
  const Demonstration demo = test::sample(
      [](double u) {
        Eigen::VectorXd y(2);
        const double hook = std::clamp(u / 0.05, 0.0, 1.0);
        const double line = std::clamp((u - 0.05) / 0.95, 0.0, 1.0);
        y << 0.03 * std::sin(2 * M_PI * hook) + line,
            0.03 * (1 - std::cos(2 * M_PI * hook)) + 0.3 * std::sin(M_PI * line);
        return y;
      },
      [](double t) { return test::minimum_jerk(t / 2.0); }, 2.0, 50.0);
  const Primitive primitive = fit(demo);
  const Reproduction r = assess(primitive, demo);
  EXPECT_LE(r.spatial_rms, 2e-3 * r.length);
  EXPECT_LE(r.spatial_rms, r.temporal_rms);
  // The brute-force distance of every sample to every segment of the rollout agrees.
  RolloutOptions until_arrival;
  until_arrival.stop_within = 1e-4 * r.length;
  const Trajectory run = rollout(primitive, until_arrival);
  double sum = 0.0;
  for (int k = 0; k < demo.samples(); ++k) {
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i + 1 < run.samples(); ++i) {
      const Eigen::RowVectorXd a = run.position.row(i);
      const Eigen::RowVectorXd ab = run.position.row(i + 1) - a;
      const double squared = ab.squaredNorm();
      const double u =
          squared > 0 ? std::clamp((demo.positions.row(k) - a).dot(ab) / squared, 0.0, 1.0) : 0.0;
      best = std::min(best, (a + u * ab - demo.positions.row(k)).norm());
    }
    sum += best * best;
  }
  EXPECT_NEAR(r.spatial_rms, std::sqrt(sum / demo.samples()), 1e-12 * r.length);
}

// Property: the distance to the executed path never exceeds the distance to the executed
// point at the same time, so spatial <= temporal on any demonstration (random smooth 2-D and
// 3-D curves with random timing and random noise, 20 seeds).
TEST(Assess, SpatialNeverExceedsTemporal) {
  for (unsigned seed = 1; seed <= 20; ++seed) {
    std::mt19937 generator(seed);
    std::uniform_real_distribution<double> coefficient(-1.0, 1.0);
    const int dofs = seed % 2 ? 2 : 3;
    Eigen::MatrixXd a(dofs, 4);
    for (int j = 0; j < dofs; ++j) {
      for (int m = 0; m < 4; ++m) a(j, m) = coefficient(generator) / (m + 1);
    }
    const double warp = 0.3 * coefficient(generator);
    const double duration = 1.0 + 0.5 * (coefficient(generator) + 1.0);
    Demonstration demo = test::sample(
        [&](double u) {
          Eigen::VectorXd y(dofs);
          for (int j = 0; j < dofs; ++j) {
            y[j] = 0.0;
            for (int m = 0; m < 4; ++m) y[j] += a(j, m) * std::sin((m + 1) * M_PI * u);
            y[j] += 0.5 * a(j, 0) * u;
          }
          return y;
        },
        [&](double t) {
          const double v = t / duration;
          return test::minimum_jerk(v + warp * v * (1 - v) * (1 - v));
        },
        duration, 500.0);
    if (seed % 3 == 0) demo = test::with_noise(demo, 2e-3, seed);
    FitOptions options;
    options.basis_count = 10 + static_cast<int>(seed);
    const Primitive primitive = fit(demo, options);
    const Reproduction r = assess(primitive, demo);
    EXPECT_LE(r.spatial_rms, r.temporal_rms * (1.0 + 1e-12)) << "seed " << seed;
    EXPECT_GE(r.spatial_rms, 0.0);
  }
}

}  // namespace
}  // namespace aldmp

namespace aldmp {
namespace {

// A one-sample glitch (anywhere: inside, first, second or last sample) is refused naming the
// sample and its value; a turn within one sample (a corner of waypoint-like data), a few
// waypoints and white noise are not spikes.
TEST(Spikes, AGlitchIsRefusedNamingTheSample) {
  const Demonstration clean = test::arc_demo(0.4, 2.5, 2.0, 200.0);
  for (const int at : {57, 0, 1, clean.samples() - 1}) {
    Demonstration glitched = clean;
    glitched.positions(at, 1) = 1e6;
    glitched.names = {"x", "y"};
    glitched.source = "glitch.csv";
    try {
      preprocess(glitched);
      ADD_FAILURE() << "sample " << at << " not refused";
    } catch (const Error& e) {
      const std::string text = e.what();
      EXPECT_NE(text.find("glitch.csv: sample " + std::to_string(at) + " "), std::string::npos)
          << text;
      EXPECT_NE(text.find("y = 1e+06: a spike"), std::string::npos) << text;
    }
  }
  EXPECT_NO_THROW(preprocess(test::with_noise(clean, 5e-3, 3)));
  // A triangle: 20 samples up, 20 down (a reversal within one sample), and five waypoints.
  Demonstration corner;
  corner.time = Eigen::VectorXd::LinSpaced(41, 0.0, 4.0);
  corner.positions.resize(41, 1);
  for (int k = 0; k <= 40; ++k) corner.positions(k, 0) = k <= 20 ? k : 40 - k;
  EXPECT_NO_THROW(preprocess(corner));
  Demonstration waypoints;
  waypoints.time = Eigen::VectorXd::LinSpaced(5, 0.0, 1.0);
  waypoints.positions.resize(5, 1);
  waypoints.positions << 0, 1, 2, 1, 0;
  EXPECT_NO_THROW(preprocess(waypoints));
}

}  // namespace
}  // namespace aldmp

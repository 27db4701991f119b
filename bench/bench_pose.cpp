// Pose benchmarks (issue 15): one PoseStepper tick against one Stepper tick of the same 6-DOF
// chart primitive (what the pose mapping costs), and fit_pose of the bundled pose recording
// (data/pose_curve.csv: 401 samples, N = 30; Arg 0 AL-DMP time-phase, 1 standard DMP).
// Per-tick p50/p99/max: tick_timing.hpp.
#include <string>

#include <benchmark/benchmark.h>

#include "aldmp/aldmp.hpp"
#include "tick_timing.hpp"

namespace {

const aldmp::PoseDemonstration& recording() {
  static const aldmp::PoseDemonstration demo =
      aldmp::read_pose_csv(std::string(ALDMP_DATA_DIR) + "/pose_curve.csv");
  return demo;
}

const aldmp::PosePrimitive& primitive() {
  static const aldmp::PosePrimitive fitted = aldmp::fit_pose(recording(), {});
  return fitted;
}

// Restarted before the path ends, so every tick is on the path (not settled).
void BM_PoseStepperTick(benchmark::State& state) {
  aldmp::PoseStepper stepper(primitive());
  aldmp::PoseSetpoint setpoint;
  stepper.start();
  aldmp::bench::time_ticks(
      state, [&] { return stepper.step(setpoint); },
      [&] {
        if (setpoint.phase < 0.2)
          stepper.start(&primitive().data().start, nullptr, nullptr, nullptr);
      });
}

void BM_ChartStepperTick(benchmark::State& state) {
  const aldmp::Primitive& chart = primitive().chart_primitive();
  aldmp::Stepper stepper(chart);
  aldmp::Setpoint setpoint = stepper.make_setpoint();
  const Eigen::VectorXd rest = Eigen::VectorXd::Zero(6);
  stepper.start(chart.data().start.data(), rest.data(), nullptr);
  aldmp::bench::time_ticks(
      state, [&] { return stepper.step(setpoint); },
      [&] {
        if (setpoint.phase < 0.2) stepper.start(chart.data().start.data(), nullptr, nullptr);
      });
}

void BM_FitPose(benchmark::State& state) {
  aldmp::PoseFitOptions options;
  options.kind = state.range(0) == 1 ? aldmp::Kind::kDmp : aldmp::Kind::kAlDmp;
  for (auto _ : state) benchmark::DoNotOptimize(aldmp::fit_pose(recording(), options));
  state.SetLabel(std::string(aldmp::to_string(options.kind)));
}

}  // namespace

BENCHMARK(BM_PoseStepperTick)->Iterations(200000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ChartStepperTick)->Iterations(200000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FitPose)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();

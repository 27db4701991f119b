// Core benchmarks (issues 2 and 11): one tick of a 7-DOF, N = 50 AL-DMP (ERK and CVODE; Arg 0
// time-phase, 1 arc-phase timing), fitting a 7-DOF, 10 s, 1 kHz demonstration with N = 50 and
// a 2-DOF one of 501 samples with N = 20 (Arg 0 time-phase, 1 arc-phase, 2 standard DMP), and
// the fit's cost over samples x N. Per-tick p50/p99/max come from timing each
// tick with CLOCK_MONOTONIC (overhead ~20 ns, included).
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "aldmp/aldmp.hpp"
#include "tick_timing.hpp"

namespace {

// A 7-DOF rest-to-rest joint motion of `duration` seconds sampled at 1 kHz.
aldmp::Demonstration seven_dof(double duration) {
  const int samples = static_cast<int>(duration * 1000.0) + 1;
  aldmp::Demonstration demo;
  demo.time = Eigen::VectorXd::LinSpaced(samples, 0.0, duration);
  demo.positions.resize(samples, 7);
  for (int k = 0; k < samples; ++k) {
    const double u0 = demo.time[k] / duration;
    const double u = u0 * u0 * u0 * (10 - 15 * u0 + 6 * u0 * u0);
    for (int j = 0; j < 7; ++j) {
      demo.positions(k, j) =
          0.3 * j + (0.5 + 0.1 * j) * u + 0.2 * std::sin(3.0 * u + j) - 0.2 * std::sin(j);
    }
  }
  return demo;
}

// A 2-DOF rest-to-rest curved motion of `samples` samples over 1 s (issue 11's fit target).
aldmp::Demonstration two_dof(int samples) {
  aldmp::Demonstration demo;
  demo.time = Eigen::VectorXd::LinSpaced(samples, 0.0, 1.0);
  demo.positions.resize(samples, 2);
  for (int k = 0; k < samples; ++k) {
    const double u0 = demo.time[k];
    const double u = u0 * u0 * u0 * (10 - 15 * u0 + 6 * u0 * u0);
    demo.positions(k, 0) = 0.8 * u + 0.15 * std::sin(3.0 * u);
    demo.positions(k, 1) = 0.4 * std::sin(3.14159265358979 * u) - 0.2 * u;
  }
  return demo;
}

aldmp::Timing timing_of(int64_t code) {
  return code == 0 ? aldmp::Timing::kTimePhase : aldmp::Timing::kArcPhase;
}

const aldmp::Primitive& primitive_7dof_n50(aldmp::Timing timing) {
  static const aldmp::Primitive time_phase = [] {
    aldmp::FitOptions options;
    options.basis_count = 50;
    options.timing = aldmp::Timing::kTimePhase;
    return aldmp::fit(seven_dof(10.0), options);
  }();
  static const aldmp::Primitive arc_phase = [] {
    aldmp::FitOptions options;
    options.basis_count = 50;
    options.timing = aldmp::Timing::kArcPhase;
    return aldmp::fit(seven_dof(10.0), options);
  }();
  return timing == aldmp::Timing::kTimePhase ? time_phase : arc_phase;
}

void tick(benchmark::State& state, aldmp::Integrator integrator) {
  aldmp::StepperOptions options;
  options.integrator = integrator;
  const aldmp::Primitive& primitive = primitive_7dof_n50(timing_of(state.range(0)));
  aldmp::Stepper stepper(primitive, options);
  aldmp::Setpoint setpoint = stepper.make_setpoint();
  const Eigen::VectorXd rest = Eigen::VectorXd::Zero(7);
  const auto restart = [&] { stepper.start(primitive.data().start.data(), rest.data(), nullptr); };
  restart();
  aldmp::bench::time_ticks(
      state, [&] { return stepper.step(setpoint); },
      [&] {
        if (setpoint.time > 10.5) restart();  // keep it on the path (not idle, not settled)
      });
  state.SetLabel(std::string(aldmp::to_string(primitive.timing())));
}

void BM_Tick7DofN50_Erk(benchmark::State& state) { tick(state, aldmp::Integrator::kErk); }
void BM_Tick7DofN50_Cvode(benchmark::State& state) { tick(state, aldmp::Integrator::kCvode); }

// range(0): 0 AL-DMP time-phase, 1 AL-DMP arc-phase, 2 standard DMP.
void fit_with(benchmark::State& state, const aldmp::Demonstration& demo, int basis) {
  aldmp::FitOptions options;
  options.basis_count = basis;
  options.kind = state.range(0) == 2 ? aldmp::Kind::kDmp : aldmp::Kind::kAlDmp;
  options.timing = timing_of(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(aldmp::fit(demo, options));
  const aldmp::Primitive fitted = aldmp::fit(demo, options);
  state.SetLabel(state.range(0) == 2
                     ? "dmp"
                     : std::string("al-dmp ") + std::string(aldmp::to_string(options.timing)) +
                           ", N_t = " + std::to_string(fitted.timing_basis_count()));
}
void BM_Fit7Dof10sN50(benchmark::State& state) { fit_with(state, seven_dof(10.0), 50); }
void BM_Fit2Dof501N20(benchmark::State& state) { fit_with(state, two_dof(501), 20); }
// Cost against samples x N (issue 11: linear): range(1) samples, range(2) N.
void BM_Fit2DofScaling(benchmark::State& state) {
  fit_with(state, two_dof(static_cast<int>(state.range(1))), static_cast<int>(state.range(2)));
  state.counters["samples_x_N"] = static_cast<double>(state.range(1) * state.range(2));
}

}  // namespace

BENCHMARK(BM_Tick7DofN50_Erk)->Arg(0)->Arg(1)->Iterations(200000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Tick7DofN50_Cvode)->Arg(0)->Arg(1)->Iterations(100000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Fit7Dof10sN50)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Fit2Dof501N20)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Fit2DofScaling)
    ->ArgsProduct({{0}, {1001, 4001, 16001}, {20, 40, 80}})
    ->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();

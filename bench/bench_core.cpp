// Core benchmarks (issue 2): one tick of a 7-DOF, N = 50 AL-DMP (ERK and CVODE), and fitting a
// 7-DOF, 10 s, 1 kHz demonstration with N = 50. Per-tick p50/p99/max come from timing each
// tick with CLOCK_MONOTONIC (overhead ~20 ns, included).
#include <time.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>

#include "aldmp/aldmp.hpp"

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
      demo.positions(k, j) = 0.3 * j + (0.5 + 0.1 * j) * u + 0.2 * std::sin(3.0 * u + j) - 0.2 * std::sin(j);
    }
  }
  return demo;
}

const aldmp::Primitive& primitive_7dof_n50() {
  static const aldmp::Primitive primitive = [] {
    aldmp::FitOptions options;
    options.basis_count = 50;
    return aldmp::fit(seven_dof(10.0), options);
  }();
  return primitive;
}

double now_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return 1e9 * static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec);
}

void tick(benchmark::State& state, aldmp::Integrator integrator) {
  aldmp::StepperOptions options;
  options.integrator = integrator;
  aldmp::Stepper stepper(primitive_7dof_n50(), options);
  aldmp::Setpoint setpoint = stepper.make_setpoint();
  const Eigen::VectorXd rest = Eigen::VectorXd::Zero(7);
  const auto restart = [&] {
    stepper.start(primitive_7dof_n50().data().start.data(), rest.data(), nullptr);
  };
  restart();
  std::vector<double> durations;
  durations.reserve(1 << 20);
  for (auto _ : state) {
    const double begin = now_ns();
    benchmark::DoNotOptimize(stepper.step(setpoint));
    durations.push_back(now_ns() - begin);
    if (setpoint.time > 10.5) restart();  // keep it on the path (not idle, not settled)
  }
  std::sort(durations.begin(), durations.end());
  const auto at = [&](double q) { return durations[static_cast<std::size_t>(q * static_cast<double>(durations.size() - 1))]; };
  state.counters["p50_us"] = at(0.50) / 1e3;
  state.counters["p99_us"] = at(0.99) / 1e3;
  state.counters["max_us"] = durations.back() / 1e3;
}

void BM_Tick7DofN50_Erk(benchmark::State& state) { tick(state, aldmp::Integrator::kErk); }
void BM_Tick7DofN50_Cvode(benchmark::State& state) { tick(state, aldmp::Integrator::kCvode); }

void BM_Fit7Dof10sN50(benchmark::State& state) {
  const aldmp::Demonstration demo = seven_dof(10.0);
  aldmp::FitOptions options;
  options.basis_count = 50;
  options.kind = state.range(0) == 0 ? aldmp::Kind::kAlDmp : aldmp::Kind::kDmp;
  for (auto _ : state) benchmark::DoNotOptimize(aldmp::fit(demo, options));
  state.SetLabel(state.range(0) == 0 ? "al-dmp" : "dmp");
}

}  // namespace

BENCHMARK(BM_Tick7DofN50_Erk)->Iterations(200000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Tick7DofN50_Cvode)->Iterations(100000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Fit7Dof10sN50)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();

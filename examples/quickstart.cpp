// Fit an AL-DMP to a recorded demonstration, save it, and run it one control tick at a time.
// Usage: quickstart DEMO.csv OUT.yaml
#include <cstdio>
#include <exception>

#include <aldmp/aldmp.hpp>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s DEMO.csv OUT.yaml\n", argv[0]);
    return 2;
  }
  try {
    // Offline: fit (paper Section III) and save (atomic YAML, bit-exact round trip).
    const aldmp::Demonstration demo = aldmp::read_csv(argv[1]);
    aldmp::FitOptions options;
    options.basis_count = 30;
    const aldmp::Primitive primitive = aldmp::fit(demo, options);
    aldmp::save_primitive(primitive, argv[2]);

    // Real time: the stepper allocates here, never in step().
    aldmp::Stepper stepper(aldmp::load_primitive(argv[2]));  // 1 kHz, ERK by default
    aldmp::Setpoint setpoint = stepper.make_setpoint();
    const Eigen::VectorXd rest = Eigen::VectorXd::Zero(primitive.dofs());
    stepper.start(primitive.data().start.data(), rest.data(), nullptr);
    while (setpoint.state != aldmp::MotionState::kFinished && setpoint.time < 10.0) {
      if (stepper.step(setpoint) != aldmp::StepResult::kOk) return 1;  // noexcept, no allocation
      // ... send setpoint.position / velocity / acceleration to the robot ...
    }
    std::printf("L = %.4f, T = %.3f s, finished at t = %.3f s, |y - g| = %.2e\n",
                primitive.length(), primitive.duration(), setpoint.time,
                (setpoint.position - primitive.data().goal).norm());
    return 0;
  } catch (const aldmp::Error& e) {
    std::fprintf(stderr, "quickstart: %s\n", e.what());
    return 1;
  }
}

// Fuzz target: the intake of lcmt_robot_state (channel ALDMP_ROBOT_STATE), raw bytes as LCM
// delivers them to CommandIntake::on_robot_state, then one tick of an executive with the robot
// in the loop: whatever the intake lets through must leave every setpoint finite. Seeds:
// tests/fuzz/corpus/robot_state and those make_lcm_seeds writes from the generated types.
#include <cmath>

#include "fuzz_intake.hpp"

namespace {

class CheckingSink final : public aldmp::SetpointSink {
 public:
  void publish(const aldmp::Setpoint& setpoint, const aldmp::SetpointInfo&) noexcept override {
    aldmp::fuzz::require(setpoint.position.allFinite() && setpoint.velocity.allFinite() &&
                             setpoint.acceleration.allFinite(),
                         "a non-finite setpoint after a robot state");
  }
};

aldmp::Executive& robot_executive() {
  static CheckingSink sink;
  static aldmp::Executive instance = [] {
    aldmp::ExecutiveOptions o = aldmp::fuzz::options();
    o.robot.enabled = true;
    o.robot.state_timeout = 10.0;  // every input counts as fresh
    return aldmp::Executive(aldmp::fuzz::primitives(), o, sink);
  }();
  return instance;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static std::int64_t now = 0;
  aldmp::Executive& executive = robot_executive();
  if (now == 0) executive.begin(0, 0);
  aldmp::CommandIntake intake(executive);
  intake.on_robot_state(data, size);
  aldmp::fuzz::require(intake.robot_states_received() + intake.robot_states_rejected() == 1,
                       "a robot state neither taken nor refused");
  now += executive.period_ns();
  executive.tick(now);
  const aldmp::RobotLoopReport report = executive.robot_report();
  for (int j = 0; j < executive.dofs(); ++j) {
    aldmp::fuzz::require(std::abs(report.measured[static_cast<std::size_t>(j)]) <= 1e6,
                         "an unbounded measured position reached the tick");
  }
  return 0;
}

// Fuzz target: the bounded decoder of drake.lcmt_panda_status (aldmp/executive/drake_driver.hpp),
// raw bytes as LCM delivers them from drake-franka-driver's PANDA_STATUS. A refusal must say
// why; an accepted status must hold what the decoder promises (num_joints in
// [1, kMaxCommandDofs], the fields aldmp uses finite and bounded) and agree bit for bit with
// lcm-gen's decoder of the same bytes. Seeds: tests/fuzz/corpus/panda_status and those
// make_lcm_seeds writes from the generated types.
#include "drake/lcmt_panda_status.hpp"
#include "fuzz_drake_status.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using aldmp::fuzz::bounded;
  using aldmp::fuzz::require;
  using aldmp::fuzz::same;
  return aldmp::fuzz::fuzz_status<aldmp::drake_driver::PandaStatus, drake::lcmt_panda_status>(
      data, size, [](const auto& status, const auto& reference) {
        const int n = status.num_joints;
        require(bounded(status.joint_position, n) && bounded(status.joint_velocity, n) &&
                    bounded(status.joint_torque_external, n),
                "a used field not finite or beyond the bound");
        require(same(reference.joint_position, status.joint_position) &&
                    same(reference.joint_position_desired, status.joint_position_desired) &&
                    same(reference.joint_velocity, status.joint_velocity) &&
                    same(reference.joint_velocity_desired, status.joint_velocity_desired) &&
                    same(reference.joint_acceleration_desired, status.joint_acceleration_desired) &&
                    same(reference.joint_torque, status.joint_torque) &&
                    same(reference.joint_torque_desired, status.joint_torque_desired) &&
                    same(reference.joint_torque_external, status.joint_torque_external),
                "an array differs from lcm-gen's decoding");
        require(aldmp::fuzz::same_bits(reference.control_command_success_rate,
                                       status.control_command_success_rate) &&
                    reference.robot_mode == status.robot_mode &&
                    reference.robot_utime == status.robot_utime &&
                    reference.control_mode == status.control_mode,
                "a scalar differs from lcm-gen's decoding");
      });
}

// Fuzz target: the bounded decoder of drake.lcmt_iiwa_status (aldmp/executive/drake_driver.hpp),
// raw bytes as LCM delivers them from drake-iiwa-driver's IIWA_STATUS. A refusal must say why;
// an accepted status must hold what the decoder promises (num_joints in [1, kMaxCommandDofs],
// the fields aldmp uses finite and bounded) and agree bit for bit with lcm-gen's decoder of the
// same bytes (safe to run once the counts are checked). Seeds: tests/fuzz/corpus/iiwa_status and
// those make_lcm_seeds writes from the generated types.
#include "drake/lcmt_iiwa_status.hpp"
#include "fuzz_drake_status.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using aldmp::fuzz::bounded;
  using aldmp::fuzz::require;
  using aldmp::fuzz::same;
  return aldmp::fuzz::fuzz_status<aldmp::drake_driver::IiwaStatus, drake::lcmt_iiwa_status>(
      data, size, [](const auto& status, const auto& reference) {
        const int n = status.num_joints;
        require(bounded(status.joint_position_measured, n) &&
                    bounded(status.joint_velocity_estimated, n) &&
                    bounded(status.joint_position_commanded, n) &&
                    bounded(status.joint_torque_external, n),
                "a used field not finite or beyond the bound");
        require(same(reference.joint_position_measured, status.joint_position_measured) &&
                    same(reference.joint_velocity_estimated, status.joint_velocity_estimated) &&
                    same(reference.joint_position_commanded, status.joint_position_commanded) &&
                    same(reference.joint_position_ipo, status.joint_position_ipo) &&
                    same(reference.joint_torque_measured, status.joint_torque_measured) &&
                    same(reference.joint_torque_commanded, status.joint_torque_commanded) &&
                    same(reference.joint_torque_external, status.joint_torque_external),
                "a field differs from lcm-gen's decoding");
      });
}

// Fuzz target: the intake of lcmt_target_command (channel ALDMP_TARGET), raw bytes as LCM delivers
// them to CommandIntake::on_target. Seeds: tests/fuzz/corpus/target_command and those
// make_lcm_seeds writes from the generated types.
#include "fuzz_intake.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  aldmp::Executive& executive = aldmp::fuzz::executive();
  aldmp::CommandIntake intake(executive);
  intake.on_target(data, size);
  (void)intake.take_rejections();
  aldmp::fuzz::drain_and_check(executive);
  return 0;
}

// Fuzz target: the intake of lcmt_phase_command (channel ALDMP_PHASE), raw bytes as LCM delivers
// them to CommandIntake::on_phase. Seeds: tests/fuzz/corpus/phase_command and those
// make_lcm_seeds writes from the generated types.
#include "fuzz_intake.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  aldmp::Executive& executive = aldmp::fuzz::executive();
  aldmp::CommandIntake intake(executive);
  intake.on_phase(data, size);
  (void)intake.take_rejections();
  aldmp::fuzz::drain_and_check(executive);
  return 0;
}

#pragma once
// The key and session of the signed_command fuzz target and of its seeds (make_lcm_seeds): a
// fixed key (id 1, 32 bytes of 0x5a) and session, so that seeds signed once verify in every run.
// An input is one byte of options, then the message: bit 0 the channel (0 ALDMP_TARGET,
// 1 ALDMP_PHASE), bit 1 auth.require_for_halts.
#include <cstdint>

#include "aldmp/executive/auth.hpp"

namespace aldmp::fuzz {

inline constexpr std::int64_t kFuzzSession = 0x2545f4914f6cdd1d;

inline AuthKey fuzz_key() {
  AuthKey key;
  key.id = 1;
  key.bytes.fill(0x5a);
  return key;
}

inline constexpr std::uint8_t kPhaseChannel = 1;
inline constexpr std::uint8_t kRequireForHalts = 2;

}  // namespace aldmp::fuzz

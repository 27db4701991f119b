// Fuzz target: the authentication of commands (CommandIntake with a key, docs/daemon.md
// "Authenticated commands"): the first byte picks the channel and the policy (fuzz_auth.hpp),
// the rest goes to on_target or on_phase as LCM delivers it. Invariants: every queued command
// that needs a MAC (all but STOP and PAUSE, those too with require_for_halts) verifies under the
// key for the intake's session; the same bytes a second time queue nothing that needs one (a
// replay). Seeds: tests/fuzz/corpus/signed_command and those make_lcm_seeds signs.
#include "fuzz_auth.hpp"
#include "fuzz_intake.hpp"

namespace {

// Commands queued since the last call that needed a MAC under `require_for_halts`.
int drain_authenticated(aldmp::Executive& executive, bool require_for_halts) {
  int count = 0;
  aldmp::Command command;
  std::uint64_t newest_halt = 0, newest_stop = 0;
  (void)executive.inbox().take_halts(newest_halt, newest_stop);
  while (executive.inbox().pop_halt(command)) count += require_for_halts ? 1 : 0;
  while (executive.inbox().pop(command)) ++count;
  return count;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const bool phase = (data[0] & aldmp::fuzz::kPhaseChannel) != 0;
  const bool require_for_halts = (data[0] & aldmp::fuzz::kRequireForHalts) != 0;
  const std::uint8_t* message = data + 1;
  const std::size_t length = size - 1;
  aldmp::Executive& executive = aldmp::fuzz::executive();
  aldmp::CommandIntake intake(executive);
  aldmp::AuthOptions options;
  options.keys = {aldmp::fuzz::fuzz_key()};
  options.require_for_halts = require_for_halts;
  options.session = aldmp::fuzz::kFuzzSession;
  intake.set_authentication(options);
  const auto feed = [&] {
    if (phase) {
      intake.on_phase(message, length);
    } else {
      intake.on_target(message, length);
    }
  };
  feed();
  const int queued = drain_authenticated(executive, require_for_halts);
  if (queued > 0) {
    const aldmp::CommandVerifier verifier({aldmp::fuzz::fuzz_key()});
    aldmp::AuthTrailer trailer;
    aldmp::fuzz::require(verifier.check(message, length, trailer) == aldmp::AuthCheck::kVerified,
                         "a command that needs a MAC was queued without a valid one");
    aldmp::fuzz::require(trailer.session == aldmp::fuzz::kFuzzSession,
                         "a command signed for another session was queued");
  }
  feed();  // a replay
  aldmp::fuzz::require(drain_authenticated(executive, require_for_halts) == 0,
                       "a replayed signed command was queued again");
  (void)intake.take_rejections();
  aldmp::fuzz::drain_and_check(executive);
  return 0;
}

// aldmp_flood: sends rejectable messages to aldmpd's command channels at a fixed rate, for the
// flood test and daemon/scripts/flood.sh. Rotates through malformed counts (-1, 2^30,
// 2^31 - 1), wrong fingerprints, truncated messages, NaN and absurd values, unknown actions and
// primitives, and sequences that are not fresh, from changing senders. None of them may change
// the motion in progress. Prints the number of messages sent.
//   aldmp_flood --lcm-url URL --rate PER_SECOND --seconds S [--target-channel C] [--phase-channel
//   C]
#include <time.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <lcm/lcm.h>

#include "daemon_test_util.hpp"

namespace {

std::int64_t now_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

struct Message {
  bool target = true;
  std::vector<std::uint8_t> bytes;
};

std::vector<Message> hostile_messages() {
  using aldmp::test::RawTarget;
  std::vector<Message> out;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::int32_t huge[] = {-1, 1 << 30, std::numeric_limits<std::int32_t>::max()};
  for (const std::int32_t count : huge) {
    RawTarget start;
    start.num_start = count;
    out.push_back({true, aldmp::test::encode(start)});
    RawTarget goal;
    goal.action = 2;
    goal.primitive = "";
    goal.num_goal = count;
    goal.goal = {0.1, 0.2};
    out.push_back({true, aldmp::test::encode(goal)});
    RawTarget query;
    query.num_query = count;
    out.push_back({true, aldmp::test::encode(query)});
  }
  RawTarget fingerprint;
  fingerprint.wrong_fingerprint = true;
  out.push_back({true, aldmp::test::encode(fingerprint)});
  RawTarget truncated;
  truncated.action = 2;
  truncated.num_goal = 2;
  truncated.goal = {0.1, 0.2};
  truncated.drop_last = 9;
  out.push_back({true, aldmp::test::encode(truncated)});
  RawTarget not_finite;
  not_finite.action = 2;
  not_finite.primitive = "";
  not_finite.num_goal = 2;
  not_finite.goal = {nan, 0.0};
  not_finite.sequence = std::numeric_limits<std::int64_t>::max();
  out.push_back({true, aldmp::test::encode(not_finite)});
  RawTarget far;
  far.action = 2;
  far.primitive = "";
  far.num_goal = 2;
  far.goal = {1e308, -1e308};
  out.push_back({true, aldmp::test::encode(far)});
  RawTarget unknown;
  unknown.primitive = "nothere";
  out.push_back({true, aldmp::test::encode(unknown)});
  RawTarget action;
  action.action = 77;
  out.push_back({true, aldmp::test::encode(action)});
  RawTarget stale;  // sequence 0 is never fresh
  stale.sequence = 0;
  out.push_back({true, aldmp::test::encode(stale)});
  out.push_back({false, aldmp::test::encode_phase(3, 1, 4, 1e308)});  // speed 1e308
  out.push_back({false, aldmp::test::encode_phase(3, 1, 4, 1e6)});    // above the max
  out.push_back({false, aldmp::test::encode_phase(3, 1, 4, nan)});
  out.push_back({false, aldmp::test::encode_phase(3, 1, 5, 1e308)});          // seek far
  out.push_back({false, aldmp::test::encode_phase(3, 1, 99, 0.0)});           // unknown action
  out.push_back({false, aldmp::test::encode_phase(3, 1, 2, 0.0, true)});      // fingerprint
  out.push_back({false, aldmp::test::encode_phase(3, 1, 2, 0.0, false, 3)});  // truncated
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string url;
  double rate = 10000.0;
  double seconds = 10.0;
  std::string target = "ALDMP_TARGET";
  std::string phase = "ALDMP_PHASE";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    const char* value = argv[i + 1];
    if (key == "--lcm-url") {
      url = value;
    } else if (key == "--rate") {
      rate = std::strtod(value, nullptr);
    } else if (key == "--seconds") {
      seconds = std::strtod(value, nullptr);
    } else if (key == "--target-channel") {
      target = value;
    } else if (key == "--phase-channel") {
      phase = value;
    } else {
      std::fprintf(stderr, "aldmp_flood: unknown option %s\n", key.c_str());
      return 2;
    }
  }
  if (!(rate > 0.0 && rate <= 1e6) || !(seconds > 0.0 && seconds <= 3600.0)) {
    std::fprintf(stderr, "aldmp_flood: --rate in (0, 1e6], --seconds in (0, 3600]\n");
    return 2;
  }
  lcm_t* lcm = lcm_create(url.empty() ? nullptr : url.c_str());
  if (lcm == nullptr) {
    std::fprintf(stderr, "aldmp_flood: cannot open LCM at '%s'\n", url.c_str());
    return 1;
  }
  std::vector<Message> messages = hostile_messages();
  const std::int64_t period = static_cast<std::int64_t>(1e9 / rate);
  const std::int64_t begin = now_ns();
  const std::int64_t end = begin + static_cast<std::int64_t>(seconds * 1e9);
  long long sent = 0;
  std::int64_t next = begin;
  while (next < end) {
    Message& m = messages[static_cast<std::size_t>(sent) % messages.size()];
    // Change the sender of each message (bytes 16..23 of both types): many senders at once.
    const std::uint64_t sender = 1000 + static_cast<std::uint64_t>(sent % 997);
    for (int b = 0; b < 8 && m.bytes.size() >= 24; ++b) {
      m.bytes[static_cast<std::size_t>(16 + b)] =
          static_cast<std::uint8_t>(sender >> (8 * (7 - b)));
    }
    lcm_publish(lcm, m.target ? target.c_str() : phase.c_str(), m.bytes.data(),
                static_cast<unsigned>(m.bytes.size()));
    ++sent;
    next += period;
    const std::int64_t wait = next - now_ns();
    if (wait > 0) {
      timespec t{static_cast<time_t>(next / 1'000'000'000),
                 static_cast<long>(next % 1'000'000'000)};
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr);
    }
  }
  lcm_destroy(lcm);
  std::printf("%lld\n", sent);
  return 0;
}

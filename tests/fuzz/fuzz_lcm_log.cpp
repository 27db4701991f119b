// Fuzz target: LCM log files as `aldmp fit` reads them (aldmp::LcmLogReader, then the statuses
// of each channel of a known type through StatusRecording and the rest rule of tools/teach.cpp).
// Bad input may only end in aldmp::Error; what is accepted must be finite with increasing time,
// and a cut must lie within the samples.
#include <map>
#include <string>

#include "aldmp/error.hpp"
#include "aldmp/lcm_log.hpp"
#include "fuzz_target.hpp"
#include "teach.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using aldmp::fuzz::require;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  std::map<std::string, aldmp::cli::StatusRecording> channels;
  try {
    aldmp::LcmLogReader log("fuzz.lcmlog", bytes);
    aldmp::LcmLogEvent event;
    while (log.next(event)) {
      require(event.channel.size() >= 1 &&
                  event.channel.size() <= static_cast<std::size_t>(aldmp::kMaxLcmLogChannel),
              "a channel length out of bounds accepted");
      const auto type = aldmp::cli::status_type(event.data.data(), event.data.size());
      if (!type) continue;
      auto found = channels.find(event.channel);
      if (found == channels.end())
        found = channels.emplace(event.channel, aldmp::cli::StatusRecording(*type, event.channel))
                    .first;
      if (found->second.type() != *type) continue;
      found->second.add(event.data.data(), event.data.size(), "fuzz.lcmlog");
    }
  } catch (const aldmp::Error&) {
    // the expected outcome for bad input
  }
  for (const auto& [name, recording] : channels) {
    const aldmp::Demonstration demo = recording.demonstration(name);
    require(demo.time.allFinite() && demo.positions.allFinite(), "a non-finite sample");
    for (int k = 1; k < demo.samples(); ++k) require(demo.time[k] > demo.time[k - 1], "time");
    if (const auto cut = aldmp::cli::find_motion(demo)) {
      require(cut->begin >= 0 && cut->begin <= cut->first_moving &&
                  cut->first_moving <= cut->last_moving && cut->last_moving <= cut->end &&
                  cut->end < demo.samples(),
              "a cut outside the samples");
    }
  }
  return 0;
}

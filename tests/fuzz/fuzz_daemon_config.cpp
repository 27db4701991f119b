// Fuzz target: the configuration of aldmpd (daemon_config_from_yaml; config/aldmpd.yaml
// documents every key). Parsing only: relative primitive paths resolve against a folder that
// does not exist, nothing is loaded.
#include <cmath>
#include <string>

#include "aldmp/error.hpp"
#include "aldmp/executive/daemon_config.hpp"
#include "fuzz_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const aldmp::DaemonConfig config =
        aldmp::daemon_config_from_yaml(text, "fuzz.yaml", "/nonexistent/aldmp-fuzz");
    aldmp::fuzz::require(std::isfinite(config.status_rate) && config.status_rate > 0.0,
                         "a non-finite or non-positive status rate was accepted");
    aldmp::fuzz::require(std::isfinite(config.executive.rate) && config.executive.rate > 0.0,
                         "a non-finite or non-positive tick rate was accepted");
  } catch (const aldmp::Error&) {
    // the expected outcome for bad input
  }
  return 0;
}

// Fuzz target: demonstration CSV files (read_csv). The input is written to a file of this
// process (read_csv takes a path; in /dev/shm where there is one: truncating a file on a disk
// made a run wait on I/O 20 times longer than it computed) and read twice: with the default
// options and, if that succeeds, taking only its last column with the time in milliseconds.
// What reads is also preprocessed as `aldmp fit` would (units warnings, noise, smoothing).
// Accepted demonstrations must be finite with strictly increasing time and within the bounds of a
// primitive (plausibility.hpp: dofs, positions, duration), what read_csv promises.
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <string>

#include "aldmp/demonstration.hpp"
#include "aldmp/error.hpp"
#include "aldmp/plausibility.hpp"
#include "fuzz_target.hpp"

namespace {

void require_valid(const aldmp::Demonstration& demo) {
  using aldmp::fuzz::require;
  require(demo.samples() >= 3, "fewer than 3 samples accepted");
  require(demo.positions.rows() == demo.time.size(), "rows != time stamps");
  require(demo.dofs() >= 1, "no degree of freedom accepted");
  require(demo.names.empty() || static_cast<int>(demo.names.size()) == demo.dofs(),
          "names != dofs");
  require(demo.time.allFinite() && demo.positions.allFinite(), "a non-finite value accepted");
  for (int k = 1; k < demo.samples(); ++k)
    require(demo.time[k] > demo.time[k - 1], "time not increasing");
  require(demo.dofs() <= aldmp::kMaxDofs, "more than kMaxDofs accepted");
  require(demo.positions.cwiseAbs().maxCoeff() <= aldmp::kMaxPositionMagnitude,
          "a position beyond kMaxPositionMagnitude accepted");
  const double duration = demo.time[demo.samples() - 1] - demo.time[0];
  require(duration >= aldmp::kMinDuration && duration <= aldmp::kMaxDuration,
          "a duration outside [kMinDuration, kMaxDuration] accepted");
}

// The file the input goes to, removed at exit.
struct Scratch {
  std::string path = std::string(::access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp") +
                     "/aldmp-fuzz-csv-" + std::to_string(::getpid()) + ".csv";
  ~Scratch() { ::unlink(path.c_str()); }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const Scratch scratch;
  const std::string& path = scratch.path;
  {
    std::ofstream file(path, std::ios::binary | std::ios::trunc);
    file.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    const aldmp::Demonstration demo = aldmp::read_csv(path);
    require_valid(demo);
    // What `aldmp fit` does next: units warnings and the noise-aware preprocessing.
    aldmp::units_warnings(demo, false);
    const aldmp::Preprocessed pre = aldmp::preprocess(demo);
    aldmp::fuzz::require(pre.demo.positions.allFinite() && std::isfinite(pre.smoothing) &&
                             std::isfinite(pre.length) && pre.noise.allFinite(),
                         "preprocessing returned a non-finite value");
    if (!demo.names.empty()) {
      aldmp::CsvOptions options;
      options.time_scale = 1e-3;
      options.columns = {demo.names.back()};
      const aldmp::Demonstration column = aldmp::read_csv(path, options);
      require_valid(column);
      aldmp::fuzz::require(column.dofs() == 1, "one column asked, another count returned");
    }
  } catch (const aldmp::Error&) {
    // the expected outcome for bad input
  }
  return 0;
}

// Fuzz target: library files (load_library, docs/generalization.md) and the Generalizer built
// on what loads. The input is written as lib.yaml into a scratch folder of this process beside
// a valid primitive p.yaml (fitted in memory at start), so that entries naming p.yaml load and
// the queries and the generalizer are exercised too. Accepted libraries must have finite
// queries; a generalizer that constructs must return a finite primitive at its first query.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/generalize.hpp"
#include "aldmp/primitive_io.hpp"
#include "fuzz_target.hpp"

namespace {

// The scratch folder with p.yaml, removed at exit.
struct Scratch {
  std::string folder = std::string(::access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp") +
                       "/aldmp-fuzz-library-" + std::to_string(::getpid());
  Scratch() {
    std::filesystem::create_directories(folder);
    aldmp::Demonstration demo;
    const int samples = 101;
    demo.time = Eigen::VectorXd::LinSpaced(samples, 0.0, 1.0);
    demo.positions.resize(samples, 2);
    for (int k = 0; k < samples; ++k) {
      const double u = static_cast<double>(k) / (samples - 1);
      const double s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
      demo.positions.row(k) << 0.5 * s, 0.2 * std::sin(3.0 * s);
    }
    aldmp::FitOptions options;
    options.basis_count = 8;
    aldmp::save_primitive(aldmp::fit(demo, options), folder + "/p.yaml");
  }
  ~Scratch() {
    std::error_code ignored;
    std::filesystem::remove_all(folder, ignored);
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const Scratch scratch;
  const std::string path = scratch.folder + "/lib.yaml";
  {
    std::ofstream file(path, std::ios::binary | std::ios::trunc);
    file.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    std::vector<aldmp::LibraryEntry> entries = aldmp::load_library(path);
    aldmp::fuzz::require(!entries.empty(), "an empty library was accepted");
    for (const auto& entry : entries) {
      aldmp::fuzz::require(entry.query.size() > 0 && entry.query.allFinite(),
                           "a non-finite query was accepted");
    }
    const Eigen::VectorXd query = entries.front().query;
    const aldmp::Generalizer generalizer(std::move(entries));
    const aldmp::Primitive primitive = generalizer.generalize(query);
    aldmp::fuzz::require(primitive.data().weights.allFinite(),
                         "a generalized primitive is not finite");
  } catch (const aldmp::Error&) {
    // the expected outcome for bad input
  }
  return 0;
}

// Timing accuracy of the AL-DMP (issue 11) on synthetic demonstrations that are not in the
// repository's data: rest-to-rest minimum-jerk motions on a curved path and a straight line,
// the paper's Fig. 1 warp of the curved one, and the curved one with a 0.3 s dwell
// (tests/support/timing_demos.hpp), 1 kHz, rolled out at 1 kHz with the real-time Stepper.
// With DATA_DIR, the same for the bundled demonstrations at N = 30 (and the standard DMP).
// With --sweep, the automatic timing basis on a wider family (dwells, halts, warps).
// Prints Markdown tables for docs/design.md. Usage: aldmp_timing_accuracy [DATA_DIR | --sweep]
#include <cstdio>
#include <exception>
#include <string>

#include <aldmp/aldmp.hpp>

#include "timing_demos.hpp"

namespace {

void row(const aldmp::Demonstration& demo, const char* name, const aldmp::FitOptions& options,
         const std::string& label) {
  const aldmp::Primitive primitive = aldmp::fit(demo, options);
  const aldmp::Reproduction r = aldmp::assess(primitive, demo);
  std::printf("| %s | %s | %d | %.4f %% | %.5f %% | %.4f %% | %+.1f ms |\n", name, label.c_str(),
              options.basis_count, 100 * r.temporal_rms / r.length, 100 * r.spatial_rms / r.length,
              100 * r.goal_error / r.length, 1e3 * r.duration_error);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    if (argc == 2 && std::string(argv[1]) == "--sweep") {
      // The automatic timing basis on the wider family, N = 30 (and N_t = N for comparison).
      std::printf(
          "| demonstration | N_t | temporal RMS / L | spatial RMS / L | arrival - demo arrival | "
          "fixed N_t = 30: temporal, arrival |\n");
      std::printf("|---|---|---|---|---|---|\n");
      for (const aldmp::Demonstration& demo : aldmp::timing_demos::sweep()) {
        aldmp::FitOptions options;
        const aldmp::Primitive primitive = aldmp::fit(demo, options);
        const aldmp::Reproduction r = aldmp::assess(primitive, demo);
        options.timing_basis_count = options.basis_count;
        const aldmp::Primitive fixed = aldmp::fit(demo, options);
        const aldmp::Reproduction f = aldmp::assess(fixed, demo);
        std::printf("| %s | %d | %.4f %% | %.5f %% | %+.1f ms | %.4f %%, %+.1f ms |\n",
                    demo.source.c_str(), primitive.timing_basis_count(),
                    100 * r.temporal_rms / r.length, 100 * r.spatial_rms / r.length,
                    1e3 * r.duration_error, 100 * f.temporal_rms / f.length,
                    1e3 * f.duration_error);
      }
      return 0;
    }
    if (argc == 2) {
      std::printf(
          "| demonstration | fit | N | temporal RMS / L | spatial RMS / L | path-end error / L | "
          "arrival - demo arrival |\n");
      std::printf("|---|---|---|---|---|---|---|\n");
      for (const char* name :
           {"curve2d", "arm7", "fig1_slow", "fig1_fast", "viapoint3d", "pause2d"}) {
        const aldmp::Demonstration demo =
            aldmp::read_csv(std::string(argv[1]) + "/" + name + ".csv");
        for (aldmp::Timing timing : {aldmp::Timing::kTimePhase, aldmp::Timing::kArcPhase}) {
          aldmp::FitOptions options;
          options.timing = timing;
          row(demo, name, options, std::string("al-dmp ") + std::string(aldmp::to_string(timing)));
        }
        aldmp::FitOptions dmp;
        dmp.kind = aldmp::Kind::kDmp;
        row(demo, name, dmp, "dmp");
      }
      return 0;
    }
    std::printf(
        "| demonstration | timing | N | temporal RMS / L | spatial RMS / L | arrival - demo "
        "arrival |\n");
    std::printf("|---|---|---|---|---|---|\n");
    for (const aldmp::Demonstration& demo : aldmp::timing_demos::all()) {
      for (aldmp::Timing timing : {aldmp::Timing::kTimePhase, aldmp::Timing::kArcPhase}) {
        for (int n : {20, 30, 50}) {
          aldmp::FitOptions options;
          options.basis_count = n;
          options.timing = timing;
          const aldmp::Primitive primitive = aldmp::fit(demo, options);
          const aldmp::Reproduction r = aldmp::assess(primitive, demo);
          std::printf("| %s | %s | %d | %.4f %% | %.5f %% | %+.1f ms |\n", demo.source.c_str(),
                      std::string(aldmp::to_string(timing)).c_str(), n,
                      100 * r.temporal_rms / r.length, 100 * r.spatial_rms / r.length,
                      1e3 * r.duration_error);
        }
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "timing_accuracy: %s\n", e.what());
    return 1;
  }
  return 0;
}

// Prints how well AL-DMPs and standard DMPs (N = 30, 1 kHz rollouts) reproduce the bundled
// demonstrations, and the Fig. 1 speed-invariance numbers. Used for docs/design.md.
// Usage: reproduction_report DATA_DIR
#include <cstdio>
#include <exception>
#include <string>

#include <aldmp/aldmp.hpp>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DATA_DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  try {
    std::printf(
        "| demonstration | kind | L | temporal RMS / L | spatial RMS / L | path-end error / L | "
        "arrival - demo arrival |\n");
    std::printf("|---|---|---|---|---|---|---|\n");
    for (const char* name :
         {"curve2d", "arm7", "fig1_slow", "fig1_fast", "viapoint3d", "pause2d"}) {
      const aldmp::Demonstration demo = aldmp::read_csv(dir + "/" + name + ".csv");
      for (aldmp::Kind kind : {aldmp::Kind::kAlDmp, aldmp::Kind::kDmp}) {
        aldmp::FitOptions options;
        options.kind = kind;
        const aldmp::Primitive primitive = aldmp::fit(demo, options);
        const aldmp::Reproduction r = aldmp::assess(primitive, demo);
        std::printf("| %s | %s | %.4f | %.3f %% | %.4f %% | %.4f %% | %+.1f ms (%+.2f %% of T) |\n",
                    name, std::string(aldmp::to_string(kind)).c_str(), r.length,
                    100 * r.temporal_rms / r.length, 100 * r.spatial_rms / r.length,
                    100 * r.goal_error / r.length, 1e3 * r.duration_error,
                    100 * r.duration_error / primitive.duration());
      }
    }
    const aldmp::Demonstration slow = aldmp::read_csv(dir + "/fig1_slow.csv");
    const aldmp::Demonstration fast = aldmp::read_csv(dir + "/fig1_fast.csv");
    for (aldmp::Kind kind : {aldmp::Kind::kAlDmp, aldmp::Kind::kDmp}) {
      aldmp::FitOptions options;
      options.kind = kind;
      const Eigen::MatrixXd a = aldmp::fit(slow, options).data().weights;
      const Eigen::MatrixXd b = aldmp::fit(fast, options).data().weights;
      std::printf("Fig. 1 %s: |w_slow - w_fast| / |w_slow| = %.3f %%\n",
                  std::string(aldmp::to_string(kind)).c_str(), 100 * (a - b).norm() / a.norm());
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reproduction_report: %s\n", e.what());
    return 1;
  }
}

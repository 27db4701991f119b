// Hand-guided-like recordings (issue 24; tests/support/handguided_demos.hpp): rests at both
// ends, pauses mid-path, jitter and drift at rest, tremor in motion. Each recording is fitted as
// `aldmp fit rec.csv -o rec.yaml` does (preprocess(), then fit() of the prepared demonstration)
// as an AL-DMP and as a standard DMP, rolled out at 1 kHz, and measured against the noise-free
// motion from the start of the fitted demonstration (a trimmed leading rest is not replayed) to
// the end of the recording: temporal and spatial RMS in % of L, the time after the recorded
// motion's end at which the rollout is within 1 mm of the recorded goal for good, and the
// largest growth of the distance to the goal after s = L. Prints a Markdown table for
// docs/reproduction.md; --wide: the wider family (seeds 11-30) instead; --csv DIR also writes
// the recordings as DIR/<name>.csv. Usage: aldmp_handguided [--wide] [--csv DIR]
#include <cstdio>
#include <exception>
#include <string>

#include <aldmp/aldmp.hpp>

#include "handguided_demos.hpp"

namespace {

struct Measured {
  double temporal = 0.0;  // % of L
  double spatial = 0.0;   // % of L
  double arrival = 0.0;   // [ms] after the recorded motion's end, within 1 mm for good
  double growth = 0.0;    // [um] largest increase of |y - g| after s = L (AL-DMP)
  bool never = false;     // not within 1 mm by the end of the rollout (T + 3 s)
  double trimmed_lead = 0.0;
  double trimmed_trail = 0.0;
};

Measured measure(const aldmp::handguided::Recording& rec, aldmp::Kind kind) {
  aldmp::FitOptions options;
  options.kind = kind;
  const aldmp::Preprocessed pre = aldmp::preprocess(rec.recording, {});
  options.smoothing = 0.0;
  options.min_arc_step = pre.min_arc_step;
  const aldmp::Primitive primitive = aldmp::fit(pre.demo, options);
  const double t0 = pre.demo.time[0];
  Measured m;
  m.trimmed_lead = pre.leading_rest;
  m.trimmed_trail = pre.trailing_rest;
  // The truth from t0 on, as the demonstration assess() compares with.
  const int first = static_cast<int>(std::lround(t0 * 1000.0));
  const int count = rec.truth.samples() - first;
  aldmp::Demonstration truth;
  truth.time = rec.truth.time.tail(count);
  truth.positions = rec.truth.positions.bottomRows(count);
  const aldmp::Reproduction r = aldmp::assess(primitive, truth);
  m.temporal = 100.0 * r.temporal_rms / rec.length;
  m.spatial = 100.0 * r.spatial_rms / rec.length;
  aldmp::RolloutOptions rollout;
  rollout.max_time = rec.truth.time[rec.truth.samples() - 1] - t0 + 3.0;
  const aldmp::Trajectory run = aldmp::rollout(primitive, rollout);
  double last_outside = 0.0;
  double smallest = 1e300;
  for (int i = 0; i < run.samples(); ++i) {
    const double distance = (run.position.row(i).transpose() - rec.goal).norm();
    if (distance > 1e-3) last_outside = run.time[i];
    if (run.time[i] >= run.path_end_time) {  // to the primitive's goal, where it settles
      const double to_goal = (run.position.row(i).transpose() - primitive.data().goal).norm();
      m.growth = std::max(m.growth, to_goal - smallest);
      smallest = std::min(smallest, to_goal);
    }
  }
  m.growth *= 1e6;
  m.arrival = 1e3 * (t0 + last_outside - rec.motion_end);
  m.never = last_outside >= run.time[run.samples() - 1];
  return m;
}

std::string late(const Measured& m) {
  if (m.never) return "not by the rollout's end";
  char text[32];
  std::snprintf(text, sizeof text, "%+.0f ms", m.arrival);
  return text;
}

// DIR/<name>.csv (t, x, y, z) of each recording, for `aldmp fit` (--csv DIR).
void write_csv(const aldmp::Demonstration& demo, const std::string& dir) {
  const std::string path = dir + "/" + demo.source + ".csv";
  std::FILE* file = std::fopen(path.c_str(), "w");
  if (file == nullptr) throw aldmp::Error(path + ": cannot write");
  std::fprintf(file, "t,x,y,z\n");
  for (int k = 0; k < demo.samples(); ++k) {
    std::fprintf(file, "%.4f,%.9f,%.9f,%.9f\n", demo.time[k], demo.positions(k, 0),
                 demo.positions(k, 1), demo.positions(k, 2));
  }
  std::fclose(file);
}

}  // namespace

int main(int argc, char** argv) {
  std::string csv_dir;
  bool wide = false;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--csv" && a + 1 < argc) {
      csv_dir = argv[++a];
    } else if (arg == "--wide") {
      wide = true;
    } else {
      std::fprintf(stderr, "usage: aldmp_handguided [--wide] [--csv DIR]\n");
      return 2;
    }
  }
  try {
    std::printf(
        "| recording | T | L | rests (lead, trail, pauses) | trimmed (lead, trail) | AL-DMP "
        "temporal | DMP temporal | AL-DMP spatial | DMP spatial | AL-DMP within 1 mm | DMP within "
        "1 mm | growth after s = L |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const auto& c : wide ? aldmp::handguided::wide_family() : aldmp::handguided::family()) {
      const aldmp::handguided::Recording rec =
          aldmp::handguided::recording(c.seed, c.shape, c.motion);
      if (!csv_dir.empty()) write_csv(rec.recording, csv_dir);
      const Measured al = measure(rec, aldmp::Kind::kAlDmp);
      const Measured dmp = measure(rec, aldmp::Kind::kDmp);
      std::string pauses;
      char text[32];
      for (double p : rec.pauses) {
        std::snprintf(text, sizeof text, "%s%.2f", pauses.empty() ? "" : "+", p);
        pauses += text;
      }
      const double duration = rec.recording.time[rec.recording.samples() - 1];
      std::printf(
          "| %s | %.1f s | %.3f m | %.2f, %.2f, %s s | %.2f, %.2f s | %.3f %% | %.3f %% | %.3f %% "
          "| %.3f %% | %s | %s | %.1f um |\n",
          rec.recording.source.c_str(), duration, rec.length, rec.motion_start,
          duration - rec.motion_end, pauses.empty() ? "none" : pauses.c_str(), al.trimmed_lead,
          al.trimmed_trail, al.temporal, dmp.temporal, al.spatial, dmp.spatial, late(al).c_str(),
          late(dmp).c_str(), al.growth);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "aldmp_handguided: %s\n", e.what());
    return 1;
  }
  return 0;
}

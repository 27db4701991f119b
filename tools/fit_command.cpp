// aldmp fit: demonstrations (CSV) to primitive files (YAML), one file or a batch in parallel.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "aldmp/envelope.hpp"
#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/lcm_log.hpp"
#include "aldmp/pose_io.hpp"
#include "aldmp/primitive_io.hpp"
#include "aldmp/rollout.hpp"
#include "cli_common.hpp"
#include "commands.hpp"
#include "pose_commands.hpp"
#if defined(ALDMP_HAVE_LCM_CLIENT)
#include "teach.hpp"
#endif

namespace aldmp::cli {
namespace {

constexpr double kAssessSamplesPerDuration = 1e5;

struct FitJob {
  std::string input;
  std::string output;
};

struct FitOutcome {
  bool ok = false;
  std::string summary;                // the one-line summary, or the error message
  std::vector<std::string> warnings;  // units and noise warnings (printed to stderr)
  std::optional<Reproduction> reproduction;
};

struct FitSettings {
  FitOptions fit;
  CsvOptions csv;
  bool assess = false;
  // Poses: the pose fit with these options instead of `fit` and `csv`, for every input
  // (--pose) or for those whose header has the pose columns (pose_detect).
  std::optional<PoseFitOptions> pose;
  bool pose_detect = false;
  const Arguments* args = nullptr;  // for the pose CSV options
  // Batch mode: files go through one AtomicFileBatch (one flush for all, not an fsync each).
  AtomicFileBatch* batch = nullptr;
  // LCM log inputs (docs/cli.md, "Teach and repeat"): --channel, --from, --to.
  std::string channel;
  std::optional<double> from, to;
};

void append(std::vector<std::string>& to, const std::vector<std::string>& more) {
  to.insert(to.end(), more.begin(), more.end());
}

std::string percent_of(double value, double length) {
  return length > 0.0 ? short_number(100.0 * value / length, 3) + "% of L" : "L = 0";
}

// "smoothing auto: sigma 31 ms, delta 0.0047 L, noise 0.7% of L" for the summary line.
std::string preprocessing_summary(const Preprocessed& pre, double length) {
  std::string text =
      std::string("smoothing ") + (pre.automatic ? "auto: " : "") + "sigma " +
      (pre.smoothing > 0.0 ? short_number(1e3 * pre.smoothing, 3) + " ms" : std::string("0 (off)"));
  if (pre.min_arc_step) text += ", delta " + short_number(*pre.min_arc_step / length, 2) + " L";
  if (pre.noise_at_rest_norm != pre.noise_in_motion_norm) {
    text += ", noise at rest " + percent_of(pre.noise_at_rest_norm, length) + ", in motion " +
            percent_of(pre.noise_in_motion_norm, length);
  } else {
    text += ", noise " + percent_of(pre.noise_norm, length);
  }
  if (pre.leading_rest > 0.0 || pre.trailing_rest > 0.0) {
    text += "; rests trimmed: " + short_number(pre.leading_rest, 3) + " s at the start, " +
            short_number(pre.trailing_rest, 3) + " s at the end";
  }
  if (pre.pauses > 0) text += "; " + std::to_string(pre.pauses) + " pause(s) held";
  return text;
}

// The input's samples that the preprocessing kept: all but the trimmed rests.
Demonstration kept_samples(const Demonstration& demo, const Preprocessed& pre) {
  const int count = pre.demo.samples();
  if (pre.first_sample == 0 && count == demo.samples()) return demo;
  Demonstration kept = demo;
  kept.time = demo.time.segment(pre.first_sample, count);
  kept.positions = demo.positions.middleRows(pre.first_sample, count);
  return kept;
}

FitOutcome fit_pose_one(const FitJob& job, const FitSettings& settings) {
  const PoseDemonstration demo = read_pose_input(job.input, *settings.args);
  PoseFitOptions options = *settings.pose;
  if (options.name.empty()) options.name = file_stem(job.input);
  const PosePrimitive primitive = fit_pose(demo, options);
  check_plausible(primitive.chart_primitive(), job.input);  // what loading refuses, refused here
  FitOutcome outcome;
  outcome.warnings = demo.warnings;
  std::string summary =
      job.input + " -> " + job.output + ": pose " + std::string(to_string(primitive.kind())) +
      ", " + std::to_string(demo.samples()) +
      " samples, N = " + std::to_string(primitive.basis_count()) +
      (primitive.kind() == Kind::kAlDmp ? ", L = " + short_number(primitive.length()) + " (rho " +
                                              short_number(primitive.angular_scale()) + " per rad)"
                                        : std::string()) +
      ", T = " + short_number(primitive.duration()) + " s";
  if (settings.assess) {
    PoseRolloutOptions rollout;
    rollout.stepper.stepper.period =
        std::max(rollout.stepper.stepper.period, primitive.duration() / kAssessSamplesPerDuration);
    const PoseReproduction r = assess_pose(primitive, demo, rollout);
    constexpr double kDegrees = 180.0 / M_PI;
    const auto of_path = [&](double error) {
      return r.position_path_length > 0.0
                 ? short_number(100.0 * error / r.position_path_length, 3) + "%"
                 : short_number(error, 3);
    };
    summary += ", path " + short_number(r.position_path_length, 4) + " long, turning " +
               short_number(r.rotation_angle * kDegrees, 4) + " deg; RMS error spatial " +
               of_path(r.position_spatial_rms) + " of the path length and " +
               short_number(r.angle_spatial_rms * kDegrees, 3) + " deg, temporal " +
               of_path(r.position_temporal_rms) + " and " +
               short_number(r.angle_temporal_rms * kDegrees, 3) + " deg";
  }
  if (settings.batch != nullptr) {
    settings.batch->add(job.output, to_yaml(primitive));
  } else {
    save_pose_primitive(primitive, job.output);
  }
  outcome.ok = true;
  outcome.summary = std::move(summary);
  return outcome;
}

// The demonstration of a CSV file, or of an LCM log of a robot driver's statuses (found by its
// content: the sync word of an event); `origin` gets what was taken from a log.
Demonstration read_demonstration(const std::string& input, const FitSettings& settings,
                                 std::string& origin) {
  if (!is_lcm_log(input)) {
    if (!settings.channel.empty() || settings.from || settings.to) {
      throw Error(input + ": --channel, --from and --to are for LCM logs; this is not one (a CSV " +
                  "is read as it is)");
    }
    return read_csv(input, settings.csv);
  }
  if (settings.csv.time_column != 0 || settings.csv.time_scale != 1.0) {
    throw Error(input + ": an LCM log: its time is the statuses' utime (--time-column and " +
                "--time-scale are for CSV)");
  }
#if defined(ALDMP_HAVE_LCM_CLIENT)
  LogInput log;
  log.channel = settings.channel;
  log.from = settings.from;
  log.to = settings.to;
  log.columns = settings.csv.columns;
  Demonstration demo = read_status_log(input, log, origin);
  validate(demo);
  return demo;
#else
  (void)origin;
  throw Error(input + ": an LCM log, and this aldmp was built without LCM (ALDMP_BUILD_LCM)");
#endif
}

FitOutcome fit_one(const FitJob& job, const FitSettings& settings) {
  if (settings.pose && (!settings.pose_detect || has_pose_columns(job.input)) &&
      !is_lcm_log(job.input)) {
    return fit_pose_one(job, settings);
  }
  std::string origin;
  const Demonstration demo = read_demonstration(job.input, settings, origin);
  check_bounds(demo);  // read_csv() did for a CSV; a log's statuses are checked here
  FitOptions options = settings.fit;
  if (options.name.empty()) options.name = file_stem(job.input);
  FitOutcome outcome;
  outcome.warnings = units_warnings(demo, options.metric.size() > 0);
  // The preprocessing once, here, so that the summary can say what it chose; the fit then takes
  // the prepared demonstration as it is.
  Preprocessed pre = preprocess(
      demo, {options.smoothing, options.min_arc_step, options.metric, options.keep_start_delay});
  append(outcome.warnings, pre.warnings);
  options.smoothing = 0.0;
  options.min_arc_step = pre.min_arc_step;
  const Primitive primitive = fit(pre.demo, options);
  // L as the primitive defines it (in the metric) for an AL-DMP; the polyline length for a DMP.
  const double length =
      primitive.kind() == Kind::kAlDmp ? primitive.length() : polyline_length(demo);
  std::string summary =
      (origin.empty() ? std::string() : origin + "\n") + job.input + " -> " + job.output + ": " +
      std::string(to_string(primitive.kind())) + ", " + std::to_string(demo.samples()) +
      " samples, " + std::to_string(demo.dofs()) +
      " dofs, N = " + std::to_string(primitive.basis_count()) +
      (primitive.kind() == Kind::kAlDmp && primitive.timing() == Timing::kTimePhase
           ? ", N_t = " + std::to_string(primitive.timing_basis_count())
           : std::string()) +
      ", L = " + short_number(length) + ", T = " + short_number(primitive.duration()) + " s, " +
      preprocessing_summary(pre, length);
  // What loading refuses (aldmp inspect, aldmpd: the motion's bounds of plausibility.hpp) is
  // refused here, before the file is written and before the assessment's rollout.
  check_plausible(primitive, job.input);
  if (settings.assess) {
    // At 1 kHz, or coarser for a long demonstration (at most kAssessSamplesPerDuration samples
    // per T): a recording in ms read as seconds (T = 2000 s) would otherwise take 13 s here.
    RolloutOptions rollout;
    rollout.stepper.period =
        std::max(rollout.stepper.period, primitive.duration() / kAssessSamplesPerDuration);
    // Against the samples the fit kept (trimmed rests are not part of the motion).
    const Reproduction r = assess(primitive, kept_samples(demo, pre), rollout);
    summary += ", RMS error spatial " + short_number(r.spatial_rms, 3) + " (" +
               percent_of(r.spatial_rms, length) + "), temporal " +
               short_number(r.temporal_rms, 3) + " (" + percent_of(r.temporal_rms, length) + ")";
    if (rollout.stepper.period > 1e-3) {
      summary += " (rollout at " + short_number(1.0 / rollout.stepper.period, 3) + " Hz)";
    }
    outcome.reproduction = r;
  }
  // Last: a failure above leaves no file.
  if (settings.batch != nullptr) {
    settings.batch->add(job.output, to_yaml(primitive));
  } else {
    save_primitive(primitive, job.output);
  }
  outcome.ok = true;
  outcome.summary = std::move(summary);
  return outcome;
}

// Library messages name the file they are about; add the input's name where one does not.
std::string with_input(const std::string& input, const std::string& message) {
  return message.find(input) == std::string::npos ? input + ": " + message : message;
}

FitOutcome fit_guarded(const FitJob& job, const FitSettings& settings) {
  // Workers cannot let exceptions escape their thread; every file's failure is reported.
  try {
    return fit_one(job, settings);
  } catch (const std::exception& e) {
    FitOutcome failed;
    failed.summary = with_input(job.input, e.what());
    return failed;
  }
}

class ProgressBar {
 public:
  explicit ProgressBar(int total) : total_(total) {}
  void draw(int done, int failed) const {
    constexpr int kWidth = 40;
    const int filled = total_ > 0 ? done * kWidth / total_ : kWidth;
    std::string line = "\r[" + std::string(filled, '#') + std::string(kWidth - filled, '.') + "] " +
                       std::to_string(done) + "/" + std::to_string(total_);
    if (failed > 0) line += ", " + std::to_string(failed) + " failed";
    std::fputs(line.c_str(), stderr);
    std::fflush(stderr);
  }
  static void clear() {
    std::fputs("\r\033[K", stderr);
    std::fflush(stderr);
  }

 private:
  int total_;
};

std::vector<FitOutcome> run_jobs(const std::vector<FitJob>& jobs, const FitSettings& settings,
                                 int threads, bool progress) {
  std::vector<FitOutcome> outcomes(jobs.size());
  if (threads <= 1 && !progress) {
    for (std::size_t i = 0; i < jobs.size(); ++i) outcomes[i] = fit_guarded(jobs[i], settings);
    return outcomes;
  }
  std::atomic<std::size_t> next{0};
  std::mutex mutex;
  std::condition_variable finished;
  int done = 0;
  int failed = 0;
  const auto work = [&] {
    for (std::size_t i = next++; i < jobs.size(); i = next++) {
      FitOutcome outcome = fit_guarded(jobs[i], settings);
      const std::lock_guard<std::mutex> lock(mutex);
      ++done;
      failed += outcome.ok ? 0 : 1;
      outcomes[i] = std::move(outcome);
      if (done == static_cast<int>(jobs.size())) finished.notify_one();
    }
  };
  std::vector<std::thread> workers;
  const int count = std::max(1, std::min<int>(threads, static_cast<int>(jobs.size())));
  workers.reserve(static_cast<std::size_t>(count));
  for (int w = 0; w < count; ++w) workers.emplace_back(work);
  if (progress) {
    const ProgressBar bar(static_cast<int>(jobs.size()));
    std::unique_lock<std::mutex> lock(mutex);
    while (done < static_cast<int>(jobs.size())) {  // redrawn ten times a second
      bar.draw(done, failed);
      finished.wait_for(lock, std::chrono::milliseconds(100));
    }
    lock.unlock();
    ProgressBar::clear();
  }
  for (auto& worker : workers) worker.join();
  return outcomes;
}

// The fit options from the command line (the pose fit starts from them too); a bad value is a
// UsageError naming its option.
FitOptions fit_options_from(const Arguments& args, bool batch) {
  FitOptions fit;
  if (const auto kind = args.text("--kind")) {
    const auto parsed = parse_kind(*kind);
    if (!parsed) throw UsageError("option --kind: '" + *kind + "' is not al-dmp or dmp");
    fit.kind = *parsed;
  }
  if (const auto basis = args.integer("--basis", 2, bounds::kMaxBasis)) fit.basis_count = *basis;
  using Range = Arguments::Range;
  const auto gain = [&](const char* name, double maximum) {
    const auto value = args.real(name, Range::kPositive);
    if (value && *value > maximum) {
      throw UsageError(std::string("option ") + name + ": must be in (0, " + short_number(maximum) +
                       "], got '" + *args.text(name) + "'");
    }
    return value;
  };
  if (const auto value = gain("--alpha-z", bounds::kMaxGain)) fit.gains.alpha_z = *value;
  if (const auto value = gain("--beta-z", bounds::kMaxGain)) fit.gains.beta_z = *value;
  if (const auto value = gain("--alpha-x", bounds::kMaxPhaseGain)) fit.gains.alpha_x = *value;
  if (const auto value = args.real("--min-arc-step", Range::kPositive)) fit.min_arc_step = *value;
  if (const auto scaling = args.text("--scaling")) {
    const auto parsed = parse_scaling(*scaling);
    if (!parsed) {
      throw UsageError("option --scaling: '" + *scaling +
                       "' is not fixed, goal-offset or similarity");
    }
    fit.scaling = *parsed;
  }
  if (const auto timing = args.text("--timing")) {
    const auto parsed = parse_timing(*timing);
    if (!parsed)
      throw UsageError("option --timing: '" + *timing + "' is not time-phase or arc-phase");
    fit.timing = *parsed;
  }
  if (args.text("--timing-basis") && args.text("--timing-basis") != "auto") {
    if (const auto count = args.integer("--timing-basis", 2, bounds::kMaxBasis))
      fit.timing_basis_count = *count;
  }
  if (args.text("--smooth") != "auto") {
    if (const auto sigma = args.bounded("--smooth", 0.0, bounds::kMaxSmoothing))
      fit.smoothing = *sigma;
  }
  if (const auto metric = args.reals("--metric")) fit.metric = *metric;
  fit.keep_start_delay = args.has("--keep-start-delay");
  if (const auto name = args.text("--name")) {
    if (batch) throw UsageError("option --name needs a single input (names default to the stems)");
    fit.name = *name;
  }
  return fit;
}

// The pose fit, forced (--pose) or detected per input, and the options that exclude it.
void add_pose_settings(const Arguments& args, FitSettings& settings) {
  using Range = Arguments::Range;
  // --pose, or detected per input unless an option says joint space.
  const bool pose_forced = args.has("--pose");
  const bool pose_detect = !pose_forced && !args.has("--columns") && !args.has("--metric") &&
                           !args.has("--scaling") && !args.has("--time-column");
  const bool all_poses =
      std::all_of(args.positional().begin(), args.positional().end(), has_pose_columns);
  if (!pose_forced && !args.has("--columns") && all_poses) {
    for (const char* joint_only : {"--scaling", "--metric", "--time-column"}) {
      if (args.has(joint_only)) {
        throw UsageError(std::string("option ") + joint_only +
                         ": not for pose recordings (t,x,y,z,qw,qx,qy,qz); give --columns to fit "
                         "columns as joint values");
      }
    }
  }
  if (pose_forced || pose_detect) {
    for (const char* joint_only : {"--scaling", "--metric"}) {
      if (args.has(joint_only))
        throw UsageError(std::string("option ") + joint_only + ": not for poses (--pose)");
    }
    PoseFitOptions pose;
    const Timing pose_default = pose.timing;
    copy_shared_fit_options(settings.fit, pose);
    if (!args.has("--timing")) pose.timing = pose_default;
    if (const auto rho = args.real("--angular-scale", Range::kPositive)) pose.angular_scale = *rho;
    settings.pose = pose;
    settings.pose_detect = pose_detect;
    settings.args = &args;
  }
  if (args.has("--angular-scale") && !pose_forced && !(pose_detect && all_poses)) {
    throw UsageError(
        "option --angular-scale: only for poses (--pose, or CSV columns t,x,y,z,qw,qx,qy,qz)");
  }
}

FitSettings settings_from(const Arguments& args, bool batch) {
  FitSettings settings;
  settings.fit = fit_options_from(args, batch);
  settings.csv = csv_options(args);
  if (args.has("--assess") && args.has("--no-assess")) {
    throw UsageError("options --assess and --no-assess exclude each other");
  }
  settings.assess = args.has("--assess") || (!batch && !args.has("--no-assess"));
  settings.channel = args.text("--channel").value_or("");
  settings.from = args.bounded("--from", 0.0, bounds::kMaxTime);
  settings.to = args.bounded("--to", 0.0, bounds::kMaxTime);
  if (settings.from && settings.to && !(*settings.from < *settings.to)) {
    throw UsageError("options --from and --to: --from must be before --to, got " +
                     *args.text("--from") + " and " + *args.text("--to"));
  }
  add_pose_settings(args, settings);
  return settings;
}

std::vector<FitJob> jobs_from(const Arguments& args) {
  const std::vector<std::string>& inputs = args.positional();
  const auto output = args.text("--output");
  const auto folder = args.text("--out-dir");
  if (output && folder) throw UsageError("give either -o FILE or --out-dir DIR, not both");
  if (!output && !folder) throw UsageError("no output: give -o PRIM.yaml or --out-dir DIR");
  if (output) {
    if (inputs.size() != 1) {
      throw UsageError("-o takes one input, got " + std::to_string(inputs.size()) +
                       " (use --out-dir DIR for several)");
    }
    return {{inputs.front(), *output}};
  }
  std::vector<FitJob> jobs;
  std::map<std::string, std::string> claimed;  // output -> input
  const std::string prefix = folder->empty() || folder->back() == '/' ? *folder : *folder + "/";
  for (const auto& input : inputs) {
    std::string target = prefix + file_stem(input) + ".yaml";
    const auto [it, fresh] = claimed.emplace(target, input);
    if (!fresh) {
      throw UsageError("inputs '" + it->second + "' and '" + input + "' would both write " +
                       target);
    }
    jobs.push_back({input, std::move(target)});
  }
  return jobs;
}

}  // namespace

const CommandSpec& fit_command() {
  static const CommandSpec spec = [] {
    const Gains gains;
    CommandSpec c;
    c.name = "fit";
    c.synopsis =
        "DEMO.csv -o PRIM.yaml [options]\n       aldmp fit DEMO.csv... --out-dir DIR [options]\n"
        "       aldmp fit RUN.lcmlog [--channel C] [--from T --to T] -o PRIM.yaml [options]";
    c.summary = "Fit a primitive to each demonstration (CSV) and write it as YAML.";
    c.details =
        "One input: prints a summary (samples, dofs, path length L, duration T, the smoothing\n"
        "chosen and the estimated noise, and the RMS reproduction error, spatial and temporal,\n"
        "of a rollout at 1 kHz). Warnings (noise, units) go to stderr. Several inputs\n"
        "(--out-dir): fits in parallel, writes DIR/<stem>.yaml per input, reports every failed\n"
        "file by name and exits 1 if any failed; the others are still written. Output files are\n"
        "written atomically: a failure or a kill never leaves a partial file (docs/cli.md).\n"
        "What aldmp inspect and aldmpd refuse is refused before the file is written: positions\n"
        "beyond +-1e6, durations outside [0.001, 1e5] s, more than 64 position columns, and a\n"
        "primitive whose motion leaves the plausibility bounds (include/aldmp/plausibility.hpp).\n"
        "An LCM log (lcm-logger) of a robot driver's statuses (drake.lcmt_iiwa_status,\n"
        "drake.lcmt_panda_status, aldmp.lcmt_robot_state) is read as a demonstration: time from\n"
        "the utime, the measured positions, cut from the first movement to the final rest.";
    c.options = {
        {"--output", "-o", "PRIM.yaml", "output file (one input)"},
        {"--out-dir", "", "DIR", "output folder for DIR/<stem>.yaml per input (made if missing)"},
        {"--kind", "", "al-dmp|dmp", "arc-length DMP or standard DMP (default al-dmp)"},
        {"--basis", "", "N", "number of basis functions (default 30)"},
        {"--alpha-z", "", "A", "gain alpha_z (default " + short_number(gains.alpha_z) + ")"},
        {"--beta-z", "", "B", "gain beta_z (default " + short_number(gains.beta_z) + ")"},
        {"--alpha-x", "", "A", "phase gain alpha_x (default " + short_number(gains.alpha_x) + ")"},
        {"--min-arc-step", "", "DELTA",
         "smallest arc-length step of derivatives (default 1e-3 L, more for noisy data)"},
        {"--scaling", "", "fixed|goal-offset|similarity",
         "spatial scaling of the shape to new goals (default similarity)"},
        {"--timing", "", "time-phase|arc-phase",
         "AL-DMP speed profile over time or arc length (default time-phase)"},
        {"--timing-basis", "", "auto|N_T",
         "time-phase: basis functions of the speed profile (default auto: N, or more for fast "
         "stops and dwells)"},
        {"--smooth", "", "auto|SIGMA",
         "smoothing: auto (default; from the estimated noise), SIGMA [s] in time, 0 = off"},
        {"--metric", "", "M1,M2,..", "per-DOF weights of the arc-length norm (default all 1)"},
        {"--keep-start-delay", "", "",
         "noisy recordings: keep the leading rest (held still) as the start delay (default: the "
         "rests at both ends are trimmed, pauses mid-path held)"},
        {"--pose", "", "",
         "the inputs are poses t,x,y,z,qw,qx,qy,qz (detected from the header; --columns: 8 names, "
         "time first)"},
        {"--angular-scale", "", "RHO",
         "poses: length per radian of the arc-length metric (default " +
             short_number(kDefaultAngularScale) + ")"},
        {"--name", "", "NAME", "primitive name (default: the input's file stem)"},
        {"--channel", "", "C",
         "LCM log: the channel of the statuses (default: the only one of a known type)"},
        {"--from", "", "T",
         "LCM log: keep from T s after the first status (default: the motion, cut at its rests)"},
        {"--to", "", "T", "LCM log: keep until T s after the first status"},
        {"--jobs", "-j", "N", "parallel fits (default: the number of hardware threads)"},
        {"--assess", "", "", "roll out, report the RMS errors (default for one input)"},
        {"--no-assess", "", "", "skip the rollout (default for several inputs)"},
        {"--verbose", "-v", "", "several inputs: a summary line per file"},
        {"--quiet", "-q", "", "print nothing on stdout (errors still go to stderr)"},
    };
    append(c.options, csv_option_specs());
    c.min_positional = 1;
    return c;
  }();
  return spec;
}

int run_fit(const Arguments& args) {
  const std::vector<FitJob> jobs = jobs_from(args);
  const bool batch = args.has("--out-dir");
  FitSettings settings = settings_from(args, batch);
  const int hardware = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int threads = args.integer("--jobs", 1, bounds::kMaxJobs).value_or(hardware);
  const bool quiet = args.has("--quiet");
  const bool verbose = args.has("--verbose");
  if (!batch) {
    // One file: its error, if any, goes to main like any other command's (naming the input).
    FitOutcome outcome;
    try {
      outcome = fit_one(jobs.front(), settings);
    } catch (const Error& e) {
      const std::string message = e.what();
      if (message.find(jobs.front().output) != std::string::npos) throw;  // about the output
      throw Error(with_input(jobs.front().input, message));
    }
    for (const auto& warning : outcome.warnings)
      std::cerr << "aldmp fit: warning: " << warning << "\n";
    if (!quiet) std::cout << outcome.summary << "\n";
    return 0;
  }
  const std::string folder = *args.text("--out-dir");
  std::error_code error;
  std::filesystem::create_directories(folder, error);
  if (error) throw Error(folder + ": cannot create the output folder (" + error.message() + ")");
  const bool progress = !quiet && jobs.size() > 1 && ::isatty(STDERR_FILENO) == 1;
  AtomicFileBatch files;
  settings.batch = &files;
  std::vector<FitOutcome> outcomes = run_jobs(jobs, settings, threads, progress);
  for (const AtomicFileBatch::Failure& f : files.commit()) {
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      if (jobs[i].output == f.path) {
        outcomes[i].ok = false;
        outcomes[i].summary = f.message;
      }
    }
  }

  std::vector<std::string> failed;
  // The worst relative spatial error of an assessed batch, to point at a file to look at.
  const auto relative = [](const Reproduction& r) {
    return r.length > 0.0 ? r.spatial_rms / r.length : 0.0;
  };
  const FitOutcome* worst = nullptr;
  std::size_t worst_index = 0;
  for (std::size_t i = 0; i < outcomes.size(); ++i) {
    const FitOutcome& outcome = outcomes[i];
    if (!outcome.ok) {
      std::cerr << "aldmp fit: " << outcome.summary << "\n";
      failed.push_back(jobs[i].input);
      continue;
    }
    for (const auto& warning : outcome.warnings)
      std::cerr << "aldmp fit: warning: " << warning << "\n";
    if (verbose && !quiet) std::cout << outcome.summary << "\n";
    if (outcome.reproduction &&
        (!worst || relative(*outcome.reproduction) > relative(*worst->reproduction))) {
      worst = &outcome;
      worst_index = i;
    }
  }
  if (!quiet) {
    std::cout << "fitted " << jobs.size() - failed.size() << " of " << jobs.size() << " files into "
              << folder;
    if (worst) {
      const Reproduction& r = *worst->reproduction;
      std::cout << "; largest spatial RMS error " << percent_of(r.spatial_rms, r.length) << " ("
                << jobs[worst_index].input << ")";
    }
    std::cout << "\n";
  }
  if (!failed.empty()) {
    std::cerr << "aldmp fit: " << failed.size() << " of " << jobs.size() << " files failed:";
    for (const auto& name : failed) std::cerr << " " << name;
    std::cerr << "\n";
  }
  return failed.empty() ? 0 : 1;
}

}  // namespace aldmp::cli

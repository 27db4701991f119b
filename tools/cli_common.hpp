#pragma once
// Pieces shared by several subcommands: the CSV input options, the rollout options, number
// formatting and the trajectory CSV.
#include <string>
#include <vector>

#include "aldmp/demonstration.hpp"
#include "aldmp/envelope.hpp"
#include "aldmp/primitive.hpp"
#include "aldmp/rollout.hpp"
#include "cli_args.hpp"

namespace aldmp::cli {

// Bounds of option values (docs/cli.md, "Bounds"): beyond them a run would take minutes, ask for
// gigabytes or overflow, so they are refused at once (exit 2).
namespace bounds {
inline constexpr int kMaxBasis = kMaxBasisCount;  // --basis (envelope.hpp)
inline constexpr double kMaxGain = 1e4;           // --alpha-z, --beta-z
inline constexpr double kMaxPhaseGain = 100.0;    // --alpha-x
inline constexpr double kMaxSmoothing = 60.0;     // --smooth [s]
inline constexpr double kMinTimeScale = 1e-9;     // --time-scale
inline constexpr double kMaxTimeScale = 1e3;
inline constexpr int kMaxTimeColumn = 100000;  // --time-column
inline constexpr int kMaxJobs = 256;           // --jobs
inline constexpr double kMinRate = 1.0;        // --rate [Hz]
inline constexpr double kMaxRate = 1e4;
inline constexpr double kMinSpeedScale = 1e-3;  // --speed-scale
inline constexpr double kMaxSpeedScale = 1e3;
inline constexpr double kMaxTime = 1e5;            // --max-time [s]
inline constexpr double kMaxPosition = 1e6;        // --start, --goal, --query items
inline constexpr double kMaxRolloutSamples = 2e6;  // max time x rate of a rollout
}  // namespace bounds

// --time-column, --time-scale, --columns
std::vector<OptionSpec> csv_option_specs();
CsvOptions csv_options(const Arguments& args);

// --rate, --start, --goal, --speed-scale, --integrator, --max-time
std::vector<OptionSpec> rollout_option_specs();
RolloutOptions rollout_options(const Arguments& args);
// The rollout of a primitive loaded from `input`, refused (aldmp::Error naming `input`) before
// it runs if the primitive is implausible (check_plausible, as aldmpd and `aldmp inspect` do)
// or it would exceed bounds::kMaxRolloutSamples samples, and after it if any value is not finite.
Trajectory checked_rollout(const Primitive& primitive, const RolloutOptions& options,
                           const std::string& input);
// --start and --goal have one value per degree of freedom of `primitive` (else UsageError).
void check_rollout_dofs(const RolloutOptions& options, const Primitive& primitive);

// Appends specs to a list (for building a command's option table from shared parts).
void append(std::vector<OptionSpec>& to, const std::vector<OptionSpec>& more);

// %.17g: enough digits to read back the same double.
void append_number(std::string& out, double value);
std::string format_number(double value);
// Short human form for summaries (%.<digits>g).
std::string short_number(double value, int digits = 6);
std::string join_numbers(const Eigen::VectorXd& values, const char* separator = ", ");

// "t,phase,s,sdot,pos_1..pos_d,vel_1..vel_d,acc_1..acc_d", one row per sample.
std::string trajectory_csv(const Trajectory& trajectory);

// The file name without folder and extension ("data/curve2d.csv" -> "curve2d").
std::string file_stem(const std::string& path);

// Euclidean length of the demonstrated polyline, in the demonstration's units.
double polyline_length(const Demonstration& demo);

}  // namespace aldmp::cli

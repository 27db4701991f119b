#pragma once
// Pieces shared by several subcommands: the CSV input options, the rollout options, number
// formatting and the trajectory CSV.
#include <string>
#include <vector>

#include "aldmp/demonstration.hpp"
#include "aldmp/primitive.hpp"
#include "aldmp/rollout.hpp"
#include "cli_args.hpp"

namespace aldmp::cli {

// --time-column, --time-scale, --columns
std::vector<OptionSpec> csv_option_specs();
CsvOptions csv_options(const Arguments& args);

// --rate, --start, --goal, --speed-scale, --integrator, --max-time
std::vector<OptionSpec> rollout_option_specs();
RolloutOptions rollout_options(const Arguments& args);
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

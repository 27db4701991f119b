#pragma once
// The offline subcommands of `aldmp`. Each returns the exit code (0 ok, 1 bad input) and
// throws UsageError or aldmp::Error, which main turns into a message and exit code 2 or 1.
#include "cli_args.hpp"

namespace aldmp::cli {

const CommandSpec& fit_command();
int run_fit(const Arguments& args);

const CommandSpec& features_command();
int run_features(const Arguments& args);

const CommandSpec& rollout_command();
int run_rollout(const Arguments& args);

const CommandSpec& inspect_command();
int run_inspect(const Arguments& args);

const CommandSpec& plot_command();
int run_plot(const Arguments& args);

const CommandSpec& library_command();
int run_library(const Arguments& args);

const CommandSpec& generalize_command();
int run_generalize(const Arguments& args);

}  // namespace aldmp::cli

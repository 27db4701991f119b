#pragma once
// Command-line parsing for the aldmp subcommands. Each subcommand declares its options; a
// malformed command line throws UsageError (exit code 2), bad input data throws aldmp::Error
// (exit code 1). Both are caught in main only.
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace aldmp::cli {

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct OptionSpec {
  std::string name;        // long form, "--basis"
  std::string short_name;  // "-o", or empty
  std::string value;       // placeholder of the value ("N"); empty: a flag without value
  std::string help;
};

struct CommandSpec {
  std::string name;      // "fit"
  std::string synopsis;  // what follows "aldmp fit"
  std::string summary;   // one line, for "aldmp --help"
  std::string details;   // paragraphs after the synopsis
  std::vector<OptionSpec> options;
  int min_positional = 0;
  int max_positional = -1;  // -1: unlimited
};

std::string help_text(const CommandSpec& command);

class Arguments {
 public:
  // argv[0] is the subcommand name. Accepts "--opt VALUE", "--opt=VALUE", "-o VALUE" and
  // "--" (everything after it is positional); a word that is a number or a comma list of them
  // ("-0.3,-0.2") is a value, not an option. Throws UsageError.
  static Arguments parse(const CommandSpec& command, int argc, char** argv);

  bool help() const { return help_; }
  bool has(std::string_view name) const;
  std::optional<std::string> text(std::string_view name) const;
  const std::vector<std::string>& positional() const { return positional_; }

  // Typed values; a malformed value throws UsageError naming the option and the value.
  enum class Range { kAny, kPositive, kNonNegative };
  std::optional<double> real(std::string_view name, Range range = Range::kAny) const;
  std::optional<int> integer(std::string_view name, int minimum, int maximum = 1000000) const;
  // A finite number in [minimum, maximum] (documented in docs/cli.md, "Bounds").
  std::optional<double> bounded(std::string_view name, double minimum, double maximum) const;
  // A list whose every item has |x| <= magnitude.
  std::optional<Eigen::VectorXd> reals(std::string_view name, double magnitude) const;
  std::optional<Eigen::VectorXd> reals(std::string_view name) const;           // "a,b,c"
  std::optional<std::vector<std::string>> names(std::string_view name) const;  // "a,b,c"

 private:
  bool help_ = false;
  std::vector<std::pair<std::string, std::string>> values_;  // last one wins
  std::vector<std::string> positional_;
};

}  // namespace aldmp::cli

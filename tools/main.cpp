// aldmp: the shell tool. Git-style subcommands; exit 0 ok, 1 bad input, 2 usage error.
// Errors go to stderr as "aldmp <command>: <message>"; this is the only place they are caught.
#include <cstring>
#include <iostream>
#include <new>
#include <optional>
#include <string_view>
#include <vector>

#include "aldmp/error.hpp"
#include "cli_args.hpp"
#include "commands.hpp"

#if defined(ALDMP_HAVE_LCM_CLIENT)
#include "lcm_client.hpp"
#include "teach.hpp"
#endif

namespace {

using aldmp::cli::Arguments;
using aldmp::cli::CommandSpec;

struct Offline {
  const CommandSpec& (*spec)();
  int (*run)(const Arguments&);
};

constexpr Offline kOffline[] = {
    {aldmp::cli::fit_command, aldmp::cli::run_fit},
    {aldmp::cli::features_command, aldmp::cli::run_features},
    {aldmp::cli::rollout_command, aldmp::cli::run_rollout},
    {aldmp::cli::inspect_command, aldmp::cli::run_inspect},
    {aldmp::cli::plot_command, aldmp::cli::run_plot},
    {aldmp::cli::library_command, aldmp::cli::run_library},
    {aldmp::cli::generalize_command, aldmp::cli::run_generalize},
};

// Commands with their own parser (argv[0] is the command name).
struct Online {
  const char* name;
  const char* summary;
  int (*run)(int, char**);
};

const std::vector<Online>& online_commands() {
#if defined(ALDMP_HAVE_LCM_CLIENT)
  static const std::vector<Online> commands = {
      {"send", "send a command to the aldmp daemon over LCM", aldmp_send_main},
      {"echo", "print the daemon's LCM messages", aldmp_echo_main},
      {"keygen", "write a new key for authenticated commands", aldmp_keygen_main},
      {"record", "record a demonstration taught by hand (a driver's status)",
       aldmp::cli::aldmp_record_main},
      {"compare", "how far one joint path is from another", aldmp::cli::aldmp_compare_main},
  };
#else
  static const std::vector<Online> commands;
#endif
  return commands;
}

void print_usage(std::ostream& out) {
  out << "usage: aldmp <command> [options] [files]\n\n"
         "Arc-length dynamic movement primitives (Ude et al., IROS 2016): fit demonstrations,\n"
         "inspect and execute primitives.\n\ncommands:\n";
  for (const Offline& command : kOffline) {
    const CommandSpec& spec = command.spec();
    out << "  " << spec.name << std::string(12 - spec.name.size(), ' ') << spec.summary << "\n";
  }
  for (const Online& online : online_commands()) {
    out << "  " << online.name << std::string(12 - std::strlen(online.name), ' ') << online.summary
        << "\n";
  }
  out << "\n'aldmp <command> --help' describes a command. Exit status: 0 ok, 1 bad input,\n"
         "2 usage error.\n";
}

// The exit code, or nullopt for an unknown command.
std::optional<int> dispatch(std::string_view name, int argc, char** argv) {
  for (const Offline& command : kOffline) {
    const CommandSpec& spec = command.spec();
    if (spec.name != name) continue;
    const Arguments args = Arguments::parse(spec, argc, argv);
    if (args.help()) {
      std::cout << aldmp::cli::help_text(spec);
      return 0;
    }
    return command.run(args);
  }
  for (const Online& online : online_commands()) {
    if (name == online.name) return online.run(argc, argv);
  }
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    print_usage(std::cerr);
    return 2;
  }
  const std::string_view name = argv[1];
  if (name == "-h" || name == "--help" || name == "help") {
    print_usage(std::cout);
    return 0;
  }
  if (name == "--version") {
    std::cout << "aldmp " << ALDMP_VERSION << "\n";
    return 0;
  }
  try {
    if (const auto code = dispatch(name, argc - 1, argv + 1)) return *code;
    std::cerr << "aldmp: unknown command '" << name << "' (see 'aldmp --help')\n";
    return 2;
  } catch (const aldmp::cli::UsageError& e) {
    std::cerr << "aldmp " << name << ": " << e.what() << "\n"
              << "(see 'aldmp " << name << " --help')\n";
    return 2;
  } catch (const aldmp::Error& e) {
    std::cerr << "aldmp " << name << ": " << e.what() << "\n";
    return 1;
  } catch (const std::bad_alloc&) {
    // The bounds of docs/cli.md keep every option below this; an input file can still be huge.
    std::cerr << "aldmp " << name << ": out of memory: an input file is too large for this "
              << "machine (options are bounded, docs/cli.md \"Bounds\")\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "aldmp " << name << ": " << e.what() << "\n";
    return 1;
  }
}

#include "cli_args.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace aldmp::cli {
namespace {

const OptionSpec* find_option(const CommandSpec& command, std::string_view name) {
  for (const auto& option : command.options) {
    if (option.name == name || (!option.short_name.empty() && option.short_name == name)) {
      return &option;
    }
  }
  return nullptr;
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> items;
  std::string item;
  std::istringstream stream(text);
  while (std::getline(stream, item, ',')) items.push_back(item);
  if (!text.empty() && text.back() == ',') items.emplace_back();
  return items;
}

// A whole, finite number, or nullopt.
std::optional<double> parse_real(const std::string& text) {
  if (text.empty()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(value)) {
    return std::nullopt;
  }
  return value;
}

// "-0.3", "-0.3,-0.2": a value (a negative number or a list of numbers), not an option.
bool is_number_list(const std::string& word) {
  const std::vector<std::string> items = split_list(word);
  return !items.empty() && std::all_of(items.begin(), items.end(), [](const std::string& item) {
    return parse_real(item).has_value();
  });
}

}  // namespace

std::string help_text(const CommandSpec& command) {
  std::ostringstream out;
  out << "usage: aldmp " << command.name << " " << command.synopsis << "\n\n"
      << command.summary << "\n";
  if (!command.details.empty()) out << "\n" << command.details << "\n";
  out << "\noptions:\n";
  std::vector<std::string> left;
  for (const auto& option : command.options) {
    std::string spelled = option.short_name.empty() ? "    " : option.short_name + ", ";
    spelled += option.name;
    if (!option.value.empty()) spelled += " " + option.value;
    left.push_back(std::move(spelled));
  }
  left.emplace_back("-h, --help");
  std::size_t width = 0;
  for (const auto& spelled : left) width = std::max(width, spelled.size());
  for (std::size_t i = 0; i < left.size(); ++i) {
    const std::string& help =
        i < command.options.size() ? command.options[i].help : "show this help and exit";
    out << "  " << left[i] << std::string(width + 2 - left[i].size(), ' ') << help << "\n";
  }
  return out.str();
}

Arguments Arguments::parse(const CommandSpec& command, int argc, char** argv) {
  Arguments args;
  bool options_done = false;
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    if (options_done || word.size() < 2 || word[0] != '-' || is_number_list(word)) {
      args.positional_.push_back(word);
      continue;
    }
    if (word == "--") {
      options_done = true;
      continue;
    }
    if (word == "-h" || word == "--help") {
      args.help_ = true;
      continue;
    }
    auto equals = word.find('=');
    std::string name = word.substr(0, equals);
    const OptionSpec* option = find_option(command, name);
    if (option == nullptr && word[1] != '-' && word.size() > 2) {
      // "-j4": a short option with its value attached.
      // Only options with a value take it attached; "-vq" (bundled flags) is not supported and
      // must not silently run as "-v".
      option = find_option(command, word.substr(0, 2));
      if (option != nullptr && !option->value.empty()) {
        equals = 1;
        name = word.substr(0, 2);
      } else {
        option = nullptr;
      }
    }
    if (option == nullptr) throw UsageError("unknown option '" + name + "'");
    std::string value;
    if (option->value.empty()) {
      if (equals != std::string::npos) {
        throw UsageError("option " + option->name + " takes no value, got '" + word + "'");
      }
    } else if (equals != std::string::npos) {
      value = word.substr(equals + 1);
    } else if (i + 1 < argc) {
      value = argv[++i];
    } else {
      throw UsageError("option " + option->name + " needs a value " + option->value);
    }
    args.values_.emplace_back(option->name, std::move(value));
  }
  if (args.help_) return args;
  const int count = static_cast<int>(args.positional_.size());
  if (count < command.min_positional) {
    throw UsageError(command.min_positional == 1 && command.max_positional == 1
                         ? "expected one input file, got none"
                         : "expected at least " + std::to_string(command.min_positional) +
                               " input file(s), got " + std::to_string(count));
  }
  if (command.max_positional >= 0 && count > command.max_positional) {
    throw UsageError("expected " + std::to_string(command.max_positional) + " input file(s), got " +
                     std::to_string(count) + " (extra: '" +
                     args.positional_[command.max_positional] + "')");
  }
  return args;
}

bool Arguments::has(std::string_view name) const {
  return std::any_of(values_.begin(), values_.end(),
                     [&](const auto& entry) { return entry.first == name; });
}

std::optional<std::string> Arguments::text(std::string_view name) const {
  for (auto it = values_.rbegin(); it != values_.rend(); ++it) {
    if (it->first == name) return it->second;
  }
  return std::nullopt;
}

std::optional<double> Arguments::real(std::string_view name, Range range) const {
  const auto value = text(name);
  if (!value) return std::nullopt;
  const auto number = parse_real(*value);
  if (!number) {
    throw UsageError("option " + std::string(name) + ": '" + *value + "' is not a finite number");
  }
  if (range == Range::kPositive && !(*number > 0.0)) {
    throw UsageError("option " + std::string(name) + ": must be positive, got '" + *value + "'");
  }
  if (range == Range::kNonNegative && !(*number >= 0.0)) {
    throw UsageError("option " + std::string(name) + ": must be >= 0, got '" + *value + "'");
  }
  return number;
}

std::optional<int> Arguments::integer(std::string_view name, int minimum, int maximum) const {
  const auto value = text(name);
  if (!value) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const long number = std::strtol(value->c_str(), &end, 10);
  if (value->empty() || end != value->c_str() + value->size() || errno == ERANGE ||
      number < minimum || number > maximum) {
    throw UsageError("option " + std::string(name) + ": '" + *value + "' is not an integer in [" +
                     std::to_string(minimum) + ", " + std::to_string(maximum) + "]");
  }
  return static_cast<int>(number);
}

std::optional<double> Arguments::bounded(std::string_view name, double minimum,
                                         double maximum) const {
  const auto number = real(name);
  if (number && !(*number >= minimum && *number <= maximum)) {
    char range[64];
    std::snprintf(range, sizeof range, "[%g, %g]", minimum, maximum);
    throw UsageError("option " + std::string(name) + ": must be in " + range + ", got '" +
                     *text(name) + "'");
  }
  return number;
}

std::optional<Eigen::VectorXd> Arguments::reals(std::string_view name, double magnitude) const {
  const auto numbers = reals(name);
  if (numbers) {
    for (Eigen::Index i = 0; i < numbers->size(); ++i) {
      if (std::abs((*numbers)[i]) > magnitude) {
        char bound[32];
        std::snprintf(bound, sizeof bound, "%g", magnitude);
        throw UsageError("option " + std::string(name) + ": item " + std::to_string(i + 1) +
                         " of '" + *text(name) + "' exceeds " + bound + " in magnitude");
      }
    }
  }
  return numbers;
}

std::optional<Eigen::VectorXd> Arguments::reals(std::string_view name) const {
  const auto value = text(name);
  if (!value) return std::nullopt;
  const std::vector<std::string> items = split_list(*value);
  Eigen::VectorXd numbers(static_cast<Eigen::Index>(items.size()));
  for (std::size_t i = 0; i < items.size(); ++i) {
    const auto number = parse_real(items[i]);
    if (!number) {
      throw UsageError("option " + std::string(name) + ": item " + std::to_string(i + 1) + " '" +
                       items[i] + "' of '" + *value + "' is not a finite number");
    }
    numbers[static_cast<Eigen::Index>(i)] = *number;
  }
  if (numbers.size() == 0) throw UsageError("option " + std::string(name) + ": empty list");
  return numbers;
}

std::optional<std::vector<std::string>> Arguments::names(std::string_view name) const {
  const auto value = text(name);
  if (!value) return std::nullopt;
  std::vector<std::string> items = split_list(*value);
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (items[i].empty()) {
      throw UsageError("option " + std::string(name) + ": item " + std::to_string(i + 1) + " of '" +
                       *value + "' is empty");
    }
  }
  if (items.empty()) throw UsageError("option " + std::string(name) + ": empty list");
  return items;
}

}  // namespace aldmp::cli

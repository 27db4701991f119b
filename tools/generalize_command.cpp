// aldmp library / aldmp generalize: statistical generalization over demonstrations
// (paper Section V-A; docs/generalization.md).
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "aldmp/demonstration.hpp"
#include "aldmp/error.hpp"
#include "aldmp/generalize.hpp"
#include "aldmp/primitive_io.hpp"
#include "cli_common.hpp"
#include "commands.hpp"

namespace aldmp::cli {

const CommandSpec& library_command() {
  static const CommandSpec spec = [] {
    CommandSpec c;
    c.name = "library";
    c.synopsis = "QUERIES.csv -o LIB.yaml";
    c.summary = "Build a library file: primitive files with their task parameters (queries).";
    c.details =
        "QUERIES.csv has a header 'primitive,<query names...>' and one row per primitive file\n"
        "(paths relative to the CSV), e.g. 'demo_00.yaml,0.6,0.35'. Every primitive is loaded\n"
        "and the library is checked (same kind, dofs, basis, gains, scaling) before it is\n"
        "written, atomically. Paths in LIB.yaml are relative to LIB.yaml's folder.";
    c.options = {{"--output", "-o", "LIB.yaml", "the library file to write (required)"}};
    c.min_positional = 1;
    c.max_positional = 1;
    return c;
  }();
  return spec;
}

namespace {

std::string folder_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string() : path.substr(0, slash + 1);
}

// `path` (relative to `from`) as seen from folder `to`; both folders relative to the cwd or
// absolute. Absolute paths stay absolute.
std::string rebase(const std::string& path, const std::string& from, const std::string& to) {
  if (!path.empty() && path[0] == '/') return path;
  const std::string full = from + path;
  if (!to.empty() && full.rfind(to, 0) == 0) return full.substr(to.size());
  if (to.empty()) return full;
  return std::string(std::filesystem::absolute(full).lexically_normal());
}

}  // namespace

int run_library(const Arguments& args) {
  const std::string& table = args.positional().front();
  const auto output = args.text("--output");
  if (!output) throw UsageError("missing -o LIB.yaml");
  // The table is a CSV of numbers but for its first column: read it as text.
  std::ifstream file(table);
  if (!file) throw Error(table + ": cannot open (" + std::string(std::strerror(errno)) + ")");
  std::string line;
  int line_number = 0;
  std::vector<std::string> header;
  std::vector<std::string> primitives;
  std::vector<Eigen::VectorXd> queries;
  while (std::getline(file, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::size_t begin = 0;
    while (true) {
      const std::size_t comma = line.find(',', begin);
      cells.push_back(
          line.substr(begin, comma == std::string::npos ? std::string::npos : comma - begin));
      if (comma == std::string::npos) break;
      begin = comma + 1;
    }
    if (header.empty()) {
      header = cells;
      if (header.size() < 2 || header[0] != "primitive") {
        throw Error(table + ":" + std::to_string(line_number) +
                    ": the header must be 'primitive,<query names...>'");
      }
      continue;
    }
    if (cells.size() != header.size()) {
      throw Error(table + ":" + std::to_string(line_number) + ": " + std::to_string(cells.size()) +
                  " columns, the header has " + std::to_string(header.size()));
    }
    Eigen::VectorXd query(static_cast<Eigen::Index>(cells.size() - 1));
    for (std::size_t c = 1; c < cells.size(); ++c) {
      char* end = nullptr;
      const double value = std::strtod(cells[c].c_str(), &end);
      if (cells[c].empty() || end != cells[c].c_str() + cells[c].size() || !std::isfinite(value)) {
        throw Error(table + ":" + std::to_string(line_number) + ": column " +
                    std::to_string(c + 1) + " (" + header[c] + "): '" + cells[c] +
                    "' is not a finite number");
      }
      query[static_cast<Eigen::Index>(c - 1)] = value;
    }
    primitives.push_back(rebase(cells[0], folder_of(table), folder_of(*output)));
    queries.push_back(query);
  }
  if (primitives.empty()) throw Error(table + ": no primitive listed");
  // Validate by loading what will be written, then write.
  std::vector<LibraryEntry> entries;
  for (std::size_t i = 0; i < primitives.size(); ++i) {
    const std::string& name = primitives[i];
    const std::string path = (!name.empty() && name[0] == '/') ? name : folder_of(*output) + name;
    entries.push_back({load_primitive(path), queries[i], path});
  }
  const Generalizer check(std::move(entries));
  save_library(*output, primitives, queries);
  std::cout << *output << ": " << primitives.size() << " primitives, queries of dimension "
            << check.query_dimension() << "\n";
  return 0;
}

const CommandSpec& generalize_command() {
  static const CommandSpec spec = [] {
    CommandSpec c;
    c.name = "generalize";
    c.synopsis = "--library LIB.yaml --query Q1,Q2,.. -o PRIM.yaml";
    c.summary = "A new primitive for a query by locally weighted regression over a library.";
    c.details =
        "Local linear regression of the primitives' parameters with a Gaussian kernel over the\n"
        "normalized queries (width by leave-one-out unless --width). Queries outside the\n"
        "library's span (its bounding box + 5 % per axis) are refused unless\n"
        "--allow-extrapolation. For an AL-DMP, --speed-from INDEX takes the speed profile of one\n"
        "library entry (0-based; the paper's choice) instead of generalizing it.";
    c.options = {{"--library", "", "LIB.yaml", "the library file (required)"},
                 {"--query", "", "Q1,Q2,..", "the task parameters (required)"},
                 {"--output", "-o", "PRIM.yaml", "the primitive file to write (required)"},
                 {"--speed-from", "", "INDEX", "AL-DMP: speed profile of this entry"},
                 {"--width", "", "W", "kernel width in mean nearest-neighbour distances"},
                 {"--allow-extrapolation", "", "", "accept queries outside the span"},
                 {"--name", "", "NAME", "name of the new primitive"}};
    c.min_positional = 0;
    c.max_positional = 0;
    return c;
  }();
  return spec;
}

int run_generalize(const Arguments& args) {
  const auto library = args.text("--library");
  const auto query = args.reals("--query", bounds::kMaxPosition);
  const auto output = args.text("--output");
  if (!library) throw UsageError("missing --library LIB.yaml");
  if (!query) throw UsageError("missing --query Q1,Q2,..");
  if (!output) throw UsageError("missing -o PRIM.yaml");
  GeneralizerOptions options;
  options.width = args.bounded("--width", 1e-3, 1e3);
  options.speed_from = args.integer("--speed-from", 0);
  options.allow_extrapolation = args.has("--allow-extrapolation");
  const Generalizer generalizer(load_library(*library), options);
  if (options.speed_from && generalizer.entries().front().primitive.kind() != Kind::kAlDmp) {
    throw UsageError("--speed-from applies to an AL-DMP library only");
  }
  const Primitive primitive =
      generalizer.generalize(*query, args.text("--name").value_or(file_stem(*output)));
  save_primitive(primitive, *output);
  std::cout << *output << ": " << to_string(primitive.kind()) << " for query "
            << join_numbers(*query) << " from " << generalizer.entries().size()
            << " primitives (kernel width " << short_number(generalizer.width())
            << "), T = " << short_number(primitive.duration()) << " s"
            << (primitive.kind() == Kind::kAlDmp ? ", L = " + short_number(primitive.length())
                                                 : std::string())
            << "\n";
  return 0;
}

}  // namespace aldmp::cli

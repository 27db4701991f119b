// aldmp features: the shape weights of many primitives as one CSV table, for learning and
// recognition (Section V-B: N weights per degree of freedom as the feature vector).
#include <iostream>
#include <optional>

#include "aldmp/error.hpp"
#include "aldmp/primitive_io.hpp"
#include "cli_common.hpp"
#include "commands.hpp"

namespace aldmp::cli {
namespace {

// RFC 4180 quoting where a name needs it.
std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string quoted = "\"";
  for (const char c : text) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

}  // namespace

const CommandSpec& features_command() {
  static const CommandSpec spec = [] {
    CommandSpec c;
    c.name = "features";
    c.synopsis = "PRIM.yaml... -o FEATURES.csv";
    c.summary = "Write the shape weights of primitives as a CSV table, one row per primitive.";
    c.details =
        "Header: name,w_1_1,..,w_1_N,w_2_1,..,w_d_N (w_j_i: degree of freedom j, basis function\n"
        "i), values with 17 significant digits. The name is the primitive's (its file stem if\n"
        "empty). All primitives must have the same number of dofs and basis functions.";
    c.options = {{"--output", "-o", "FEATURES.csv", "output file (required)"}};
    c.min_positional = 1;
    return c;
  }();
  return spec;
}

int run_features(const Arguments& args) {
  const auto output = args.text("--output");
  if (!output) throw UsageError("no output: give -o FEATURES.csv");
  const std::vector<std::string>& inputs = args.positional();
  std::string table;
  int dofs = 0;
  int basis = 0;
  std::optional<Primitive> first;
  for (std::size_t f = 0; f < inputs.size(); ++f) {
    const Primitive primitive = load_primitive(inputs[f]);
    if (f == 0) {
      dofs = primitive.dofs();
      basis = primitive.basis_count();
      table = "name";
      for (int j = 1; j <= dofs; ++j) {
        for (int i = 1; i <= basis; ++i) {
          table += ",w_" + std::to_string(j) + "_" + std::to_string(i);
        }
      }
      table += "\n";
    } else if (primitive.dofs() != dofs || primitive.basis_count() != basis) {
      throw Error(inputs[f] + ": " + std::to_string(primitive.dofs()) + " dofs and " +
                  std::to_string(primitive.basis_count()) + " basis functions, but " +
                  inputs.front() + " has " + std::to_string(dofs) + " and " +
                  std::to_string(basis) + " (all primitives of a table must agree)");
    }
    if (first && (primitive.kind() != first->kind() || !(primitive.basis() == first->basis()) ||
                  !(primitive.gains() == first->gains()) ||
                  primitive.data().scaling != first->data().scaling)) {
      throw Error(inputs[f] + ": kind, basis, gains or scaling differ from " + inputs.front() +
                  " (the weights of a table must mean the same thing)");
    }
    if (!first) first = primitive;
    table += csv_field(primitive.name().empty() ? file_stem(inputs[f]) : primitive.name());
    const Eigen::MatrixXd& weights = primitive.data().weights;  // d x N
    for (int j = 0; j < dofs; ++j) {
      for (int i = 0; i < basis; ++i) {
        table += ',';
        append_number(table, weights(j, i));
      }
    }
    table += '\n';
  }
  write_file_atomically(*output, table);
  return 0;
}

}  // namespace aldmp::cli

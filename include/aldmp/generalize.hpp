#pragma once
// Statistical generalization over demonstrations (paper Section V-A; Ude, Gams, Asfour,
// Morimoto, T-RO 2010): primitives fitted at known task parameters (query points) give a new
// primitive for a new query by locally weighted regression of their parameters.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "aldmp/primitive.hpp"

namespace aldmp {

struct LibraryEntry {
  Primitive primitive;
  Eigen::VectorXd query;  // the task parameters the demonstration was made for
  std::string source;     // file name, for messages
};

// A library file (`aldmp-library/1`, docs/generalization.md):
//   format: aldmp-library/1
//   entries:
//     - {primitive: demo01.yaml, query: [0.4, 0.2]}   # paths relative to the library file
std::vector<LibraryEntry> load_library(const std::string& path);
// Writes a library file listing `primitive_paths` (as given) with their queries, atomically.
void save_library(const std::string& path, const std::vector<std::string>& primitive_paths,
                  const std::vector<Eigen::VectorXd>& queries);

struct GeneralizerOptions {
  // Kernel width in units of the mean nearest-neighbour distance of the (normalized) queries;
  // unset: chosen by leave-one-out cross-validation from {0.5, 0.75, 1, 1.5, 2, 3, 4}.
  std::optional<double> width;
  // AL-DMP speed profile: taken from this entry (the paper's choice), or, unset, generalized
  // like the shape.
  std::optional<int> speed_from;
  // Queries outside the library's span (the bounding box of its queries, widened by this
  // fraction of its extent per axis) are refused unless allow_extrapolation.
  double span_margin = 0.05;
  bool allow_extrapolation = false;
};

class Generalizer {
 public:
  // Throws aldmp::Error naming the entry unless all entries share kind, dofs, basis (centers
  // and widths), gains, scaling and metric, every query has the same dimension and is finite,
  // there are at least 2 entries, and speed_from is a valid index.
  Generalizer(std::vector<LibraryEntry> entries, GeneralizerOptions options = {});

  // The primitive for `query`: weights, start, goal, length, start tangent, duration (and the
  // speed profile, see options) by local linear regression with a Gaussian kernel. Throws
  // aldmp::Error for a query of the wrong dimension, non-finite, or outside the span.
  Primitive generalize(const Eigen::VectorXd& query, const std::string& name = "") const;

  // Whether `query` is inside the library's span (see GeneralizerOptions::span_margin).
  bool in_span(const Eigen::VectorXd& query) const;
  double width() const { return width_; }  // the kernel width in use (normalized units)
  int query_dimension() const { return static_cast<int>(lower_.size()); }
  const std::vector<LibraryEntry>& entries() const { return entries_; }

 private:
  Eigen::VectorXd predict(const Eigen::MatrixXd& parameters, const Eigen::VectorXd& query,
                          double width, int leave_out) const;
  // The kernel width: options.width, else by leave-one-out over the library.
  void choose_width();

  std::vector<LibraryEntry> entries_;
  GeneralizerOptions options_;
  Eigen::MatrixXd normalized_;  // entries x D, queries scaled to unit spread per axis
  Eigen::VectorXd center_, scale_, lower_, upper_;
  Eigen::MatrixXd parameters_;  // entries x P, the regressed parameter vectors
  double width_ = 1.0;
};

}  // namespace aldmp

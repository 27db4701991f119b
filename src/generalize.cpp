#include "aldmp/generalize.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include <yaml-cpp/yaml.h>
#include <Eigen/Cholesky>

#include "aldmp/error.hpp"
#include "aldmp/primitive_io.hpp"
#include "least_squares.hpp"

namespace aldmp {
namespace {

std::string folder_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string() : path.substr(0, slash + 1);
}

// The time-phase speed and acceleration profiles of `p` on a timing basis of `count` functions
// (least squares at 20 points per function over the clock): the entries of a library may have
// been fitted with different timing basis counts (FitOptions::timing_basis_count, automatic),
// and the regression needs one. Projected onto the largest count, the profile changes by the
// difference a finer basis can represent, far below the fit's own error.
Primitive with_timing_basis(const Primitive& p, int count) {
  const PrimitiveData& d = p.data();
  const Basis target = timing_basis_of(p.basis(), count, d.gains.alpha_x);
  const int samples = 20 * count + 1;
  detail::BandedLeastSquares fit(count, 2);
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(count);
  for (int i = 0; i < samples; ++i) {
    const double x_t = std::exp(-d.gains.alpha_x * static_cast<double>(i) / (samples - 1));
    const BasisSpan span = target.evaluate(x_t, phi.data());
    const double values[2] = {p.speed_at(x_t) / d.speed_reference,
                              p.acceleration_at(x_t) / d.accel_reference};
    fit.add_row(span, phi.data(), values, 1.0);
  }
  const Eigen::MatrixXd weights = fit.solve();
  PrimitiveData out = d;
  out.speed_weights = weights.col(0);
  out.accel_weights = weights.col(1);
  return Primitive(std::move(out));
}

std::string number(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.17g", value);
  return buffer;
}

// The parameters that are regressed, flattened: weights, start, goal, duration, then for the
// AL-DMP length, start tangent, speed and acceleration profiles with their references.
Eigen::VectorXd flatten(const Primitive& p) {
  const PrimitiveData& d = p.data();
  const Eigen::Index dofs = p.dofs();
  const Eigen::Index n = p.basis_count();
  const Eigen::Index n_t = d.speed_weights.size();
  const bool al = p.kind() == Kind::kAlDmp;
  Eigen::VectorXd v(dofs * n + 2 * dofs + 1 + (al ? 3 + dofs + 2 * n_t : 0));
  Eigen::Index at = 0;
  for (Eigen::Index j = 0; j < dofs; ++j) {
    v.segment(at, n) = d.weights.row(j).transpose();
    at += n;
  }
  v.segment(at, dofs) = d.start;
  at += dofs;
  v.segment(at, dofs) = d.goal;
  at += dofs;
  v[at++] = d.duration;
  if (al) {
    v[at++] = d.length;
    v.segment(at, dofs) = d.start_tangent;
    at += dofs;
    v.segment(at, n_t) = d.speed_weights;
    at += n_t;
    v.segment(at, n_t) = d.accel_weights;
    at += n_t;
    v[at++] = d.speed_reference;
    v[at++] = d.accel_reference;
  }
  return v;
}

PrimitiveData unflatten(const Eigen::VectorXd& v, const PrimitiveData& like) {
  PrimitiveData d = like;
  const Eigen::Index dofs = like.start.size();
  const Eigen::Index n = like.centers.size();
  Eigen::Index at = 0;
  for (Eigen::Index j = 0; j < dofs; ++j) {
    d.weights.row(j) = v.segment(at, n).transpose();
    at += n;
  }
  d.start = v.segment(at, dofs);
  at += dofs;
  d.goal = v.segment(at, dofs);
  at += dofs;
  d.duration = v[at++];
  if (like.kind == Kind::kAlDmp) {
    d.length = v[at++];
    d.start_tangent = v.segment(at, dofs);
    at += dofs;
    const Eigen::Index n_t = like.speed_weights.size();
    d.speed_weights = v.segment(at, n_t);
    at += n_t;
    d.accel_weights = v.segment(at, n_t);
    at += n_t;
    d.speed_reference = v[at++];
    d.accel_reference = v[at++];
  }
  return d;
}

}  // namespace

std::vector<LibraryEntry> load_library(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw Error(path + ": cannot open (" + std::string(std::strerror(errno)) + ")");
  std::stringstream text;
  text << file.rdbuf();
  YAML::Node root;
  try {
    root = YAML::Load(text.str());
  } catch (const YAML::ParserException& e) {
    throw Error(path + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
  }
  const auto fail = [&](const YAML::Node& node, const std::string& what) {
    throw Error(path + ":" + std::to_string(node.Mark().line + 1) + ": " + what);
  };
  if (!root.IsMap() || !root["format"] || root["format"].as<std::string>("") != "aldmp-library/1") {
    throw Error(path + ": not a library file (expected 'format: aldmp-library/1')");
  }
  const YAML::Node entries = root["entries"];
  if (!entries || !entries.IsSequence() || entries.size() == 0) {
    fail(root, "entries: missing or empty (a list of {primitive: FILE, query: [..]})");
  }
  std::vector<LibraryEntry> out;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const YAML::Node entry = entries[i];
    const std::string key = "entries[" + std::to_string(i) + "]";
    if (!entry.IsMap() || !entry["primitive"] || !entry["primitive"].IsScalar()) {
      fail(entry, key + ".primitive: missing (the primitive file)");
    }
    if (!entry["query"] || !entry["query"].IsSequence() || entry["query"].size() == 0) {
      fail(entry, key + ".query: missing (a list of numbers)");
    }
    const YAML::Node query = entry["query"];
    Eigen::VectorXd q(static_cast<Eigen::Index>(query.size()));
    for (std::size_t k = 0; k < query.size(); ++k) {
      double value = 0.0;
      try {
        value = query[k].as<double>();
      } catch (const YAML::Exception&) {
        fail(query[k], key + ".query[" + std::to_string(k) + "]: '" + query[k].Scalar() +
                           "' is not a number");
      }
      if (!std::isfinite(value))
        fail(query[k], key + ".query[" + std::to_string(k) + "]: not finite");
      q[static_cast<Eigen::Index>(k)] = value;
    }
    std::string file_name = entry["primitive"].Scalar();
    if (file_name.empty() || file_name[0] != '/') file_name = folder_of(path) + file_name;
    out.push_back({load_primitive(file_name), q, file_name});
  }
  return out;
}

void save_library(const std::string& path, const std::vector<std::string>& primitive_paths,
                  const std::vector<Eigen::VectorXd>& queries) {
  if (primitive_paths.size() != queries.size() || primitive_paths.empty()) {
    throw Error(path + ": a library needs one query per primitive (" +
                std::to_string(primitive_paths.size()) + " primitives, " +
                std::to_string(queries.size()) + " queries)");
  }
  std::string text =
      "# aldmp library of primitives and their task parameters; docs/generalization.md\n";
  text += "format: aldmp-library/1\nentries:\n";
  for (std::size_t i = 0; i < queries.size(); ++i) {
    YAML::Emitter name;
    name << YAML::DoubleQuoted << primitive_paths[i];
    text += "  - {primitive: " + std::string(name.c_str()) + ", query: [";
    for (Eigen::Index k = 0; k < queries[i].size(); ++k) {
      if (!std::isfinite(queries[i][k])) {
        throw Error(path + ": query " + std::to_string(k) + " of " + primitive_paths[i] +
                    " is not finite");
      }
      text += (k ? ", " : "") + number(queries[i][k]);
    }
    text += "]}\n";
  }
  write_file_atomically(path, text);
}

namespace {

// Every entry like the first: kind, degrees of freedom, basis, gains, metric, query size.
void check_entries(const std::vector<LibraryEntry>& entries) {
  const LibraryEntry& first = entries.front();
  const PrimitiveData& a = first.primitive.data();
  const Eigen::Index dimension = first.query.size();
  if (dimension < 1) throw Error("generalizer: " + first.source + ": empty query");
  for (const LibraryEntry& e : entries) {
    const PrimitiveData& b = e.primitive.data();
    const std::string who =
        "generalizer: " + (e.source.empty() ? e.primitive.name() : e.source) + ": ";
    if (b.kind != a.kind) {
      throw Error(who + "kind " + std::string(to_string(b.kind)) + " differs from " +
                  std::string(to_string(a.kind)) + " of " + first.source);
    }
    if (e.primitive.dofs() != first.primitive.dofs()) {
      throw Error(who + std::to_string(e.primitive.dofs()) + " degrees of freedom, " +
                  first.source + " has " + std::to_string(first.primitive.dofs()));
    }
    if (e.primitive.basis_count() != first.primitive.basis_count() || b.centers != a.centers ||
        b.widths != a.widths) {
      throw Error(who + "basis of " + std::to_string(e.primitive.basis_count()) +
                  " functions differs from that of " + first.source + " (" +
                  std::to_string(first.primitive.basis_count()) + ")");
    }
    if (!(b.gains == a.gains) || b.scaling != a.scaling) {
      throw Error(who + "gains or forcing scaling differ from " + first.source);
    }
    if (b.kind == Kind::kAlDmp && b.metric != a.metric)
      throw Error(who + "metric differs from " + first.source);
    if (e.query.size() != dimension) {
      throw Error(who + "query has " + std::to_string(e.query.size()) + " values, " + first.source +
                  "'s has " + std::to_string(dimension));
    }
    if (!e.query.allFinite()) throw Error(who + "query is not finite");
  }
}

// AL-DMPs: one timing for all, time-phase ones with as many timing basis functions each.
void align_timing(std::vector<LibraryEntry>& entries) {
  const LibraryEntry& first = entries.front();
  const PrimitiveData& a = first.primitive.data();
  if (a.kind != Kind::kAlDmp) return;
  int timing_count = 0;
  for (const LibraryEntry& e : entries) {
    const PrimitiveData& b = e.primitive.data();
    if (b.timing != a.timing) {
      throw Error("generalizer: " + (e.source.empty() ? e.primitive.name() : e.source) +
                  ": timing " + std::string(to_string(b.timing)) + " differs from " +
                  std::string(to_string(a.timing)) + " of " + first.source);
    }
    timing_count = std::max(timing_count, static_cast<int>(b.speed_weights.size()));
  }
  for (LibraryEntry& e : entries) {
    if (a.timing == Timing::kTimePhase && e.primitive.data().speed_weights.size() != timing_count) {
      e.primitive = with_timing_basis(e.primitive, timing_count);
    }
  }
}

}  // namespace

Generalizer::Generalizer(std::vector<LibraryEntry> entries, GeneralizerOptions options)
    : entries_(std::move(entries)), options_(options) {
  const int count = static_cast<int>(entries_.size());
  if (count < 2)
    throw Error("generalizer: at least 2 primitives are needed, got " + std::to_string(count));
  check_entries(entries_);
  align_timing(entries_);
  const LibraryEntry& first = entries_.front();
  const Eigen::Index dimension = first.query.size();
  if (options_.speed_from && (*options_.speed_from < 0 || *options_.speed_from >= count)) {
    throw Error("generalizer: speed_from " + std::to_string(*options_.speed_from) +
                " is not an entry (0.." + std::to_string(count - 1) + ")");
  }
  if (options_.width && !(*options_.width > 0.0))
    throw Error("generalizer: kernel width must be positive");

  Eigen::MatrixXd queries(count, dimension);
  for (int i = 0; i < count; ++i) queries.row(i) = entries_[i].query.transpose();
  lower_ = queries.colwise().minCoeff().transpose();
  upper_ = queries.colwise().maxCoeff().transpose();
  center_ = queries.colwise().mean().transpose();
  scale_ = (upper_ - lower_).cwiseMax(1e-12);
  normalized_ =
      (queries.rowwise() - center_.transpose()).array().rowwise() / scale_.transpose().array();
  parameters_.resize(count, flatten(first.primitive).size());
  for (int i = 0; i < count; ++i) parameters_.row(i) = flatten(entries_[i].primitive).transpose();
  choose_width();
}

void Generalizer::choose_width() {
  const int count = static_cast<int>(entries_.size());
  // Widths are in units of the mean nearest-neighbour distance of the normalized queries.
  double nearest_sum = 0.0;
  for (int i = 0; i < count; ++i) {
    double nearest = INFINITY;
    for (int k = 0; k < count; ++k) {
      if (k != i) nearest = std::min(nearest, (normalized_.row(i) - normalized_.row(k)).norm());
    }
    nearest_sum += nearest;
  }
  const double spacing = std::max(nearest_sum / count, 1e-9);
  if (options_.width) {
    width_ = *options_.width * spacing;
  } else if (count < 3) {
    width_ = 1.5 * spacing;
  } else {
    // Leave-one-out: the width whose predictions of each left-out entry are best, with every
    // parameter measured in units of its spread over the library.
    Eigen::VectorXd spread =
        (parameters_.rowwise() - parameters_.colwise().mean()).cwiseAbs().colwise().maxCoeff();
    spread = spread.cwiseMax(1e-12 * (1.0 + spread.maxCoeff()));
    double best = INFINITY;
    for (double candidate : {0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0}) {
      double error = 0.0;
      for (int i = 0; i < count; ++i) {
        const Eigen::VectorXd predicted =
            predict(parameters_, normalized_.row(i).transpose(), candidate * spacing, i);
        error +=
            ((predicted - parameters_.row(i).transpose()).array() / spread.array()).square().sum();
      }
      if (error < best) {
        best = error;
        width_ = candidate * spacing;
      }
    }
  }
}

// Local linear regression at a normalized query: weighted least squares of the parameters on
// [1, q_i - q] with Gaussian weights exp(-|q_i - q|^2 / (2 width^2)); the intercept is the
// prediction. A small ridge on the slopes keeps it defined with few or collinear neighbours
// (it then tends to the kernel-weighted mean).
Eigen::VectorXd Generalizer::predict(const Eigen::MatrixXd& parameters,
                                     const Eigen::VectorXd& query, double width,
                                     int leave_out) const {
  const int count = static_cast<int>(normalized_.rows());
  const Eigen::Index dimension = normalized_.cols();
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(dimension + 1, dimension + 1);
  Eigen::MatrixXd right = Eigen::MatrixXd::Zero(dimension + 1, parameters.cols());
  double total = 0.0;
  for (int i = 0; i < count; ++i) {
    if (i == leave_out) continue;
    Eigen::VectorXd x(dimension + 1);
    x[0] = 1.0;
    x.tail(dimension) = normalized_.row(i).transpose() - query;
    const double weight = std::exp(-0.5 * x.tail(dimension).squaredNorm() / (width * width));
    normal += weight * x * x.transpose();
    right += weight * x * parameters.row(i);
    total += weight;
  }
  if (!(total > 1e-300)) {  // far from every entry: the nearest one
    int nearest = 0;
    double distance = INFINITY;
    for (int i = 0; i < count; ++i) {
      const double d = (normalized_.row(i).transpose() - query).norm();
      if (i != leave_out && d < distance) {
        distance = d;
        nearest = i;
      }
    }
    return parameters.row(nearest).transpose();
  }
  for (Eigen::Index k = 1; k <= dimension; ++k) normal(k, k) += 1e-6 * total;
  const Eigen::MatrixXd beta = normal.ldlt().solve(right);
  return beta.row(0).transpose();
}

bool Generalizer::in_span(const Eigen::VectorXd& query) const {
  if (query.size() != lower_.size()) return false;
  for (Eigen::Index k = 0; k < query.size(); ++k) {
    const double margin =
        options_.span_margin * (upper_[k] - lower_[k]) + 1e-12 * (1.0 + std::abs(upper_[k]));
    if (query[k] < lower_[k] - margin || query[k] > upper_[k] + margin) return false;
  }
  return true;
}

Primitive Generalizer::generalize(const Eigen::VectorXd& query, const std::string& name) const {
  if (query.size() != lower_.size()) {
    throw Error("generalize: the query has " + std::to_string(query.size()) +
                " values, the library's " + std::to_string(lower_.size()));
  }
  if (!query.allFinite()) throw Error("generalize: the query is not finite");
  if (!options_.allow_extrapolation && !in_span(query)) {
    const auto list = [](const Eigen::VectorXd& v) {
      std::string text = "[";
      for (Eigen::Index k = 0; k < v.size(); ++k) {
        char buffer[32];
        std::snprintf(buffer, sizeof buffer, "%.6g", v[k]);
        text += (k ? ", " : "") + std::string(buffer);
      }
      return text + "]";
    };
    throw Error("generalize: query " + list(query) + " is outside the library's span " +
                list(lower_) + " .. " + list(upper_) + " (+" +
                std::to_string(static_cast<int>(100 * options_.span_margin)) +
                " %); extrapolation is refused (allow it explicitly)");
  }
  const Eigen::VectorXd normalized = (query - center_).array() / scale_.array();
  const Eigen::VectorXd predicted = predict(parameters_, normalized, width_, -1);
  PrimitiveData data = unflatten(predicted, entries_.front().primitive.data());
  data.name = name;
  if (data.kind == Kind::kAlDmp) {
    // A unit tangent in the metric (averaging shortens it).
    const double norm =
        std::sqrt((data.start_tangent.array().square() * data.metric.array()).sum());
    if (norm > 0.0) data.start_tangent /= norm;
    if (options_.speed_from) {
      // The paper's choice: the speed profile of one demonstration, as a function of the phase;
      // on a path of another length the times and accelerations scale with L.
      const PrimitiveData& source = entries_[*options_.speed_from].primitive.data();
      data.speed_weights = source.speed_weights;
      data.accel_weights = source.accel_weights;
      data.speed_reference = source.speed_reference;
      data.accel_reference = source.accel_reference * source.length / data.length;
      data.duration = source.duration * data.length / source.length;
    }
  }
  try {
    return Primitive(std::move(data));
  } catch (const Error& e) {
    throw Error(std::string("generalize: the regressed primitive is invalid (") + e.what() + ")");
  }
}

}  // namespace aldmp

#pragma once
// The parts of a primitive file shared by the joint-space and the pose format (written and read
// by primitive_io.cpp and pose_io.cpp): the root mapping, basis and gains, duration, weights,
// timing, speed profile.
#include <ostream>
#include <string>

#include <yaml-cpp/yaml.h>
#include <Eigen/Core>

#include "aldmp/primitive.hpp"
#include "yaml_values.hpp"

namespace aldmp::detail {

// "basis:" (count, centers, widths) and "gains:" lines.
void write_basis_and_gains(std::ostream& out, const PrimitiveData& d);
// "weights:" and one flow list per row.
void write_weights(std::ostream& out, const Eigen::MatrixXd& weights,
                   const std::string& comment = "");
// speed_reference, speed_weights, accel_reference, accel_weights.
void write_speed_profile(std::ostream& out, const PrimitiveData& d);

// The file's root mapping: text that is not YAML, or not a mapping, throws an Error naming
// `source` (and the line of a YAML error).
YAML::Node parse_mapping(const std::string& text, const std::string& source);
Kind read_kind(const YamlValues& r, const YAML::Node& root);
// Fills centers, widths and gains; returns the basis count.
int read_basis_and_gains(const YamlValues& r, const YAML::Node& root, PrimitiveData& d);
double read_duration(const YamlValues& r, const YAML::Node& root);
Eigen::MatrixXd read_weights(const YamlValues& r, const YAML::Node& root, int rows, int count,
                             const std::string& rows_are);
Timing read_timing(const YamlValues& r, const YAML::Node& root);
// Fills speed_reference, speed_weights, accel_reference, accel_weights: `count` weights each
// for arc-phase timing, the timing basis count (2..kMaxBasisCount, the same for both) for
// time-phase.
void read_speed_profile(const YamlValues& r, const YAML::Node& root, int count, Timing timing,
                        PrimitiveData& d);

}  // namespace aldmp::detail

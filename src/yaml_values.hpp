#pragma once
// Reading values from YAML nodes with errors "<source>:<line>: <key>: <problem>" (aldmp::Error):
// shared by the primitive files and the daemon configuration.
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string>

#include <yaml-cpp/yaml.h>
#include <Eigen/Core>

#include "aldmp/error.hpp"

namespace aldmp::detail {

class YamlValues {
 public:
  explicit YamlValues(std::string source) : source_(std::move(source)) {}

  const std::string& source() const { return source_; }

  [[noreturn]] void fail(const YAML::Node& node, const std::string& key,
                         const std::string& problem) const {
    std::ostringstream message;
    message << source_;
    if (node.IsDefined() && node.Mark().line >= 0) message << ":" << node.Mark().line + 1;
    message << ": " << key << ": " << problem;
    throw Error(message.str());
  }

  double real(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "expected a number");
    double value = 0.0;
    try {
      value = node.as<double>();
    } catch (const YAML::Exception&) {
      fail(node, key, "'" + node.Scalar() + "' is not a number");
    }
    if (!std::isfinite(value)) fail(node, key, "'" + node.Scalar() + "' is not finite");
    return value;
  }

  int integer(const YAML::Node& node, const std::string& key,
              int minimum = std::numeric_limits<int>::min(),
              int maximum = std::numeric_limits<int>::max()) const {
    if (!node.IsScalar()) fail(node, key, "expected an integer");
    long long value = 0;
    try {
      value = node.as<long long>();
    } catch (const YAML::Exception&) {
      fail(node, key, "'" + node.Scalar() + "' is not an integer");
    }
    if (value < minimum || value > maximum) {
      fail(node, key,
           "must be in " + std::to_string(minimum) + ".." + std::to_string(maximum) + ", got " +
               node.Scalar());
    }
    return static_cast<int>(value);
  }

  // parent[key], or an error naming `path`.key when it is missing (or parent is no mapping).
  YAML::Node required(const YAML::Node& parent, const std::string& key,
                      const std::string& path) const {
    if (!parent.IsMap()) fail(parent, path.empty() ? "document" : path, "expected a mapping");
    YAML::Node child = parent[key];
    if (!child.IsDefined() || child.IsNull())
      fail(parent, path.empty() ? key : path + "." + key, "missing (required key)");
    return child;
  }

  std::string text(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "expected a string");
    return node.Scalar();
  }

  // A list of finite numbers; of exactly `size` values unless size < 0 (then at least one).
  Eigen::VectorXd reals(const YAML::Node& node, const std::string& key,
                        Eigen::Index size = -1) const {
    if (!node.IsSequence() || (size < 0 && node.size() == 0))
      fail(node, key, "expected a list of numbers");
    if (size >= 0 && static_cast<Eigen::Index>(node.size()) != size) {
      fail(node, key, std::to_string(node.size()) + " values, expected " + std::to_string(size));
    }
    Eigen::VectorXd values(static_cast<Eigen::Index>(node.size()));
    for (std::size_t i = 0; i < node.size(); ++i) {
      values[static_cast<Eigen::Index>(i)] = real(node[i], key + "[" + std::to_string(i) + "]");
    }
    return values;
  }

 private:
  std::string source_;
};

// Writing: doubles with 17 significant digits (they read back exactly), flow lists, quoted text.
inline std::string number(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.17g", value);
  return buffer;
}

template <typename Vector>
std::string flow_list(const Vector& values) {
  std::string out = "[";
  for (Eigen::Index i = 0; i < values.size(); ++i) {
    if (i > 0) out += ", ";
    out += number(values[i]);
  }
  return out + "]";
}

inline std::string quoted(const std::string& text) {
  YAML::Emitter emitter;
  emitter << YAML::DoubleQuoted << text;
  return emitter.c_str();
}

}  // namespace aldmp::detail

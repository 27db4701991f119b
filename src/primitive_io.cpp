#include "aldmp/primitive_io.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "aldmp/envelope.hpp"
#include "aldmp/error.hpp"
#include "primitive_yaml.hpp"
#include "yaml_values.hpp"

namespace aldmp {
namespace {

using detail::flow_list;
using detail::number;
using detail::quoted;
using Reader = detail::YamlValues;

}  // namespace

std::string to_yaml(const Primitive& primitive) {
  const PrimitiveData& d = primitive.data();
  std::ostringstream out;
  out << "# aldmp movement primitive; schema: docs/primitive-format.md\n";
  out << "format: " << kPrimitiveFormat << "\n";
  out << "name: " << quoted(d.name) << "\n";
  out << "kind: " << to_string(d.kind) << "\n";
  out << "dofs: " << primitive.dofs() << "\n";
  detail::write_basis_and_gains(out, d);
  out << "scaling: " << to_string(d.scaling) << "\n";
  out << "start: " << flow_list(d.start) << "\n";
  out << "goal: " << flow_list(d.goal) << "\n";
  out << "duration: " << number(d.duration) << "\n";
  detail::write_weights(out, d.weights);
  if (d.kind == Kind::kAlDmp) {
    out << "length: " << number(d.length) << "\n";
    out << "timing: " << to_string(d.timing) << "\n";
    out << "metric: " << flow_list(d.metric) << "\n";
    out << "start_tangent: " << flow_list(d.start_tangent) << "\n";
    detail::write_speed_profile(out, d);
  }
  return out.str();
}

namespace detail {

void write_basis_and_gains(std::ostream& out, const PrimitiveData& d) {
  out << "basis:\n";
  out << "  count: " << d.centers.size() << "\n";
  out << "  centers: " << flow_list(d.centers) << "\n";
  out << "  widths: " << flow_list(d.widths) << "\n";
  out << "gains: {alpha_z: " << number(d.gains.alpha_z) << ", beta_z: " << number(d.gains.beta_z)
      << ", alpha_x: " << number(d.gains.alpha_x) << "}\n";
}

void write_weights(std::ostream& out, const Eigen::MatrixXd& weights, const std::string& comment) {
  out << "weights:" << (comment.empty() ? "" : "  # " + comment) << "\n";
  for (Eigen::Index j = 0; j < weights.rows(); ++j) {
    out << "  - " << flow_list(Eigen::VectorXd(weights.row(j).transpose())) << "\n";
  }
}

void write_speed_profile(std::ostream& out, const PrimitiveData& d) {
  out << "speed_reference: " << number(d.speed_reference) << "\n";
  out << "speed_weights: " << flow_list(d.speed_weights) << "\n";
  out << "accel_reference: " << number(d.accel_reference) << "\n";
  out << "accel_weights: " << flow_list(d.accel_weights) << "\n";
}

Kind read_kind(const YamlValues& r, const YAML::Node& root) {
  const std::string kind = r.text(r.required(root, "kind", ""), "kind");
  const auto parsed_kind = parse_kind(kind);
  if (!parsed_kind) r.fail(root["kind"], "kind", "'" + kind + "' is not al-dmp or dmp");
  return *parsed_kind;
}

int read_basis_and_gains(const YamlValues& r, const YAML::Node& root, PrimitiveData& d) {
  const YAML::Node basis = r.required(root, "basis", "");
  const int count = r.integer(r.required(basis, "count", "basis"), "basis.count");
  if (count < 2 || count > kMaxBasisCount) {
    r.fail(basis["count"], "basis.count",
           std::to_string(count) + " is outside [2, " + std::to_string(kMaxBasisCount) + "]");
  }
  d.centers = r.reals(r.required(basis, "centers", "basis"), "basis.centers", count);
  d.widths = r.reals(r.required(basis, "widths", "basis"), "basis.widths", count);
  const YAML::Node gains = r.required(root, "gains", "");
  d.gains.alpha_z = r.real(r.required(gains, "alpha_z", "gains"), "gains.alpha_z");
  d.gains.beta_z = r.real(r.required(gains, "beta_z", "gains"), "gains.beta_z");
  d.gains.alpha_x = r.real(r.required(gains, "alpha_x", "gains"), "gains.alpha_x");
  return count;
}

double read_duration(const YamlValues& r, const YAML::Node& root) {
  const double duration = r.real(r.required(root, "duration", ""), "duration");
  static_assert(kMinDuration == 1e-3 && kMaxDuration == 1e5, "the message below spells them");
  if (!(duration >= kMinDuration && duration <= kMaxDuration)) {
    r.fail(root["duration"], "duration",
           r.text(root["duration"], "duration") + " s is outside [0.001, 100000] s");
  }
  return duration;
}

Eigen::MatrixXd read_weights(const YamlValues& r, const YAML::Node& root, int rows, int count,
                             const std::string& rows_are) {
  const YAML::Node weights = r.required(root, "weights", "");
  if (!weights.IsSequence() || static_cast<int>(weights.size()) != rows) {
    r.fail(weights, "weights",
           "expected " + std::to_string(rows) + " lists (" + rows_are + ") of " +
               std::to_string(count) + " numbers");
  }
  Eigen::MatrixXd result(rows, count);
  for (int j = 0; j < rows; ++j) {
    result.row(j) = r.reals(weights[j], "weights[" + std::to_string(j) + "]", count).transpose();
  }
  return result;
}

Timing read_timing(const YamlValues& r, const YAML::Node& root) {
  const std::string timing = r.text(r.required(root, "timing", ""), "timing");
  const auto parsed_timing = parse_timing(timing);
  if (!parsed_timing)
    r.fail(root["timing"], "timing", "'" + timing + "' is not time-phase or arc-phase");
  return *parsed_timing;
}

void read_speed_profile(const YamlValues& r, const YAML::Node& root, int count, Timing timing,
                        PrimitiveData& d) {
  d.speed_reference = r.real(r.required(root, "speed_reference", ""), "speed_reference");
  const YAML::Node speed = r.required(root, "speed_weights", "");
  if (timing == Timing::kTimePhase) {
    // The timing basis has its own count: bounded before anything is read.
    if (!speed.IsSequence() || speed.size() < 2 ||
        speed.size() > static_cast<std::size_t>(kMaxBasisCount)) {
      r.fail(speed, "speed_weights",
             "expected a list of 2.." + std::to_string(kMaxBasisCount) +
                 " numbers (the timing basis count)");
    }
    count = static_cast<int>(speed.size());
  }
  d.speed_weights = r.reals(speed, "speed_weights", count);
  d.accel_reference = r.real(r.required(root, "accel_reference", ""), "accel_reference");
  d.accel_weights = r.reals(r.required(root, "accel_weights", ""), "accel_weights", count);
}

YAML::Node parse_mapping(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw Error(source + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
  }
  if (!root.IsMap()) throw Error(source + ": not a primitive file (expected a YAML mapping)");
  return root;
}

}  // namespace detail

namespace {

// The format key, one this reader knows; true for a version 1 file (whose timing is implied).
bool read_format_is_version1(const Reader& r, const YAML::Node& root) {
  const std::string format = r.text(r.required(root, "format", ""), "format");
  const bool version1 = format == kPrimitiveFormatV1;
  if (format != kPrimitiveFormat && !version1) {
    r.fail(root["format"], "format",
           "'" + format + "' is not supported (expected '" + kPrimitiveFormat + "' or '" +
               kPrimitiveFormatV1 + "')");
  }
  return version1;
}

// A pose file is refused by name here, before its keys read as unknown ones.
void check_joint_space(const Reader& r, const YAML::Node& root) {
  if (root["space"].IsDefined() && r.text(root["space"], "space") != "joint") {
    r.fail(root["space"], "space",
           "'" + root["space"].Scalar() +
               "': not a joint-space primitive (pose files load with "
               "load_pose_primitive() or load_any_primitive())");
  }
}

// Every top-level key is one of the format's: a misspelt key fails rather than being ignored.
void check_keys(const Reader& r, const YAML::Node& root, bool version1) {
  static const std::set<std::string> known = {"format",
                                              "name",
                                              "kind",
                                              "dofs",
                                              "basis",
                                              "gains",
                                              "scaling",
                                              "start",
                                              "goal",
                                              "duration",
                                              "weights",
                                              "length",
                                              "metric",
                                              "start_tangent",
                                              "speed_reference",
                                              "speed_weights",
                                              "accel_reference",
                                              "accel_weights",
                                              "fit",
                                              "timing",
                                              "space"};
  for (const auto& entry : root) {
    const std::string key = entry.first.Scalar();
    if (known.count(key) == 0 || (version1 && key == "timing")) {
      r.fail(entry.first, key,
             version1 && key == "timing" ? "not a key of " + std::string(kPrimitiveFormatV1) +
                                               " (its timing is arc-phase; write format " +
                                               kPrimitiveFormat + " to choose one)"
                                         : "unknown key");
    }
  }
}

}  // namespace

Primitive primitive_from_yaml(const std::string& text, const std::string& source) {
  const Reader r(source);
  const YAML::Node root = detail::parse_mapping(text, source);
  const bool version1 = read_format_is_version1(r, root);
  check_joint_space(r, root);
  check_keys(r, root, version1);
  PrimitiveData d;
  if (root["name"].IsDefined() && !root["name"].IsNull()) d.name = r.text(root["name"], "name");
  d.kind = detail::read_kind(r, root);
  const int dofs = r.integer(r.required(root, "dofs", ""), "dofs");
  if (dofs < 1 || dofs > kMaxDofs) {
    r.fail(root["dofs"], "dofs",
           std::to_string(dofs) + " is outside [1, " + std::to_string(kMaxDofs) + "]");
  }
  const int count = detail::read_basis_and_gains(r, root, d);
  const std::string scaling = r.text(r.required(root, "scaling", ""), "scaling");
  const auto parsed_scaling = parse_scaling(scaling);
  if (!parsed_scaling) {
    r.fail(root["scaling"], "scaling", "'" + scaling + "' is not fixed, goal-offset or similarity");
  }
  d.scaling = *parsed_scaling;
  d.start = r.reals(r.required(root, "start", ""), "start", dofs);
  d.goal = r.reals(r.required(root, "goal", ""), "goal", dofs);
  d.duration = detail::read_duration(r, root);
  d.weights = detail::read_weights(r, root, dofs, count, "one per degree of freedom");
  if (d.kind == Kind::kAlDmp) {
    // Version 1 files were fitted for the arc-phase speed profile (Eq. 25) and run with it.
    d.timing = Timing::kArcPhase;
    if (!version1) d.timing = detail::read_timing(r, root);
    d.length = r.real(r.required(root, "length", ""), "length");
    d.metric = r.reals(r.required(root, "metric", ""), "metric", dofs);
    d.start_tangent = r.reals(r.required(root, "start_tangent", ""), "start_tangent", dofs);
    detail::read_speed_profile(r, root, count, d.timing, d);
  }
  try {
    return Primitive(std::move(d));
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  }
}

namespace {

std::string folder_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash + 1);
}

// Temporaries are named ".<name>.aldmp-tmp-<pid>-XXXXXX" beside their target: the pid says
// whether the process that wrote one still runs (sweep_stale_temporaries).
constexpr const char* kTemporaryTag = ".aldmp-tmp-";

// Removes the temporaries in `folder` left by processes that no longer run (a batch killed
// before it renamed them). Best effort: what cannot be listed or removed stays.
void sweep_stale_temporaries(const std::string& folder) {
  DIR* listing = ::opendir(folder.c_str());
  if (listing == nullptr) return;
  const std::string prefix = folder.empty() || folder.back() == '/' ? folder : folder + "/";
  while (const dirent* entry = ::readdir(listing)) {
    const std::string name = entry->d_name;
    const auto tag = name.find(kTemporaryTag);
    if (name.empty() || name[0] != '.' || tag == std::string::npos) continue;
    const char* digits = name.c_str() + tag + std::strlen(kTemporaryTag);
    char* end = nullptr;
    const long pid = std::strtol(digits, &end, 10);
    if (end == digits || *end != '-' || pid <= 0) continue;
    if (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) {
      ::unlink((prefix + name).c_str());
    }
  }
  ::closedir(listing);
}

// Writes `contents` to a new temporary file beside `path` and returns its name; fsync'ed if
// `flush`. On failure nothing is left behind.
std::string write_temporary(const std::string& path, const std::string& contents, bool flush) {
  const auto slash = path.find_last_of('/');
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  std::string temporary = (slash == std::string::npos ? "" : path.substr(0, slash + 1)) + "." +
                          base + kTemporaryTag + std::to_string(::getpid()) + "-XXXXXX";
  const int fd = ::mkstemp(temporary.data());
  if (fd < 0) {
    throw Error(path + ": cannot create a temporary file in " + folder_of(path) + " (" +
                std::strerror(errno) + ")");
  }
  const auto fail = [&](const char* step) {
    const int saved = errno;
    ::close(fd);
    ::unlink(temporary.c_str());
    throw Error(path + ": " + step + " failed (" + std::strerror(saved) + ")");
  };
  std::size_t written = 0;
  while (written < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + written, contents.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("write");
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fchmod(fd, 0644) != 0) fail("chmod");
  if (flush && ::fsync(fd) != 0) fail("fsync");
  if (::close(fd) != 0) {
    const int saved = errno;
    ::unlink(temporary.c_str());
    throw Error(path + ": close failed (" + std::string(std::strerror(saved)) + ")");
  }
  return temporary;
}

void rename_over(const std::string& temporary, const std::string& path) {
  if (::rename(temporary.c_str(), path.c_str()) != 0) {
    const int saved = errno;
    ::unlink(temporary.c_str());
    throw Error(path + ": rename failed (" + std::string(std::strerror(saved)) + ")");
  }
}

}  // namespace

void write_file_atomically(const std::string& path, const std::string& contents) {
  rename_over(write_temporary(path, contents, true), path);
}

AtomicFileBatch::~AtomicFileBatch() {
  for (const Pending& p : pending_) ::unlink(p.temporary.c_str());
}

void AtomicFileBatch::add(const std::string& path, const std::string& contents) {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (swept_.insert(folder_of(path)).second) sweep_stale_temporaries(folder_of(path));
  }
  std::string temporary = write_temporary(path, contents, false);
  const std::lock_guard<std::mutex> lock(mutex_);
  pending_.push_back({std::move(temporary), path});
}

std::vector<AtomicFileBatch::Failure> AtomicFileBatch::commit() {
  const std::lock_guard<std::mutex> lock(mutex_);
  std::vector<Failure> failures;
  std::set<std::string> folders;
  for (const Pending& p : pending_) folders.insert(folder_of(p.target));
  std::set<std::string> unflushed;
  for (const std::string& folder : folders) {
    const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY);
    if (fd < 0 || ::syncfs(fd) != 0) unflushed.insert(folder);
    if (fd >= 0) ::close(fd);
  }
  for (const Pending& p : pending_) {
    try {
      if (unflushed.count(folder_of(p.target)) != 0) {
        ::unlink(p.temporary.c_str());
        throw Error(p.target + ": flushing " + folder_of(p.target) + " failed");
      }
      rename_over(p.temporary, p.target);
    } catch (const Error& e) {
      failures.push_back({p.target, e.what()});
    }
  }
  pending_.clear();
  return failures;
}

void save_primitive(const Primitive& primitive, const std::string& path) {
  write_file_atomically(path, to_yaml(primitive));
}

Primitive load_primitive(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw Error(path + ": cannot open (" + std::string(std::strerror(errno)) + ")");
  std::stringstream buffer;
  buffer << file.rdbuf();
  return primitive_from_yaml(buffer.str(), path);
}

}  // namespace aldmp

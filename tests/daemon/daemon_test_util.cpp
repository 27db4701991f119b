#include "daemon_test_util.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>

#include "aldmp/demonstration.hpp"
#include "aldmp/error.hpp"
#include "aldmp/executive/auth.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/lcmt_phase_command.hpp"
#include "aldmp/lcmt_target_command.hpp"

extern char** environ;

namespace aldmp::test {
namespace {

bool g_network_ready = false;
std::string g_network_note = "main() did not try";

bool write_text(const char* path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  return static_cast<bool>(out.flush());
}

}  // namespace

void enter_private_network() {
  if (unshare(CLONE_NEWNET) != 0) {
    const int root_error = errno;
    // Unprivileged: a user namespace in which we are root, owning a new network namespace
    // (what `unshare -rn` does).
    const uid_t uid = getuid();
    const gid_t gid = getgid();
    if (unshare(CLONE_NEWUSER | CLONE_NEWNET) != 0) {
      g_network_note = std::string("unshare(CLONE_NEWNET): ") + std::strerror(root_error) +
                       "; with CLONE_NEWUSER: " + std::strerror(errno);
      return;
    }
    write_text("/proc/self/setgroups", "deny");
    if (!write_text("/proc/self/uid_map", "0 " + std::to_string(uid) + " 1") ||
        !write_text("/proc/self/gid_map", "0 " + std::to_string(gid) + " 1")) {
      g_network_note = "cannot write the uid/gid map of the user namespace";
      return;
    }
  }
  if (std::system("ip link set lo up && ip route add 224.0.0.0/4 dev lo") != 0) {
    g_network_note = "'ip link set lo up && ip route add 224.0.0.0/4 dev lo' failed (iproute2?)";
    return;
  }
  g_network_ready = true;
  g_network_note.clear();
}

bool private_network_ready() { return g_network_ready; }
const std::string& private_network_note() { return g_network_note; }

std::string data_file(const std::string& name) { return std::string(ALDMP_DATA_DIR) + "/" + name; }

const Primitive& fitted(const std::string& csv, int basis, const std::string& name) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<Primitive>> cache;
  const std::string key = csv + "/" + std::to_string(basis) + "/" + name;
  std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[key];
  if (!slot) {
    FitOptions options;
    options.basis_count = basis;
    // The executive's tests start primitives from far poses within limits derived tightly from
    // the demonstrated motion; they test its translation-invariant start, i.e. fixed scaling
    // (under the default similarity scaling the turned and scaled shape can leave those limits,
    // and the supervisor rightly brakes: docs/design.md, "Spatial scaling").
    options.scaling = ForcingScaling::kFixed;
    options.name = name.empty() ? csv.substr(0, csv.find('.')) : name;
    slot = std::make_unique<Primitive>(fit(read_csv(data_file(csv)), options));
  }
  return *slot;
}

const PosePrimitive& fitted_pose(const std::string& name) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<PosePrimitive>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[name];
  if (!slot) {
    PoseFitOptions options;
    options.name = name;
    options.basis_count = 20;
    slot = std::make_unique<PosePrimitive>(
        fit_pose(read_pose_csv(std::string(ALDMP_SOURCE_DIR) + "/examples/poses/" + name + ".csv"),
                 options));
  }
  return *slot;
}

void put_pose(std::array<double, kMaxCommandDofs>& out, const Pose& pose) {
  const Eigen::Quaterniond& q = pose.orientation;
  const double values[kPoseValues] = {
      pose.position.x(), pose.position.y(), pose.position.z(), q.w(), q.x(), q.y(), q.z()};
  for (int j = 0; j < kPoseValues; ++j) out[static_cast<std::size_t>(j)] = values[j];
}

std::string temporary_folder(const std::string& tag) {
  std::string pattern = "/tmp/aldmp-" + tag + "-XXXXXX";
  if (mkdtemp(pattern.data()) == nullptr) throw Error("mkdtemp failed for " + pattern);
  return pattern;
}

RecordingSink::RecordingSink(int dofs, std::size_t capacity)
    : infos_(capacity),
      positions_(dofs, static_cast<Eigen::Index>(capacity)),
      velocities_(dofs, static_cast<Eigen::Index>(capacity)),
      accelerations_(dofs, static_cast<Eigen::Index>(capacity)),
      states_(capacity),
      speed_scales_(capacity),
      phases_(capacity) {}

void RecordingSink::publish(const Setpoint& setpoint, const SetpointInfo& info) noexcept {
  if (count_ < infos_.size()) {
    const auto i = static_cast<Eigen::Index>(count_);
    infos_[count_] = info;
    positions_.col(i) = setpoint.position;
    velocities_.col(i) = setpoint.velocity;
    accelerations_.col(i) = setpoint.acceleration;
    states_[count_] = setpoint.state;
    speed_scales_[count_] = setpoint.speed_scale;
    phases_[count_] = setpoint.phase;
    ++count_;
  }
  if (stop_ != nullptr && stop_count_ != 0 && count_ >= stop_count_) stop_->store(true);
}

std::vector<Sample> replay(const std::vector<Primitive>& primitives,
                           const ExecutiveOptions& options, const std::vector<Applied>& commands,
                           std::int64_t last_tick) {
  RecordingSink sink(primitives.front().dofs(), static_cast<std::size_t>(last_tick) + 1);
  Executive executive(primitives, options, sink);
  const std::int64_t period = executive.period_ns();
  executive.begin(0, 0);
  std::size_t next = 0;
  for (std::int64_t tick = 1; tick <= last_tick; ++tick) {
    // A command applied after tick T's setpoint is drained at the start of tick T + 1.
    for (; next < commands.size() && commands[next].tick == tick - 1; ++next) {
      if (!executive.submit(commands[next].command)) std::abort();
    }
    executive.tick(tick * period);
    CommandOutcome outcome;
    while (executive.outcomes().try_pop(outcome)) {
    }
  }
  std::vector<Sample> out;
  for (std::size_t i = 0; i < sink.size(); ++i) {
    Sample sample;
    sample.tick = sink.info(i).tick;
    sample.state = static_cast<int>(sink.state(i));
    sample.phase = sink.phase(i);
    sample.position = sink.position(i);
    sample.velocity = sink.velocity(i);
    sample.acceleration = sink.acceleration(i);
    out.push_back(std::move(sample));
  }
  return out;
}

double deviation(const std::vector<Sample>& run, const std::vector<Sample>& reference) {
  double worst = 0.0;
  for (const Sample& s : run) {
    const Sample& r = reference.at(static_cast<std::size_t>(s.tick - 1));
    worst = std::max({worst, (s.position - r.position).cwiseAbs().maxCoeff(),
                      (s.velocity - r.velocity).cwiseAbs().maxCoeff(),
                      (s.acceleration - r.acceleration).cwiseAbs().maxCoeff()});
  }
  return worst;
}

Continuity continuity(const std::vector<Sample>& samples, double period) {
  Continuity c;
  for (const Sample& s : samples) {
    c.position_step = std::max(c.position_step, period * s.velocity.cwiseAbs().maxCoeff());
    c.velocity_step = std::max(c.velocity_step, period * s.acceleration.cwiseAbs().maxCoeff());
  }
  for (std::size_t i = 1; i < samples.size(); ++i) {
    const Sample& a = samples[i - 1];
    const Sample& b = samples[i];
    if (b.tick != a.tick + 1) continue;
    c.position = std::max(
        c.position,
        (b.position - a.position - 0.5 * period * (a.velocity + b.velocity)).cwiseAbs().maxCoeff());
    c.velocity = std::max(
        c.velocity, (b.velocity - a.velocity - 0.5 * period * (a.acceleration + b.acceleration))
                        .cwiseAbs()
                        .maxCoeff());
  }
  return c;
}

Command make_command(CommandKind kind, std::int64_t sequence, double value) {
  Command c;
  c.kind = kind;
  c.sequence = sequence;
  c.value = value;
  return c;
}

Command make_start(std::int64_t sequence, int primitive, const double* goal, int dofs) {
  Command c = make_command(CommandKind::kStart, sequence);
  c.primitive = primitive;
  if (goal != nullptr) {
    c.has_goal = true;
    for (int j = 0; j < dofs; ++j) c.goal[static_cast<std::size_t>(j)] = goal[j];
  }
  return c;
}

Command make_goal(std::int64_t sequence, const Eigen::VectorXd& goal) {
  Command c = make_command(CommandKind::kSetGoal, sequence);
  c.has_goal = true;
  for (Eigen::Index j = 0; j < goal.size(); ++j) c.goal[static_cast<std::size_t>(j)] = goal[j];
  return c;
}

bool wait_for_tcp_port(int port) {
  for (int k = 0; k < 200; ++k) {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(port));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const bool listening = connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0;
    close(fd);
    if (listening) return true;
    usleep(50'000);
  }
  return false;
}

Child spawn(const std::vector<std::string>& argv, const std::string& log_file) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  Child child;
  child.log = log_file;
  const int error = posix_spawn(&child.pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (error != 0) throw Error("cannot start " + argv[0] + ": " + std::strerror(error));
  return child;
}

std::optional<int> wait_for(Child& child, double timeout_seconds) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                            std::chrono::duration<double>(timeout_seconds));
  while (true) {
    int status = 0;
    const pid_t done = waitpid(child.pid, &status, WNOHANG);
    if (done == child.pid) {
      child.pid = -1;
      if (WIFEXITED(status)) return WEXITSTATUS(status);
      if (WIFSIGNALED(status)) return -WTERMSIG(status);
      return std::nullopt;
    }
    if (std::chrono::steady_clock::now() >= deadline) {
      kill(child.pid, SIGKILL);
      waitpid(child.pid, &status, 0);
      child.pid = -1;
      return std::nullopt;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

int run_command(const std::vector<std::string>& argv, std::string& output, double timeout_seconds) {
  char log[] = "/tmp/aldmp-command-XXXXXX";
  const int fd = mkstemp(log);
  if (fd < 0) throw Error("mkstemp failed");
  close(fd);
  Child child = spawn(argv, log);
  const std::optional<int> code = wait_for(child, timeout_seconds);
  output = read_file(log);
  unlink(log);
  return code.value_or(-1000);
}

}  // namespace aldmp::test

namespace aldmp::test {
namespace {
void put(std::vector<std::uint8_t>& out, std::uint64_t value, int bytes) {
  for (int i = bytes - 1; i >= 0; --i) out.push_back(static_cast<std::uint8_t>(value >> (8 * i)));
}
void put_double(std::vector<std::uint8_t>& out, double value) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  put(out, bits, 8);
}
}  // namespace

std::vector<std::uint8_t> encode(const RawTarget& m) {
  std::vector<std::uint8_t> out;
  const std::int64_t hash = lcmt_target_command::getHash();
  put(out, static_cast<std::uint64_t>(m.wrong_fingerprint ? hash ^ 0x5a5a : hash), 8);
  put(out, static_cast<std::uint64_t>(m.utime), 8);
  put(out, static_cast<std::uint64_t>(m.sender), 8);
  put(out, static_cast<std::uint64_t>(m.sequence), 8);
  put(out, static_cast<std::uint8_t>(m.action), 1);
  put(out, static_cast<std::uint32_t>(m.primitive.size() + 1), 4);
  for (const char c : m.primitive) out.push_back(static_cast<std::uint8_t>(c));
  out.push_back(0);
  put(out, static_cast<std::uint32_t>(m.num_start), 4);
  for (const double v : m.start) put_double(out, v);
  put(out, static_cast<std::uint32_t>(m.num_goal), 4);
  for (const double v : m.goal) put_double(out, v);
  put(out, static_cast<std::uint32_t>(m.num_query), 4);
  for (const double v : m.query) put_double(out, v);
  out.resize(out.size() + kAuthTrailerBytes, 0);  // unsigned: session, key_id, mac all zero
  out.resize(out.size() - std::min(m.drop_last, out.size()));
  return out;
}

std::vector<std::uint8_t> encode_phase(std::int64_t sender, std::int64_t sequence,
                                       std::int8_t action, double value, bool wrong_fingerprint,
                                       std::size_t drop_last) {
  std::vector<std::uint8_t> out;
  const std::int64_t hash = lcmt_phase_command::getHash();
  put(out, static_cast<std::uint64_t>(wrong_fingerprint ? hash ^ 0x5a5a : hash), 8);
  put(out, 0, 8);
  put(out, static_cast<std::uint64_t>(sender), 8);
  put(out, static_cast<std::uint64_t>(sequence), 8);
  put(out, static_cast<std::uint8_t>(action), 1);
  put_double(out, value);
  out.resize(out.size() + kAuthTrailerBytes, 0);  // unsigned
  out.resize(out.size() - std::min(drop_last, out.size()));
  return out;
}

long resident_kb(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::strtol(line.c_str() + 6, nullptr, 10);
  }
  return -1;
}

double distance_to_polyline(const Eigen::VectorXd& point, const Eigen::MatrixXd& path) {
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 1; i < path.rows(); ++i) {
    const Eigen::VectorXd a = path.row(i - 1).transpose(), b = path.row(i).transpose();
    const Eigen::VectorXd ab = b - a;
    const double length2 = ab.squaredNorm();
    const double u = length2 > 0.0 ? std::clamp((point - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
    best = std::min(best, (a + u * ab - point).norm());
  }
  return best;
}

}  // namespace aldmp::test

#include "daemon_test_util.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>

#include "aldmp/demonstration.hpp"
#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"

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
    options.name = name.empty() ? csv.substr(0, csv.find('.')) : name;
    slot = std::make_unique<Primitive>(fit(read_csv(data_file(csv)), options));
  }
  return *slot;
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

std::vector<Sample> replay(const std::vector<Primitive>& primitives, const StepperOptions& options,
                           const Eigen::VectorXd& initial, const std::vector<Applied>& commands,
                           std::int64_t last_tick) {
  std::vector<std::unique_ptr<Stepper>> steppers;
  for (const Primitive& p : primitives) {
    steppers.push_back(std::make_unique<Stepper>(p, options));
    steppers.back()->hold(initial.data());
  }
  int active = 0;
  double speed_scale = 1.0;
  Setpoint setpoint = steppers.front()->make_setpoint();
  std::vector<Sample> out;
  std::size_t next = 0;
  for (std::int64_t tick = 1; tick <= last_tick; ++tick) {
    for (; next < commands.size() && commands[next].tick == tick - 1; ++next) {
      const Command& c = commands[next].command;
      Stepper& s = *steppers[static_cast<std::size_t>(active)];
      switch (c.kind) {
        case CommandKind::kStart: {
          Stepper& n = *steppers[static_cast<std::size_t>(c.primitive)];
          if (&n != &s) n.set_speed_scale(speed_scale);
          n.start(setpoint.position.data(), setpoint.velocity.data(),
                  c.has_goal ? c.goal.data() : nullptr);
          active = c.primitive;
          break;
        }
        case CommandKind::kSetGoal: s.set_goal(c.goal.data()); break;
        case CommandKind::kPause: s.pause(); break;
        case CommandKind::kResume: s.resume(); break;
        case CommandKind::kStop: s.stop(); break;
        case CommandKind::kSpeed:
          s.set_speed_scale(c.value);
          speed_scale = c.value;
          break;
        case CommandKind::kSeekPhase: s.seek_phase(c.value); break;
        case CommandKind::kSeekArcLength: s.seek_arc_length(c.value); break;
      }
    }
    steppers[static_cast<std::size_t>(active)]->step(setpoint);
    Sample sample;
    sample.tick = tick;
    sample.state = static_cast<int>(setpoint.state);
    sample.phase = setpoint.phase;
    sample.position = setpoint.position;
    sample.velocity = setpoint.velocity;
    sample.acceleration = setpoint.acceleration;
    out.push_back(std::move(sample));
  }
  return out;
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
    c.position = std::max(c.position, (b.position - a.position - 0.5 * period * (a.velocity + b.velocity))
                                          .cwiseAbs()
                                          .maxCoeff());
    c.velocity = std::max(c.velocity, (b.velocity - a.velocity -
                                       0.5 * period * (a.acceleration + b.acceleration))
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

Child spawn(const std::vector<std::string>& argv, const std::string& log_file) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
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

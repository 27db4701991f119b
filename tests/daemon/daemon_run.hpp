#pragma once
// One aldmpd process started by a test, and an LCM client next to it over udpm inside the test
// binary's private network namespace (main.cpp). Shared by the process tests.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include "aldmp/executive/executive_node.hpp"
#include "aldmp/lcmt_phase_command.hpp"
#include "aldmp/lcmt_setpoint.hpp"
#include "aldmp/lcmt_status.hpp"
#include "aldmp/lcmt_target_command.hpp"
#include "aldmp/primitive_io.hpp"
#include "daemon_test_util.hpp"

namespace aldmp::test {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// One aldmpd process and an LCM client next to it.
class DaemonRun {
 public:
  // A stall of the machine longer than the catch-up limit would make the motion lose time
  // and differ from the offline replay: the tests allow 1 s.
  explicit DaemonRun(const std::string& tag,
                     const std::string& config_text = "status_rate: 20\nmax_catch_up_ticks: 1000\n",
                     const std::vector<std::string>& prefix = {},
                     const std::vector<std::string>& extra_arguments = {},
                     const std::string& url = kUdpmUrl, const std::string& channel_prefix = "",
                     const std::string& csv = "curve2d.csv")
      : folder_(temporary_folder(tag)), lcm_(url), prefix_(channel_prefix) {
    std::filesystem::permissions(folder_, std::filesystem::perms::all);  // readable by nobody
    const std::string primitive =
        folder_ + "/" + std::filesystem::path(csv).stem().string() + ".yaml";
    save_primitive(fitted(csv), primitive);
    std::ofstream(folder_ + "/aldmpd.yaml") << config_text;
    // Lambda subscriptions: LCM's member-function ones crash under GCC's -fsanitize=vptr.
    lcm_.subscribe<lcmt_setpoint>(prefix_ + "ALDMP_SETPOINT",
                                  [this](const lcm::ReceiveBuffer* b, const std::string& c,
                                         const lcmt_setpoint* m) { on_setpoint(b, c, m); });
    lcm_.subscribe<lcmt_status>(prefix_ + "ALDMP_STATUS",
                                [this](const lcm::ReceiveBuffer* b, const std::string& c,
                                       const lcmt_status* m) { on_status(b, c, m); });
    std::vector<std::string> argv = prefix;
    for (const std::string& a :
         {std::string(ALDMPD), std::string("--config"), folder_ + "/aldmpd.yaml",
          std::string("--primitive"), primitive, std::string("--lcm-url"), url}) {
      argv.push_back(a);
    }
    for (const std::string& a : extra_arguments) argv.push_back(a);
    daemon_ = spawn(argv, folder_ + "/aldmpd.log");
  }
  ~DaemonRun() {
    if (daemon_.pid > 0) {
      kill(daemon_.pid, SIGKILL);
      wait_for(daemon_, 5);
    }
    std::filesystem::remove_all(folder_);
  }

  const std::string& folder() const { return folder_; }
  pid_t pid() const { return daemon_.pid; }
  std::int64_t sender() const { return sender_; }
  void set_sender(std::int64_t sender, std::int64_t sequence = 0) {
    sender_ = sender;
    sequence_ = sequence;
    acks_.clear();
  }
  void set_next_sequence(std::int64_t next) { sequence_ = next - 1; }
  std::vector<Sample> samples() const {
    std::vector<Sample> out;
    for (const auto& r : setpoints) out.push_back(r.sample);
    return out;
  }
  bool alive() {
    int status = 0;
    return daemon_.pid > 0 && waitpid(daemon_.pid, &status, WNOHANG) == 0;
  }
  // Raw bytes on a command channel.
  void publish_raw(const std::string& channel, const std::vector<std::uint8_t>& bytes) {
    lcm_.publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
  }
  lcm::LCM& lcm() { return lcm_; }
  std::string log() const { return read_file(folder_ + "/aldmpd.log"); }

  void pump(double seconds) {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(seconds));
    while (Clock::now() < until) lcm_.handleTimeout(2);
  }
  template <typename Predicate>
  bool pump_until(Predicate done, double timeout) {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(timeout));
    while (!done()) {
      if (Clock::now() >= until) return false;
      lcm_.handleTimeout(2);
    }
    return true;
  }
  bool wait_until_up() {
    return pump_until([&] { return statuses_ > 0; }, 10.0);
  }

  std::int64_t send_start(const std::string& primitive) {
    lcmt_target_command m = target(lcmt_target_command::START, {});
    m.primitive = primitive;
    acks_.erase(m.sequence);  // a sequence used again: its new fate only
    lcm_.publish(prefix_ + "ALDMP_TARGET", &m);
    return m.sequence;
  }
  std::int64_t send_goal(const std::vector<double>& goal) {
    const lcmt_target_command m = target(lcmt_target_command::SET_GOAL, goal);
    acks_.erase(m.sequence);
    lcm_.publish(prefix_ + "ALDMP_TARGET", &m);
    return m.sequence;
  }
  std::int64_t send_phase(std::int8_t action, double value = 0.0) {
    lcmt_phase_command m{};
    m.utime = 0;
    m.sender = sender_;
    m.sequence = ++sequence_;
    m.action = action;
    m.value = value;
    acks_.erase(m.sequence);
    lcm_.publish(prefix_ + "ALDMP_PHASE", &m);
    return m.sequence;
  }
  // Waits for the acknowledgement of `sequence`.
  std::optional<Ack> ack(std::int64_t sequence, double timeout = 3.0) {
    std::optional<Ack> found;
    pump_until(
        [&] {
          const auto it = acks_.find(sequence);
          if (it != acks_.end()) found = it->second;
          return found.has_value();
        },
        timeout);
    return found;
  }
  // SIGTERM (or another signal), then the exit code.
  // Sends `signal` (0: none) and waits (receiving) for the daemon to exit, at most 5 s.
  std::optional<int> stop(int signal = SIGTERM) {
    if (signal != 0) kill(daemon_.pid, signal);
    const auto until = Clock::now() + std::chrono::seconds(5);
    std::optional<int> code;
    while (Clock::now() < until) {
      lcm_.handleTimeout(5);  // keep receiving: the final status
      int status = 0;
      if (waitpid(daemon_.pid, &status, WNOHANG) == daemon_.pid) {
        daemon_.pid = -1;
        code = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
        break;
      }
    }
    pump(0.1);
    return code;
  }

  struct Received {
    Sample sample;
    Clock::time_point when;
    std::string robot_id;
    std::vector<std::string> joint_names;
  };
  std::vector<Received> setpoints;
  std::map<std::int64_t, Ack> acks_;  // this client's (by its sender), by sequence
  std::vector<Clock::time_point> status_times;
  lcmt_status last_status;
  int statuses_ = 0;
  bool final_status = false;

 private:
  lcmt_target_command target(std::int8_t action, std::vector<double> goal) {
    lcmt_target_command m{};
    m.utime = 0;
    m.sender = sender_;
    m.sequence = ++sequence_;
    m.action = action;
    m.num_start = 0;
    m.num_goal = static_cast<std::int32_t>(goal.size());
    m.num_query = 0;
    m.goal = std::move(goal);
    return m;
  }
  void on_setpoint(const lcm::ReceiveBuffer*, const std::string&, const lcmt_setpoint* m) {
    Received r;
    r.when = Clock::now();
    r.sample.tick = m->tick;
    r.sample.state = m->state;
    r.sample.sequence = m->sequence;
    r.sample.phase = m->phase;
    r.sample.position = Eigen::Map<const Eigen::VectorXd>(m->position.data(), m->num_dofs);
    r.sample.velocity = Eigen::Map<const Eigen::VectorXd>(m->velocity.data(), m->num_dofs);
    r.sample.acceleration = Eigen::Map<const Eigen::VectorXd>(m->acceleration.data(), m->num_dofs);
    r.robot_id = m->robot_id;
    r.joint_names = m->joint_names;
    setpoints.push_back(std::move(r));
  }
  void on_status(const lcm::ReceiveBuffer*, const std::string&, const lcmt_status* m) {
    for (const lcmt_ack& a : m->acks) {
      if (a.sender != sender_) continue;  // another client's
      Ack ack;
      ack.sender = a.sender;
      ack.sequence = a.sequence;
      ack.accepted = a.accepted != 0;
      ack.tick = a.tick;
      ack.code = static_cast<Rejection>(a.code);
      ack.command = a.command;
      ack.reason = a.reason;
      acks_[a.sequence] = ack;
    }
    last_status = *m;
    status_times.push_back(Clock::now());
    final_status = final_status || m->shutting_down != 0;
    ++statuses_;
  }

  std::string folder_;
  lcm::LCM lcm_;
  std::string prefix_;
  Child daemon_;
  std::int64_t sequence_ = 0;
  std::int64_t sender_ = 77;
};

// LCM's TCP service (the tcpq hub, LCM's own jar) on 127.0.0.1 at a port of this process,
// stopped when it goes out of scope.
class TcpHub {
 public:
  explicit TcpHub(const std::string& tag)
      : port_(7000 + static_cast<int>(getpid() % 2000)),
        child_(spawn({JAVA, "-cp", LCM_JAR, "lcm.lcm.TCPService", std::to_string(port_)},
                     temporary_folder(tag) + "/hub.log")),
        listening_(wait_for_tcp_port(port_)) {}
  ~TcpHub() {
    kill(child_.pid, SIGTERM);
    wait_for(child_, 5);
  }
  TcpHub(const TcpHub&) = delete;
  TcpHub& operator=(const TcpHub&) = delete;
  bool listening() const { return listening_; }
  std::string url() const { return "tcpq://127.0.0.1:" + std::to_string(port_); }
  pid_t pid() const { return child_.pid; }
  std::string log() const { return read_file(child_.log); }

 private:
  int port_;
  Child child_;
  bool listening_;
};

#define REQUIRE_NETWORK()       \
  if (!private_network_ready()) \
  GTEST_SKIP() << "no private network namespace: " << private_network_note()

// Every setpoint finite and within the limits the daemon reports in force: |v| and |a| within
// the velocity and acceleration limits, and no position step larger than v_max dt (+1e-12).
// Returns an empty string or what was violated first.
inline std::string check_bounded(const std::vector<Sample>& samples, const lcmt_status& status,
                                 double period = 1e-3) {
  const auto n = static_cast<std::size_t>(status.num_dofs);
  if (status.velocity_limit.size() != n || status.acceleration_limit.size() != n) {
    return "the status carries no limits";
  }
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const Sample& s = samples[i];
    if (!s.position.allFinite() || !s.velocity.allFinite() || !s.acceleration.allFinite() ||
        !std::isfinite(s.phase)) {
      return "non-finite setpoint at tick " + std::to_string(s.tick);
    }
    for (std::size_t j = 0; j < n; ++j) {
      const auto k = static_cast<Eigen::Index>(j);
      const double vmax = status.velocity_limit[j] * (1.0 + 1e-9);
      const double amax = status.acceleration_limit[j] * (1.0 + 1e-9);
      if (std::abs(s.velocity[k]) > vmax) {
        return "|v" + std::to_string(j) + "| = " + std::to_string(s.velocity[k]) + " > " +
               std::to_string(vmax) + " at tick " + std::to_string(s.tick);
      }
      if (std::abs(s.acceleration[k]) > amax) {
        return "|a" + std::to_string(j) + "| = " + std::to_string(s.acceleration[k]) + " > " +
               std::to_string(amax) + " at tick " + std::to_string(s.tick);
      }
      if (i > 0 && samples[i - 1].tick + 1 == s.tick) {
        const double step = std::abs(s.position[k] - samples[i - 1].position[k]);
        if (step > vmax * period + 1e-12) {
          return "position step " + std::to_string(step) + " > v_max dt at tick " +
                 std::to_string(s.tick);
        }
      }
    }
  }
  return "";
}

}  // namespace aldmp::test

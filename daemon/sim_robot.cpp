// aldmp_sim_robot: a simulated robot for tests and the demo. It follows aldmpd's setpoints
// with a first-order lag and publishes its measured state (lcmt_robot_state) at a fixed rate,
// from its own clock: before aldmpd publishes anything it already reports where it stands.
// Scripted disturbances: a hold (the robot stops where it is, as if blocked), a push (its
// position jumps by an offset and then follows again), silence (it stops publishing).
// With --driver iiwa or panda it speaks Drake's driver protocol instead (lcmtypes/drake/) and
// keeps the rules of drake-iiwa-driver and drake-franka-driver that a commander must respect:
// a stand-in for the real drivers in tests, with the lag's exact numbers.
#include <time.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "aldmp/demonstration.hpp"
#include "aldmp/lcmt_robot_state.hpp"
#include "aldmp/lcmt_setpoint.hpp"
#include "aldmp/wire_names.hpp"
#include "drake/lcmt_iiwa_command.hpp"
#include "drake/lcmt_iiwa_status.hpp"
#include "drake/lcmt_panda_command.hpp"
#include "drake/lcmt_panda_status.hpp"

namespace {

constexpr const char* kUsage =
    "usage: aldmp_sim_robot --initial P0,P1,... [--lcm-url URL] [--channel-prefix P]\n"
    "                       [--robot-id ID] [--rate HZ] [--lag SECONDS]\n"
    "                       [--hold-at T --hold-for D] [--push-at T --push D0,D1,...]\n"
    "                       [--silent-after T] [--duration T]\n"
    "                       [--driver aldmp|iiwa|panda] [--sync-samples N] [--expire S]\n"
    "                       [--measured-offset D0,D1,...] [--guide FILE.csv [--guide-at T]]\n"
    "\n"
    "A simulated robot: follows lcmt_setpoint on <P>ALDMP_SETPOINT with a first-order lag\n"
    "(time constant --lag, default 0.01 s; 0 = exactly) and publishes lcmt_robot_state on\n"
    "<P>ALDMP_ROBOT_STATE at --rate (default 1000 Hz) from --initial on. Times T are seconds\n"
    "since the first setpoint that was not idle (the first motion): --hold-at holds the robot\n"
    "where it is for --hold-for seconds; --push-at moves it by --push at once; --silent-after\n"
    "stops publishing (seconds since start). --duration ends the program (or SIGTERM, SIGINT).\n"
    "\n"
    "--driver iiwa: drake.lcmt_iiwa_status on <P>IIWA_STATUS at --rate (default 200 Hz, FRI's\n"
    "5 ms), drake.lcmt_iiwa_command from <P>IIWA_COMMAND, as drake-iiwa-driver: a command\n"
    "within 0.25 s of the first status aborts (exit 3), utime -1 means no command, the status'\n"
    "utime is -1 for the first --sync-samples statuses (default 200: its clock synchronization),\n"
    "joint_position_commanded is the last command (before one: the initial position);\n"
    "--measured-offset is added to joint_position_measured (an encoder's offset, FRI's filter).\n"
    "--driver panda: drake.lcmt_panda_status on <P>PANDA_STATUS at --rate (default 1000 Hz),\n"
    "drake.lcmt_panda_command from <P>PANDA_COMMAND, as drake-franka-driver in position mode:\n"
    "control_mode_expected must be position and only joint_position filled with every joint\n"
    "(else exit 3), a command whose utime is more than --expire (default 0.1 s) from the wall\n"
    "clock is dropped and the last one kept. Times T count from the first command that moves.\n"
    "--guide FILE.csv (any driver): an arm moved by hand. The robot ignores commands and\n"
    "follows the CSV's positions (t,q1..qN as data/*.csv, linear interpolation): at the first\n"
    "row until --guide-at T seconds after start (default 0.5), then the rows over their time,\n"
    "then at the last row. --initial defaults to the first row.\n"
    "At exit: one line with the statuses published and the commands taken and dropped.\n";

struct Options {
  std::string lcm_url;
  std::string prefix;
  std::string robot_id;
  std::vector<double> initial;
  double rate = 1000.0;
  double lag = 0.01;
  std::optional<double> hold_at, push_at, silent_after, duration;
  double hold_for = 0.0;
  std::vector<double> push;
  std::string driver = "aldmp";
  bool rate_given = false;
  int sync_samples = 200;
  double expire = 0.1;
  std::vector<double> measured_offset;
  std::string guide_file;
  double guide_at = 0.5;
  aldmp::Demonstration guide;  // read from guide_file
};

std::vector<double> numbers(const std::string& option, const std::string& text) {
  std::vector<double> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    char* end = nullptr;
    const double value = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !std::isfinite(value) || std::abs(value) > 1e6) {
      throw std::runtime_error(option + ": '" + item + "' is not a number in [-1e6, 1e6]");
    }
    out.push_back(value);
  }
  if (out.empty() || out.size() > 32) throw std::runtime_error(option + ": 1 to 32 values");
  return out;
}

double number(const std::string& option, const std::string& text, double low, double high) {
  const std::vector<double> values = numbers(option, text);
  if (values.size() != 1 || !(values[0] >= low && values[0] <= high)) {
    std::ostringstream message;
    message << option << ": '" << text << "' must be one number in [" << low << ", " << high << "]";
    throw std::runtime_error(message.str());
  }
  return values[0];
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error(word + " needs a value");
      return argv[++i];
    };
    if (word == "-h" || word == "--help") {
      std::cout << kUsage;
      std::exit(0);
    } else if (word == "--lcm-url") {
      o.lcm_url = value();
    } else if (word == "--channel-prefix") {
      o.prefix = value();
    } else if (word == "--robot-id") {
      o.robot_id = value();
    } else if (word == "--initial") {
      o.initial = numbers(word, value());
    } else if (word == "--rate") {
      o.rate = number(word, value(), 1.0, 10000.0);
      o.rate_given = true;
    } else if (word == "--lag") {
      o.lag = number(word, value(), 0.0, 10.0);
    } else if (word == "--hold-at") {
      o.hold_at = number(word, value(), 0.0, 1e6);
    } else if (word == "--hold-for") {
      o.hold_for = number(word, value(), 0.0, 1e6);
    } else if (word == "--push-at") {
      o.push_at = number(word, value(), 0.0, 1e6);
    } else if (word == "--push") {
      o.push = numbers(word, value());
    } else if (word == "--silent-after") {
      o.silent_after = number(word, value(), 0.0, 1e6);
    } else if (word == "--duration") {
      o.duration = number(word, value(), 0.0, 1e6);
    } else if (word == "--driver") {
      o.driver = value();
      if (o.driver != "aldmp" && o.driver != "iiwa" && o.driver != "panda")
        throw std::runtime_error("--driver: '" + o.driver + "' is not aldmp, iiwa or panda");
    } else if (word == "--sync-samples") {
      o.sync_samples = static_cast<int>(number(word, value(), 0.0, 1e6));
    } else if (word == "--measured-offset") {
      o.measured_offset = numbers(word, value());
    } else if (word == "--guide") {
      o.guide_file = value();
    } else if (word == "--guide-at") {
      o.guide_at = number(word, value(), 0.0, 1e6);
    } else if (word == "--expire") {
      o.expire = number(word, value(), 0.0, 10.0);
    } else {
      throw std::runtime_error("unknown argument '" + word + "'");
    }
  }
  if (!o.guide_file.empty()) {
    o.guide = aldmp::read_csv(o.guide_file);  // errors name the file, line and column
    if (o.guide.dofs() > 32) {
      throw std::runtime_error(o.guide_file + ": " + std::to_string(o.guide.dofs()) +
                               " position columns; at most 32");
    }
    const Eigen::VectorXd first = o.guide.positions.row(0);
    if (o.initial.empty()) o.initial.assign(first.data(), first.data() + first.size());
    if (o.initial.size() != static_cast<std::size_t>(o.guide.dofs())) {
      throw std::runtime_error("--initial has " + std::to_string(o.initial.size()) + " values, " +
                               o.guide_file + " has " + std::to_string(o.guide.dofs()) +
                               " position columns");
    }
  }
  if (o.initial.empty()) throw std::runtime_error("--initial is required (the robot's start pose)");
  if (o.push_at && o.push.size() != o.initial.size()) {
    throw std::runtime_error("--push needs as many values as --initial");
  }
  if (!o.measured_offset.empty() && o.measured_offset.size() != o.initial.size())
    throw std::runtime_error("--measured-offset needs as many values as --initial");
  if (o.driver == "iiwa" && !o.rate_given) o.rate = 200.0;
  return o;
}

std::int64_t monotonic_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
}
std::int64_t epoch_us() {
  timespec t{};
  clock_gettime(CLOCK_REALTIME, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1000000 + t.tv_nsec / 1000;
}

class Robot {
 public:
  explicit Robot(const Options& o)
      : o_(o), position_(o.initial), velocity_(o.initial.size(), 0.0) {}

  // aldmp's setpoints: the motion starts with the first that is not idle.
  void on_setpoint(const aldmp::lcmt_setpoint& m, double now) {
    if (static_cast<std::size_t>(m.num_dofs) != position_.size()) return;  // not for this robot
    commanded_ = m.position;
    if (!motion_start_ && m.state != aldmp::lcmt_setpoint::IDLE) motion_start_ = now;
  }
  // A driver's position command: the motion starts with the first that moves.
  void command(const double* position, double now) {
    if (!motion_start_ && !commanded_.empty() &&
        !std::equal(commanded_.begin(), commanded_.end(), position)) {
      motion_start_ = now;
    }
    commanded_.assign(position, position + position_.size());
  }

  void advance(double now, double dt) {
    if (!o_.guide_file.empty()) {
      follow_guide(now, dt);
      return;
    }
    const double since = motion_start_ ? now - *motion_start_ : -1.0;
    const bool held = o_.hold_at && since >= *o_.hold_at && since < *o_.hold_at + o_.hold_for;
    const double gain = o_.lag > 0.0 ? 1.0 - std::exp(-dt / o_.lag) : 1.0;
    for (std::size_t j = 0; j < position_.size(); ++j) {
      const double before = position_[j];
      if (!held && !commanded_.empty()) position_[j] += gain * (commanded_[j] - position_[j]);
      if (o_.push_at && !pushed_ && since >= *o_.push_at) position_[j] += o_.push[j];
      velocity_[j] = (position_[j] - before) / dt;
    }
    if (o_.push_at && since >= *o_.push_at) pushed_ = true;
  }

  // --guide: the guide's positions at now - guide_at, linearly interpolated, held at its ends.
  void follow_guide(double now, double dt) {
    const aldmp::Demonstration& g = o_.guide;
    const double t = g.time[0] + (now - o_.guide_at);
    while (row_ + 1 < g.samples() && g.time[row_ + 1] <= t) ++row_;
    const int next = std::min(row_ + 1, g.samples() - 1);
    const double span = g.time[next] - g.time[row_];
    const double w = span > 0.0 ? std::clamp((t - g.time[row_]) / span, 0.0, 1.0) : 0.0;
    for (std::size_t j = 0; j < position_.size(); ++j) {
      const auto c = static_cast<Eigen::Index>(j);
      const double before = position_[j];
      position_[j] = (1.0 - w) * g.positions(row_, c) + w * g.positions(next, c);
      velocity_[j] = dt > 0.0 ? (position_[j] - before) / dt : 0.0;
    }
  }

  const std::vector<double>& position() const { return position_; }
  const std::vector<double>& velocity() const { return velocity_; }
  // The last command, or the position before any.
  const std::vector<double>& commanded() const {
    return commanded_.empty() ? o_.initial : commanded_;
  }
  std::int32_t joints() const { return static_cast<std::int32_t>(position_.size()); }

 private:
  const Options& o_;
  std::vector<double> position_, velocity_, commanded_;
  std::optional<double> motion_start_;
  bool pushed_ = false;
  int row_ = 0;  // --guide: the row at or before the time
};

// What the robot says and hears: aldmp's protocol or a Drake driver's. A rule broken by the
// commander sets `abort` (the real drivers throw and exit); the loop ends with exit status 3.
class Protocol {
 public:
  Protocol(lcm::LCM& lcm, Robot& robot, const Options& o, double* now)
      : lcm_(lcm), robot_(robot), o_(o), now_(now) {}
  virtual ~Protocol() = default;
  Protocol(const Protocol&) = delete;
  Protocol& operator=(const Protocol&) = delete;
  // The state of time `utime` [us since the epoch].
  virtual void publish(std::int64_t utime) = 0;

  std::string abort;
  long statuses = 0, commands = 0, dropped = 0;

 protected:
  lcm::LCM& lcm_;
  Robot& robot_;
  const Options& o_;
  const double* now_;  // seconds since the start, of the last step
};

class AldmpProtocol final : public Protocol {
 public:
  AldmpProtocol(lcm::LCM& lcm, Robot& robot, const Options& o, double* now)
      : Protocol(lcm, robot, o, now),
        channel_(o.prefix + std::string(aldmp::wire::kRobotStateChannel)) {
    lcm.subscribe<aldmp::lcmt_setpoint>(
        o.prefix + std::string(aldmp::wire::kSetpointChannel),
        [this](const lcm::ReceiveBuffer*, const std::string&, const aldmp::lcmt_setpoint* m) {
          ++commands;
          robot_.on_setpoint(*m, *now_);
        });
  }
  void publish(std::int64_t utime) override {
    aldmp::lcmt_robot_state m;
    m.utime = utime;
    m.robot_id = o_.robot_id;
    m.num_dofs = robot_.joints();
    m.position = robot_.position();
    m.velocity = robot_.velocity();
    m.num_joint_names = 0;
    lcm_.publish(channel_, &m);
    ++statuses;
  }

 private:
  std::string channel_;
};

// drake-iiwa-driver's rules: no command within 0.25 s of the first status (the driver throws
// "First command received within guard time"), utime -1 is no command, a command must carry
// every joint; the status is stamped -1 until the clock synchronization has its samples.
class IiwaProtocol final : public Protocol {
 public:
  static constexpr double kStartGuard = 0.25;
  IiwaProtocol(lcm::LCM& lcm, Robot& robot, const Options& o, double* now)
      : Protocol(lcm, robot, o, now), channel_(o.prefix + "IIWA_STATUS") {
    lcm.subscribe<drake::lcmt_iiwa_command>(
        o.prefix + "IIWA_COMMAND", [this](const lcm::ReceiveBuffer*, const std::string&,
                                          const drake::lcmt_iiwa_command* m) { on_command(*m); });
  }
  void publish(std::int64_t utime) override {
    if (!first_status_) first_status_ = monotonic_ns();
    drake::lcmt_iiwa_status m;
    m.utime = statuses < o_.sync_samples ? -1 : utime;
    m.num_joints = robot_.joints();
    m.joint_position_measured = robot_.position();
    for (std::size_t j = 0; j < o_.measured_offset.size(); ++j)
      m.joint_position_measured[j] += o_.measured_offset[j];
    m.joint_velocity_estimated = robot_.velocity();
    m.joint_position_commanded = robot_.commanded();
    m.joint_position_ipo.assign(robot_.position().size(), std::nan(""));  // FRI: not commanding
    m.joint_torque_measured.assign(robot_.position().size(), 0.0);
    m.joint_torque_commanded.assign(robot_.position().size(), 0.0);
    m.joint_torque_external.assign(robot_.position().size(), 0.0);
    lcm_.publish(channel_, &m);
    ++statuses;
  }

 private:
  void on_command(const drake::lcmt_iiwa_command& m) {
    if (!first_status_ ||
        1e-9 * static_cast<double>(monotonic_ns() - *first_status_) < kStartGuard) {
      abort = "First command received within guard time.  Aborting.";
      return;
    }
    if (m.utime == -1) return;  // no command
    if (m.num_joints < robot_.joints()) {
      abort = "a command of " + std::to_string(m.num_joints) + " joints, the robot has " +
              std::to_string(robot_.joints());
      return;
    }
    ++commands;
    robot_.command(m.joint_position.data(), *now_);
  }

  std::string channel_;
  std::optional<std::int64_t> first_status_;
};

// drake-franka-driver's rules in position mode: control_mode_expected position, only
// joint_position filled, with every joint (the driver throws otherwise); a command whose utime
// is more than --expire from the wall clock is dropped and the last one kept.
class PandaProtocol final : public Protocol {
 public:
  PandaProtocol(lcm::LCM& lcm, Robot& robot, const Options& o, double* now)
      : Protocol(lcm, robot, o, now), channel_(o.prefix + "PANDA_STATUS") {
    lcm.subscribe<drake::lcmt_panda_command>(
        o.prefix + "PANDA_COMMAND", [this](const lcm::ReceiveBuffer*, const std::string&,
                                           const drake::lcmt_panda_command* m) { on_command(*m); });
  }
  void publish(std::int64_t utime) override {
    drake::lcmt_panda_status m;
    const std::size_t n = robot_.position().size();
    m.utime = epoch_us();
    m.num_joints = robot_.joints();
    m.joint_position = robot_.position();
    m.joint_position_desired = robot_.commanded();
    m.joint_velocity = robot_.velocity();
    m.joint_velocity_desired.assign(n, 0.0);
    m.joint_acceleration_desired.assign(n, 0.0);
    m.joint_torque.assign(n, 0.0);
    m.joint_torque_desired.assign(n, 0.0);
    m.joint_torque_external.assign(n, 0.0);
    m.control_command_success_rate = 1.0;
    m.robot_mode = commands > 0 ? 2 : 1;  // kMove, kIdle
    m.robot_utime = utime;
    m.control_mode = 0;
    lcm_.publish(channel_, &m);
    ++statuses;
  }

 private:
  void on_command(const drake::lcmt_panda_command& m) {
    if (m.control_mode_expected != drake::lcmt_panda_status::CONTROL_MODE_POSITION ||
        m.num_joint_velocity != 0 || m.num_joint_torque != 0) {
      abort = "control_mode_expected " + std::to_string(m.control_mode_expected) + " with " +
              std::to_string(m.num_joint_velocity) + " velocities and " +
              std::to_string(m.num_joint_torque) + " torques: not a position command";
      return;
    }
    if (std::abs(static_cast<double>(epoch_us() - m.utime)) > 1e6 * o_.expire) {
      ++dropped;  // "Leaving state position command at last known command"
      return;
    }
    if (m.num_joint_position != robot_.joints()) {
      abort = "Received command with unexpected num_joint_position (" +
              std::to_string(m.num_joint_position) + ")";
      return;
    }
    ++commands;
    robot_.command(m.joint_position.data(), *now_);
  }

  std::string channel_;
};

std::unique_ptr<Protocol> make_protocol(lcm::LCM& lcm, Robot& robot, const Options& o,
                                        double* now) {
  if (o.driver == "iiwa") return std::make_unique<IiwaProtocol>(lcm, robot, o, now);
  if (o.driver == "panda") return std::make_unique<PandaProtocol>(lcm, robot, o, now);
  return std::make_unique<AldmpProtocol>(lcm, robot, o, now);
}

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_signal(int) { g_stop = 1; }

int run(const Options& o) {
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  lcm::LCM lcm(o.lcm_url);
  if (!lcm.good()) throw std::runtime_error("cannot open LCM at '" + o.lcm_url + "'");
  Robot robot(o);
  const std::int64_t start = monotonic_ns();
  const auto seconds = [&](std::int64_t ns) { return 1e-9 * static_cast<double>(ns - start); };
  double now = 0.0;
  const std::unique_ptr<Protocol> protocol = make_protocol(lcm, robot, o, &now);
  const auto period = static_cast<std::int64_t>(std::llround(1e9 / o.rate));
  const std::int64_t epoch_at_start = epoch_us();
  std::int64_t deadline = start;
  std::int64_t last = start;
  while ((!o.duration || seconds(deadline) < *o.duration) && g_stop == 0) {
    deadline += period;
    timespec wake{static_cast<time_t>(deadline / 1000000000),
                  static_cast<long>(deadline % 1000000000)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &wake, nullptr);
    // Woken late (the machine was busy): the robot moved all along, so one step over the whole
    // time, stamped when it ends; never a burst of states computed after the fact for times
    // that have passed, each a period apart in motion but microseconds apart in their stamps.
    const std::int64_t woke = monotonic_ns();
    if (woke - deadline >= period) deadline = woke;
    now = seconds(deadline);
    while (lcm.handleTimeout(0) > 0) {
    }
    if (!protocol->abort.empty()) {
      std::cerr << "aldmp_sim_robot (" << o.driver << "): " << protocol->abort << "\n";
      return 3;
    }
    robot.advance(now, 1e-9 * static_cast<double>(deadline - last));
    last = deadline;
    if (o.silent_after && now >= *o.silent_after) continue;
    // Stamped with the time the state is of, as a driver stamps its measurements.
    protocol->publish(epoch_at_start + (deadline - start) / 1000);
  }
  std::cerr << "aldmp_sim_robot (" << o.driver << "): " << protocol->statuses
            << " statuses published, " << protocol->commands << " commands taken, "
            << protocol->dropped << " dropped\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(parse(argc, argv));
  } catch (const std::exception& e) {
    std::cerr << "aldmp_sim_robot: " << e.what() << "\n";
    return 2;
  }
}

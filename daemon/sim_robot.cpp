// aldmp_sim_robot: a simulated robot for tests and the demo. It follows aldmpd's setpoints
// with a first-order lag and publishes its measured state (lcmt_robot_state) at a fixed rate,
// from its own clock: before aldmpd publishes anything it already reports where it stands.
// Scripted disturbances: a hold (the robot stops where it is, as if blocked), a push (its
// position jumps by an offset and then follows again), silence (it stops publishing).
#include <time.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "aldmp/lcmt_robot_state.hpp"
#include "aldmp/lcmt_setpoint.hpp"
#include "aldmp/wire_names.hpp"

namespace {

constexpr const char* kUsage =
    "usage: aldmp_sim_robot --initial P0,P1,... [--lcm-url URL] [--channel-prefix P]\n"
    "                       [--robot-id ID] [--rate HZ] [--lag SECONDS]\n"
    "                       [--hold-at T --hold-for D] [--push-at T --push D0,D1,...]\n"
    "                       [--silent-after T] [--duration T]\n"
    "\n"
    "A simulated robot: follows lcmt_setpoint on <P>ALDMP_SETPOINT with a first-order lag\n"
    "(time constant --lag, default 0.01 s; 0 = exactly) and publishes lcmt_robot_state on\n"
    "<P>ALDMP_ROBOT_STATE at --rate (default 1000 Hz) from --initial on. Times T are seconds\n"
    "since the first setpoint that was not idle (the first motion): --hold-at holds the robot\n"
    "where it is for --hold-for seconds; --push-at moves it by --push at once; --silent-after\n"
    "stops publishing (seconds since start). --duration ends the program (default: SIGTERM).\n";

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
    } else {
      throw std::runtime_error("unknown argument '" + word + "'");
    }
  }
  if (o.initial.empty()) throw std::runtime_error("--initial is required (the robot's start pose)");
  if (o.push_at && o.push.size() != o.initial.size()) {
    throw std::runtime_error("--push needs as many values as --initial");
  }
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

  void on_setpoint(const aldmp::lcmt_setpoint& m, double now) {
    if (static_cast<std::size_t>(m.num_dofs) != position_.size()) return;  // not for this robot
    commanded_ = m.position;
    if (!motion_start_ && m.state != aldmp::lcmt_setpoint::IDLE) motion_start_ = now;
  }

  void advance(double now, double dt) {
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

  aldmp::lcmt_robot_state state(std::int64_t utime) const {
    aldmp::lcmt_robot_state m;
    m.utime = utime;
    m.robot_id = o_.robot_id;
    m.num_dofs = static_cast<std::int32_t>(position_.size());
    m.position = position_;
    m.velocity = velocity_;
    m.num_joint_names = 0;
    return m;
  }

 private:
  const Options& o_;
  std::vector<double> position_, velocity_, commanded_;
  std::optional<double> motion_start_;
  bool pushed_ = false;
};

int run(const Options& o) {
  lcm::LCM lcm(o.lcm_url);
  if (!lcm.good()) throw std::runtime_error("cannot open LCM at '" + o.lcm_url + "'");
  Robot robot(o);
  const std::int64_t start = monotonic_ns();
  const auto seconds = [&](std::int64_t ns) { return 1e-9 * static_cast<double>(ns - start); };
  lcm.subscribe<aldmp::lcmt_setpoint>(
      o.prefix + std::string(aldmp::wire::kSetpointChannel),
      [&](const lcm::ReceiveBuffer*, const std::string&, const aldmp::lcmt_setpoint* m) {
        robot.on_setpoint(*m, seconds(monotonic_ns()));
      });
  const std::string channel = o.prefix + std::string(aldmp::wire::kRobotStateChannel);
  const auto period = static_cast<std::int64_t>(std::llround(1e9 / o.rate));
  const std::int64_t epoch_at_start = epoch_us();
  std::int64_t deadline = start;
  std::int64_t last = start;
  while (!o.duration || seconds(deadline) < *o.duration) {
    deadline += period;
    timespec wake{static_cast<time_t>(deadline / 1000000000),
                  static_cast<long>(deadline % 1000000000)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &wake, nullptr);
    // Woken late (the machine was busy): the robot moved all along, so one step over the whole
    // time, stamped when it ends; never a burst of states computed after the fact for times
    // that have passed, each a period apart in motion but microseconds apart in their stamps.
    const std::int64_t now = monotonic_ns();
    if (now - deadline >= period) deadline = now;
    while (lcm.handleTimeout(0) > 0) {
    }
    robot.advance(seconds(deadline), 1e-9 * static_cast<double>(deadline - last));
    last = deadline;
    if (o.silent_after && seconds(deadline) >= *o.silent_after) continue;
    // Stamped with the time the state is of, as a driver stamps its measurements.
    const aldmp::lcmt_robot_state m = robot.state(epoch_at_start + (deadline - start) / 1000);
    lcm.publish(channel, &m);
  }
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

#pragma once
// Shared pieces of the daemon tests: the private network namespace the test binary enters
// (udpm never leaves it), fitted primitives, a recording setpoint sink, an offline replay of
// commands with a plain Stepper, continuity measures and child processes.
#include <sys/types.h>

#include <atomic>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "aldmp/executive/executive.hpp"
#include "aldmp/executive/pose_executive.hpp"
#include "aldmp/pose.hpp"
#include "aldmp/primitive.hpp"
#include "aldmp/stepper.hpp"

namespace aldmp::test {

// udpm inside the private network namespace made by main() (loopback only). A 2 MiB receive
// buffer (the kernel caps it at net.core.rmem_max) holds a few seconds of setpoints, so a test
// process descheduled on a loaded machine does not lose datagrams it is about to count.
inline constexpr const char* kUdpmUrl = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=2097152";

// Called once by main() before any thread exists: unshare(CLONE_NEWNET) (as root) or a user +
// network namespace (unprivileged), then loopback up with a multicast route.
void enter_private_network();
bool private_network_ready();
const std::string& private_network_note();  // why not, when not

std::string data_file(const std::string& name);
// Fits data/<csv> as an AL-DMP with `basis` functions and the given name (cached per key).
const Primitive& fitted(const std::string& csv, int basis = 30, const std::string& name = "");
// Fits examples/poses/<name>.csv as a pose primitive of 20 basis functions named `name` (cached).
const PosePrimitive& fitted_pose(const std::string& name);
// A pose as a command carries it: x, y, z, qw, qx, qy, qz.
void put_pose(std::array<double, kMaxCommandDofs>& out, const Pose& pose);
// A fresh folder under /tmp, removed by the caller if wanted.
std::string temporary_folder(const std::string& tag);

// Keeps every published setpoint (preallocated; publish() itself never allocates until the
// capacity is reached, after which it drops and counts).
class RecordingSink final : public SetpointSink {
 public:
  RecordingSink(int dofs, std::size_t capacity);
  void publish(const Setpoint& setpoint, const SetpointInfo& info) noexcept override;
  std::size_t size() const noexcept { return count_; }
  const SetpointInfo& info(std::size_t i) const { return infos_[i]; }
  Eigen::VectorXd position(std::size_t i) const {
    return positions_.col(static_cast<Eigen::Index>(i));
  }
  Eigen::VectorXd velocity(std::size_t i) const {
    return velocities_.col(static_cast<Eigen::Index>(i));
  }
  Eigen::VectorXd acceleration(std::size_t i) const {
    return accelerations_.col(static_cast<Eigen::Index>(i));
  }
  MotionState state(std::size_t i) const { return states_[i]; }
  double speed_scale(std::size_t i) const { return speed_scales_[i]; }
  double phase(std::size_t i) const { return phases_[i]; }
  // Raises `stop` once this many setpoints arrived (0: never).
  void stop_after(std::size_t count, std::atomic<bool>* stop) {
    stop_count_ = count;
    stop_ = stop;
  }

 private:
  std::vector<SetpointInfo> infos_;
  Eigen::MatrixXd positions_, velocities_, accelerations_;  // dofs x capacity
  std::vector<MotionState> states_;
  std::vector<double> speed_scales_, phases_;
  std::size_t count_ = 0;
  std::size_t stop_count_ = 0;
  std::atomic<bool>* stop_ = nullptr;
};

// Keeps every published pose setpoint and its info (reserve ahead for an allocation-free tick).
class RecordingPoseSink final : public PoseSetpointSink {
 public:
  void publish(const PoseSetpoint& setpoint, const SetpointInfo& info) noexcept override {
    setpoints.push_back(setpoint);
    infos.push_back(info);
  }
  void reserve(std::size_t count) {
    setpoints.reserve(count);
    infos.reserve(count);
  }
  std::vector<PoseSetpoint> setpoints;
  std::vector<SetpointInfo> infos;
};

// A setpoint as received, from any source (sink, LCM).
struct Sample {
  std::int64_t tick = 0;
  int state = 0;
  std::int64_t sequence = 0;
  double phase = 0.0;
  Eigen::VectorXd position, velocity, acceleration;
};

// An accepted command and the tick after which it was applied.
struct Applied {
  std::int64_t tick = 0;
  Command command;
};

// Replays commands through an Executive made with the same options, ticked by a synthetic clock
// (no LCM, no threads): each command is applied after its tick, as the daemon applied it.
// Returns the setpoints of ticks 1..last_tick (index = tick - 1).
std::vector<Sample> replay(const std::vector<Primitive>& primitives,
                           const ExecutiveOptions& options, const std::vector<Applied>& commands,
                           std::int64_t last_tick);

// Largest |difference| of position, velocity or acceleration between each sample of `run` and
// the sample of `reference` for the same tick (reference index = tick - 1, as replay() gives).
double deviation(const std::vector<Sample>& run, const std::vector<Sample>& reference);

// Largest deviation of consecutive samples (one tick apart) from the trapezoidal rule:
// position against velocity, and velocity against acceleration; a jump shows as a residual of
// its size. The steps say what is large: the largest per-tick change the motion itself makes.
struct Continuity {
  double position = 0.0;       // max |p1 - p0 - dt (v0 + v1) / 2|
  double velocity = 0.0;       // max |v1 - v0 - dt (a0 + a1) / 2|
  double position_step = 0.0;  // max |v| dt
  double velocity_step = 0.0;  // max |a| dt
};
Continuity continuity(const std::vector<Sample>& samples, double period);

// Distance from `point` to the polyline through the rows of `path` (samples x dofs).
double distance_to_polyline(const Eigen::VectorXd& point, const Eigen::MatrixXd& path);

// A command helper for tests that build them by hand.
Command make_command(CommandKind kind, std::int64_t sequence, double value = 0.0);
Command make_start(std::int64_t sequence, int primitive, const double* goal = nullptr,
                   int dofs = 0);
Command make_goal(std::int64_t sequence, const Eigen::VectorXd& goal);

// A child process with stdout and stderr to a file.
struct Child {
  pid_t pid = -1;
  std::string log;
};
Child spawn(const std::vector<std::string>& argv, const std::string& log_file);
// Exit code, or -(signal), or nullopt after the timeout (then the child is killed).
std::optional<int> wait_for(Child& child, double timeout_seconds);
std::string read_file(const std::string& path);
// Waits until something accepts TCP connections on 127.0.0.1:port (e.g. LCM's TCP service, the
// tcpq hub), for up to 10 s.
bool wait_for_tcp_port(int port);
// Runs a command to completion; returns its exit code and fills `output` (stdout + stderr).
int run_command(const std::vector<std::string>& argv, std::string& output,
                double timeout_seconds = 30);

}  // namespace aldmp::test

namespace aldmp::test {

// A target command written byte by byte, so that its counts can lie (lcmt_target_command's
// wire layout): the fingerprint, then the fields in order, big-endian.
struct RawTarget {
  std::int64_t utime = 0;
  std::int64_t sender = 1;
  std::int64_t sequence = 1;
  std::int8_t action = 1;  // START
  std::string primitive = "curve2d";
  std::int32_t num_start = 0;
  std::vector<double> start;  // written as given, whatever num_start says
  std::int32_t num_goal = 0;
  std::vector<double> goal;
  std::int32_t num_query = 0;
  std::vector<double> query;
  bool wrong_fingerprint = false;
  std::size_t drop_last = 0;  // bytes cut off the end
};
std::vector<std::uint8_t> encode(const RawTarget& m);
// A phase command (lcmt_phase_command), with the same options of corruption.
std::vector<std::uint8_t> encode_phase(std::int64_t sender, std::int64_t sequence,
                                       std::int8_t action, double value,
                                       bool wrong_fingerprint = false, std::size_t drop_last = 0);

// The bytes of a generated LCM message, as a typed publish sends them.
template <typename Message>
std::vector<std::uint8_t> bytes_of(const Message& message) {
  std::vector<std::uint8_t> out(static_cast<std::size_t>(message.getEncodedSize()));
  message.encode(out.data(), 0, static_cast<int>(out.size()));
  return out;
}

// Peak resident set size of a process now [kB] (VmRSS of /proc/PID/status), -1 if unknown.
long resident_kb(pid_t pid);

}  // namespace aldmp::test

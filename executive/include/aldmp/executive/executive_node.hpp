#pragma once
// The executive on LCM: the setpoint publisher the tick calls (encode into a preallocated
// buffer, raw publish), the command intake of the LCM thread (decode, validate, hand over
// wait-free) and the status it publishes. Wire types: lcmtypes/*.lcm.
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "aldmp/executive/auth.hpp"
#include "aldmp/executive/drake_driver.hpp"
#include "aldmp/executive/executive.hpp"
#include "aldmp/executive/realtime.hpp"
#include "aldmp/executive/setpoint_sender.hpp"
#include "aldmp/generalize.hpp"
#include "aldmp/lcmt_ack.hpp"
#include "aldmp/lcmt_phase_command.hpp"
#include "aldmp/lcmt_pose_target.hpp"
#include "aldmp/lcmt_robot_state.hpp"
#include "aldmp/lcmt_setpoint.hpp"
#include "aldmp/lcmt_status.hpp"
#include "aldmp/lcmt_target_command.hpp"
#include "aldmp/wire_names.hpp"

namespace aldmp {

struct Channels {
  std::string setpoint{wire::kSetpointChannel};
  std::string status{wire::kStatusChannel};
  std::string target{wire::kTargetChannel};
  std::string phase{wire::kPhaseChannel};
  std::string robot_state{wire::kRobotStateChannel};  // read only with the robot loop on
  // Pose mode (pose primitives loaded): lcmt_pose_setpoint out, lcmt_pose_target in (instead
  // of setpoint and target).
  std::string pose_setpoint{wire::kPoseSetpointChannel};
  std::string pose_target{wire::kPoseTargetChannel};
  // A Drake driver (driver: iiwa | panda): its status in (instead of robot_state) and its
  // command out (beside setpoint). Empty with aldmp's own driver.
  std::string driver_status;
  std::string driver_command;
};
// Every channel with `prefix` in front (aldmpd --channel-prefix: several robots on one network).
Channels with_prefix(const Channels& channels, const std::string& prefix);

// Who the setpoints are for: a robot id and one name per degree of freedom.
struct RobotIdentity {
  std::string robot_id;                  // "" if none
  std::vector<std::string> joint_names;  // empty: "dof0", "dof1", ...
};
// The joint names for `dofs` degrees of freedom (the configured ones, or dof<i>).
std::vector<std::string> joint_names(const RobotIdentity& identity, int dofs);

// The tick's sink: fills a preallocated lcmt_setpoint and encodes it into a slot of its
// SetpointSender, whose thread publishes the bytes with lcm_publish on `lcm` (the tick never
// waits on a socket; the typed publish allocates).
class LcmSetpointPublisher final : public SetpointSink {
 public:
  LcmSetpointPublisher(lcm::LCM& lcm, std::string channel, std::vector<std::string> primitives,
                       int dofs, const RobotIdentity& identity = {});
  void publish(const Setpoint& setpoint, const SetpointInfo& info) noexcept override;
  std::int64_t failures() const noexcept { return sender_->failures(); }
  // The sender thread behind the tick: publish failures, drops, flush().
  const SetpointSender& sender() const noexcept { return *sender_; }

 private:
  std::vector<std::string> primitives_;
  lcmt_setpoint message_;
  std::unique_ptr<SetpointSender> sender_;
};

// A Drake driver's position command (drake_driver.hpp: lcmt_iiwa_command, lcmt_panda_command)
// from each setpoint, after the lcmt_setpoint that `monitor` publishes (lcm-spy, plots, the
// status' view of the motion). Encoded in the tick into a SetpointSender of its own; utime is
// the wall clock at the tick (drake-franka-driver drops a command whose utime is more than its
// expiry from its wall clock; drake-iiwa-driver takes utime -1 for none, which this never sends).
// `lcm` must be an instance no other thread publishes on: two publishing threads interleave
// their frames on one tcpq connection (aldmpd opens one for the driver's commands).
class DriverCommandPublisher final : public SetpointSink {
 public:
  DriverCommandPublisher(lcm::LCM& lcm, Driver driver, std::string channel, int dofs,
                         SetpointSink& monitor);
  void publish(const Setpoint& setpoint, const SetpointInfo& info) noexcept override;
  const SetpointSender& sender() const noexcept { return *sender_; }

 private:
  Driver driver_;
  SetpointSink& monitor_;
  drake_driver::IiwaCommand iiwa_;
  drake_driver::PandaCommand panda_;
  std::unique_ptr<SetpointSender> sender_;
};

// An acknowledgement as the status carries it (lcmt_ack).
struct Ack {
  std::int64_t sender = 0;
  std::int64_t sequence = 0;
  bool accepted = false;
  std::int64_t tick = -1;  // -1: rejected on receipt, never reached the tick
  Rejection code = Rejection::kNone;
  std::string command;  // "start curve2d", "pause", "speed 0.5", ...
  std::string reason;   // empty when accepted
};

// Sequence numbers per sender, in fixed storage (the least recently heard sender makes room
// for a new one). A command is fresh when its sequence is above the last one queued from its
// sender (> 0 for a sender not in the table). Only queued commands move a sender's sequence,
// and a command the tick refuses moves it back: a rejected command changes nothing.
class SenderTable {
 public:
  static constexpr std::size_t kCapacity = 256;
  // The last sequence queued from `sender` (0 if unknown).
  std::int64_t last(std::int64_t sender) const noexcept;
  // A sender with a command queued before (PAUSE and STOP do not count: they are not sequenced).
  bool known(std::int64_t sender) const noexcept;
  void queued(std::int64_t sender, std::int64_t sequence) noexcept;
  void outcome(std::int64_t sender, std::int64_t sequence, bool accepted) noexcept;
  std::size_t size() const noexcept { return used_; }

 private:
  struct Entry {
    std::int64_t sender = 0;
    std::int64_t queued = 0;    // highest sequence handed to the tick
    std::int64_t accepted = 0;  // highest sequence the tick accepted
    std::uint64_t heard = 0;    // for eviction
  };
  Entry* find(std::int64_t sender) noexcept;
  const Entry* find(std::int64_t sender) const noexcept;
  std::array<Entry, kCapacity> entries_{};
  std::size_t used_ = 0;
  std::uint64_t clock_ = 0;
};

// Command authentication as configured (auth.key_file / aldmpd --auth-key; docs/daemon.md,
// "Authenticated commands"). No keys: off, today's behaviour (every command accepted unsigned).
struct AuthOptions {
  std::vector<AuthKey> keys;
  bool require_for_halts = false;  // STOP and PAUSE need a MAC too (default: stopping never does)
  std::int64_t session = 0;        // 0: a random one (tests and fuzzing fix it)
};
// Commands refused by the authentication, by reason (lcmt_status.auth_*).
struct AuthCounters {
  std::int64_t no_mac = 0;
  std::int64_t bad_mac = 0;
  std::int64_t unknown_key = 0;
  std::int64_t stale_session = 0;
  std::int64_t sequence = 0;
};

// The largest bounded string a command carries (a primitive's name), with its NUL.
inline constexpr std::size_t kMaxNameBytes = 256;
// The most task parameters a generalization query carries.
inline constexpr int kMaxQueryDimension = 32;

// The LCM thread's side of the command queue. Decodes the bytes itself (every count checked
// against the bound and the bytes left before anything is read; no allocation, no exception),
// validates against what is fixed (names, degrees of freedom, finiteness, position limits,
// the speed-scale bound, the sender's sequence) and hands valid commands over wait-free; the
// state-dependent checks happen in the tick. PAUSE and STOP skip the sequence check and never
// move a sender's sequence: stopping always works. Only commands handed to the executive, and
// HEARTBEATs from a sender known by an earlier one, feed the commander watchdog. Messages that do
// not decode are counted per channel; those whose sender and sequence could be read are also
// acknowledged as rejected.
class CommandIntake {
 public:
  explicit CommandIntake(ExecutiveBase& executive);
  ~CommandIntake();
  // Authentication on (keys given) or off; before the first message. With it on, every command
  // that can move the robot (START, SET_GOAL, RESUME, SPEED, SEEK, pose targets) and every
  // HEARTBEAT must carry a MAC that verifies under a loaded key, this session, and a sequence
  // above the last authenticated one of its sender; STOP and PAUSE too with require_for_halts.
  // Checked first, from the message's last bytes, in constant time; refusals are acknowledged
  // (HEARTBEATs only counted) and change nothing.
  void set_authentication(const AuthOptions& options);
  std::int64_t session() const noexcept { return session_; }
  bool authentication() const noexcept { return verifier_.enabled(); }
  bool halts_authenticated() const noexcept { return verifier_.enabled() && auth_halts_; }
  std::size_t auth_keys() const noexcept { return verifier_.key_count(); }
  const AuthCounters& auth_counters() const noexcept { return auth_counters_; }
  CommandIntake(const CommandIntake&) = delete;
  CommandIntake& operator=(const CommandIntake&) = delete;

  // A library to generalize from (START with a query; `name` is what `primitive` must say).
  // The generalizer must outlive the intake. Queries are generalized on a worker thread, one
  // at a time (another one meanwhile is refused); collect_generalization() installs the
  // result and queues its START, unless a STOP or PAUSE was submitted in the meantime.
  void set_library(const Generalizer* generalizer, std::string name);
  void collect_generalization();
  // Submits the daemon's own STOP (a shutdown) and refuses every later command but STOP and PAUSE.
  void shut_down();
  bool generalizing() const noexcept { return generalizing_; }
  // The name ("" if none) and summary of primitive `index`: loaded, or installed by the worker
  // (as last collected: this thread never reads an installed slot while the worker may write it).
  const std::string& primitive_name(int index) const;
  ExecutiveBase::Summary summary(int index) const;

  // Raw message bytes from the command channels. Never throw.
  void on_target(const void* data, std::size_t size) noexcept;
  void on_phase(const void* data, std::size_t size) noexcept;
  // Raw bytes of an lcmt_pose_target (pose mode, pose_intake.cpp): bounded decoding, finite
  // values, quaternions unit within kQuaternionNormTolerance (then normalized), counted with
  // the target channel's decode errors.
  void on_pose_target(const void* data, std::size_t size) noexcept;
  // Raw bytes of an lcmt_robot_state: decoded with bounds (drake_driver::decode, the one
  // decoder of the type: finite, |value| <= kMaxRobotValue), validated (degrees of freedom, the
  // robot id if one is configured) and handed to the tick with the time it arrived; refused
  // ones are counted and the last reason kept.
  void on_robot_state(const void* data, std::size_t size) noexcept;
  void set_robot_id(std::string robot_id) { robot_id_ = std::move(robot_id); }
  // Raw bytes of a Drake driver's status (drake_driver.hpp: bounded decoding, finite values),
  // its num_joints the primitives' degrees of freedom; then as on_robot_state, and the tick
  // thread's DriverClock (if set) is told that a status arrived.
  void on_iiwa_status(const void* data, std::size_t size) noexcept;
  void on_panda_status(const void* data, std::size_t size) noexcept;
  void set_driver_clock(DriverClock* clock) noexcept { driver_clock_ = clock; }
  std::int64_t robot_states_received() const noexcept { return robot_states_received_; }
  std::int64_t robot_states_rejected() const noexcept { return robot_states_rejected_; }
  const std::string& robot_state_error() const noexcept { return robot_state_error_; }
  static constexpr double kMaxRobotValue = 1e6;
  // The tick's verdict on a queued command (moves the sender's sequence back when refused).
  void on_outcome(const CommandOutcome& outcome) noexcept;

  // Rejections made here since the last call, oldest first (moved out).
  std::vector<Ack> take_rejections();
  std::int64_t decode_errors_target() const noexcept { return decode_errors_target_; }
  std::int64_t decode_errors_phase() const noexcept { return decode_errors_phase_; }
  std::int64_t decode_errors() const noexcept {
    return decode_errors_target_ + decode_errors_phase_;
  }
  // Rejections that could not be recorded (the list was full: more than kMaxPending between
  // two take_rejections()).
  std::int64_t rejections_dropped() const noexcept { return rejections_dropped_; }
  const SenderTable& senders() const noexcept { return senders_; }

  static constexpr std::size_t kMaxPending = 1024;

 private:
  struct Target;
  struct Phase;
  // A command of `kind` from the header's sender and sequence (the rest filled in by the caller).
  static Command command_of(std::int64_t sender, std::int64_t sequence, CommandKind kind) noexcept {
    Command command;
    command.sender = sender;
    command.sequence = sequence;
    command.kind = kind;
    return command;
  }
  void handle_target(const void* data, std::size_t size);
  void handle_phase(const void* data, std::size_t size);
  void handle_pose_target(const void* data, std::size_t size);
  // A pose (position, quaternion) into out[0..6], or rejects (non-finite, not a unit quaternion).
  bool take_pose(const Command& command, const char* verb, std::string_view name, const char* field,
                 const std::array<double, 3>& position, const std::array<double, 4>& orientation,
                 std::array<double, kMaxCommandDofs>& out);
  void refuse_robot_state(const char* why);
  template <class Status>
  void take_driver_status(const void* data, std::size_t size) noexcept;
  // The authentication of a decoded command (`halt`: STOP or PAUSE), from the trailer checked
  // before decoding: true to go on; false: refused (acknowledged, counted) or, for a HEARTBEAT
  // (`acknowledge` false), only counted.
  bool authorized(const Command& command, const char* verb, std::string_view name, AuthCheck check,
                  const AuthTrailer& trailer, bool halt, bool acknowledge = true);
  AuthCheck verify(const void* data, std::size_t size, AuthTrailer& trailer) const noexcept;
  // `verb` and `name` say what the command was ("start" "curve2d") in a rejection.
  bool sequence_ok(const Command& command, const char* verb, std::string_view name);
  void reject(const Command& command, const char* verb, std::string_view name, Rejection rejection,
              const std::string& detail);
  // Hands `command` to the executive (false: rejected, the queue is full).
  bool submit(const Command& command, const char* verb, std::string_view name);
  // Copies `count` values into `out`, or rejects (wrong count, non-finite, outside limits).
  bool take_vector(const Command& command, const char* verb, std::string_view name,
                   const char* field, const double* values, int count,
                   std::array<double, kMaxCommandDofs>& out);

  // START with a query: checked here, handed to the worker (or rejected).
  void generalize_later(const Command& command, std::string_view name, const double* query,
                        int count, const char* verb);
  struct Worker;
  struct Installed {
    std::string name;
    ExecutiveBase::Summary summary;
  };

  ExecutiveBase& executive_;
  const Generalizer* generalizer_ = nullptr;
  std::string library_name_;
  std::unique_ptr<Worker> worker_;
  std::array<Installed, PrimitiveSlots::kSlots> installed_;  // the executive's slots
  bool generalizing_ = false;          // a job with the worker, not yet collected
  bool shutting_down_ = false;         // shut_down(): only halts from now on
  std::uint64_t halts_submitted_ = 0;  // STOPs and PAUSEs handed to the executive
  std::int64_t target_hash_ = 0;
  std::int64_t phase_hash_ = 0;
  std::int64_t pose_target_hash_ = 0;
  SenderTable senders_;
  CommandVerifier verifier_;
  ReplayWindow window_;
  bool auth_halts_ = false;
  std::int64_t session_ = 0;
  AuthCounters auth_counters_;
  std::int64_t decode_errors_target_ = 0;
  std::int64_t decode_errors_phase_ = 0;
  std::int64_t rejections_dropped_ = 0;
  std::vector<Ack> rejections_;
  std::string robot_id_;
  std::int64_t robot_states_received_ = 0;
  std::int64_t robot_states_rejected_ = 0;
  std::string robot_state_error_;
  DriverClock* driver_clock_ = nullptr;
};

// Subscribes the intake to the command channels, turns the tick's outcomes into
// acknowledgements and publishes lcmt_status at a fixed rate, and soon after acknowledgements:
// every status carries the acknowledgements made since the previous one (at most
// kMaxAcksPerStatus; rejections beyond that are counted as dropped, acceptances always go),
// and statuses for acknowledgements come at most every kAckInterval, so that a flood of
// rejectable messages is answered by a bounded status rate. Runs on the LCM thread (allocates;
// never on the tick). It publishes on its own LCM instance: the tick publishes on another.
class ExecutiveNode {
 public:
  // `publish_lcm`: where the statuses go; null = `lcm` (e.g. a single memq:// instance).
  ExecutiveNode(lcm::LCM& lcm, ExecutiveBase& executive, Channels channels, double status_rate,
                RealtimeReport realtime, lcm::LCM* publish_lcm = nullptr);
  ~ExecutiveNode();
  ExecutiveNode(const ExecutiveNode&) = delete;
  ExecutiveNode& operator=(const ExecutiveNode&) = delete;

  // Handles LCM traffic for up to timeout_ms, then collects outcomes and publishes the status
  // if one is due. Returns lcm handleTimeout's result (< 0 on an LCM error).
  int spin_once(int timeout_ms);
  // `shutting_down`: the final status (its reason says so, with the final state).
  void publish_status(bool shutting_down);
  // After a signal, while the daemon brakes to rest: the statuses' reason says so.
  // The first SIGINT/SIGTERM: a STOP through the intake, and from now on every command but STOP
  // and PAUSE is refused (Rejection::kShuttingDown).
  void set_braking_for_shutdown() {
    braking_for_shutdown_ = true;
    intake_.shut_down();
  }
  lcmt_status make_status(bool shutting_down) const;
  // The most recent acknowledgements (newest first, at most kAcksKept), for tests and logs.
  const std::deque<Ack>& acks() const noexcept { return recent_; }
  const CommandIntake& intake() const noexcept { return intake_; }
  std::int64_t statuses_published() const noexcept { return statuses_; }
  // See CommandIntake::set_authentication: before the first spin_once.
  void set_authentication(const AuthOptions& options) { intake_.set_authentication(options); }
  // See CommandIntake::set_library.
  void set_library(const Generalizer* generalizer, std::string name) {
    intake_.set_library(generalizer, std::move(name));
  }
  // The robot id and joint names the status carries.
  void set_identity(const RobotIdentity& identity);
  // The tick's setpoint sender, whose publish failures and drops the status shows.
  void set_setpoint_sender(const SetpointSender* sender) noexcept { setpoint_sender_ = sender; }
  // A Drake driver (driver: iiwa | panda): its statuses on channels.driver_status are the
  // measured state (instead of lcmt_robot_state on robot_state), each posted to `clock` (the
  // driver's clock; null: aldmpd's own).
  void use_driver(Driver driver, DriverClock* clock);

  static constexpr std::size_t kAcksKept = 8;
  static constexpr std::size_t kMaxAcksPerStatus = 256;
  static constexpr std::chrono::milliseconds kAckInterval{5};

 private:
  void collect();
  void remember(Ack ack);

  lcm::LCM& lcm_;
  lcm::LCM& publish_lcm_;
  ExecutiveBase& executive_;
  Channels channels_;
  RealtimeReport realtime_;
  CommandIntake intake_;
  std::chrono::steady_clock::duration status_period_;
  std::chrono::steady_clock::time_point next_status_;
  std::chrono::steady_clock::time_point last_status_;
  std::vector<Ack> pending_;  // since the last status
  std::deque<Ack> recent_;
  std::int64_t acks_dropped_ = 0;
  std::int64_t accepted_ = 0;
  std::int64_t rejected_ = 0;
  std::int64_t statuses_ = 0;
  const SetpointSender* setpoint_sender_ = nullptr;
  bool braking_for_shutdown_ = false;
  RobotIdentity identity_;
  std::vector<lcm::Subscription*> subscriptions_;
};

// "start curve2d", "speed 0.5", ... for an outcome of the tick.
std::string describe(const CommandOutcome& outcome, const CommandIntake& intake);

}  // namespace aldmp

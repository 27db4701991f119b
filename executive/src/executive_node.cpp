#include "aldmp/executive/executive_node.hpp"
#include "aldmp/executive/supervisor.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <limits>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "aldmp/envelope.hpp"
#include "aldmp/error.hpp"
#include "aldmp/executive/driver_clock.hpp"
#include "lcm_wire.hpp"
#include "setpoint_message.hpp"

namespace aldmp {

namespace {
// A start of an installed (generalized) primitive that will not be made frees its slot.
void abandon_slot(ExecutiveBase& executive, int index) noexcept {
  if (PrimitiveSlots* slots = executive.slots()) slots->abandon(index);
}
}  // namespace

namespace {

std::string number(double value) {
  std::ostringstream out;
  out.precision(10);
  out << value;
  return out.str();
}

}  // namespace

Channels with_prefix(const Channels& channels, const std::string& prefix) {
  Channels out = channels;
  for (std::string* name :
       {&out.setpoint, &out.status, &out.target, &out.phase, &out.robot_state, &out.pose_setpoint,
        &out.pose_target, &out.driver_status, &out.driver_command}) {
    if (!name->empty()) *name = prefix + *name;
  }
  return out;
}

std::vector<std::string> joint_names(const RobotIdentity& identity, int dofs) {
  if (!identity.joint_names.empty()) {
    if (static_cast<int>(identity.joint_names.size()) != dofs) {
      throw Error("joint_names: " + std::to_string(identity.joint_names.size()) + " names for " +
                  std::to_string(dofs) + " degrees of freedom");
    }
    return identity.joint_names;
  }
  std::vector<std::string> names;
  for (int j = 0; j < dofs; ++j) names.push_back("dof" + std::to_string(j));
  return names;
}

// ---------------------------------------------------------------------------------------------
LcmSetpointPublisher::LcmSetpointPublisher(lcm::LCM& lcm, std::string channel,
                                           std::vector<std::string> primitives, int dofs,
                                           const RobotIdentity& identity)
    : primitives_(std::move(primitives)) {
  if (lcm.getUnderlyingLCM() == nullptr)
    throw Error("setpoint publisher: the LCM instance is not initialized");
  // The executive's slots for installed (generalized) primitives come after the loaded ones;
  // their names change while the tick runs, so setpoints carry a fixed label (the status names
  // the generalized primitive).
  for (int slot = 1; slot <= PrimitiveSlots::kSlots; ++slot)
    primitives_.push_back("generalized-" + std::to_string(slot));
  message_.num_dofs = dofs;
  // Fixed for the run: encoding them in the tick copies bytes, it allocates nothing.
  message_.robot_id = identity.robot_id;
  message_.joint_names = joint_names(identity, dofs);
  message_.position.assign(static_cast<std::size_t>(dofs), 0.0);
  message_.velocity.assign(static_cast<std::size_t>(dofs), 0.0);
  message_.acceleration.assign(static_cast<std::size_t>(dofs), 0.0);
  sender_ = std::make_unique<SetpointSender>(lcm.getUnderlyingLCM(), std::move(channel),
                                             detail::preallocate_setpoint(message_, primitives_));
}

void LcmSetpointPublisher::publish(const Setpoint& setpoint, const SetpointInfo& info) noexcept {
  lcmt_setpoint& m = message_;
  detail::fill_setpoint_header(m, setpoint, info, primitives_);
  for (int j = 0; j < m.num_dofs; ++j) {
    m.position[static_cast<std::size_t>(j)] = setpoint.position[j];
    m.velocity[static_cast<std::size_t>(j)] = setpoint.velocity[j];
    m.acceleration[static_cast<std::size_t>(j)] = setpoint.acceleration[j];
  }
  sender_->send(m);
}

// ---------------------------------------------------------------------------------------------
DriverCommandPublisher::DriverCommandPublisher(lcm::LCM& lcm, Driver driver, std::string channel,
                                               int dofs, SetpointSink& monitor)
    : driver_(driver), monitor_(monitor) {
  if (lcm.getUnderlyingLCM() == nullptr)
    throw Error("driver command publisher: the LCM instance is not initialized");
  if (driver == Driver::kAldmp) throw Error("driver command publisher: no Drake driver");
  if (dofs < 1 || dofs > kMaxCommandDofs) {
    throw Error("driver command publisher: " + std::to_string(dofs) + " joints, at most " +
                std::to_string(kMaxCommandDofs));
  }
  iiwa_.num_joints = dofs;
  panda_.num_joints = dofs;
  const int bytes = driver == Driver::kIiwa ? iiwa_.getEncodedSize() : panda_.getEncodedSize();
  sender_ = std::make_unique<SetpointSender>(lcm.getUnderlyingLCM(), std::move(channel),
                                             static_cast<std::size_t>(bytes));
}

void DriverCommandPublisher::publish(const Setpoint& setpoint, const SetpointInfo& info) noexcept {
  monitor_.publish(setpoint, info);
  const std::int64_t now = epoch_microseconds();
  if (driver_ == Driver::kIiwa) {
    iiwa_.utime = now;
    for (int j = 0; j < iiwa_.num_joints; ++j)
      iiwa_.joint_position[static_cast<std::size_t>(j)] = setpoint.position[j];
    sender_->send(iiwa_);
  } else {
    panda_.utime = now;
    for (int j = 0; j < panda_.num_joints; ++j)
      panda_.joint_position[static_cast<std::size_t>(j)] = setpoint.position[j];
    sender_->send(panda_);
  }
}

// ---------------------------------------------------------------------------------------------
const SenderTable::Entry* SenderTable::find(std::int64_t sender) const noexcept {
  for (std::size_t i = 0; i < used_; ++i) {
    if (entries_[i].sender == sender) return &entries_[i];
  }
  return nullptr;
}
SenderTable::Entry* SenderTable::find(std::int64_t sender) noexcept {
  return const_cast<Entry*>(static_cast<const SenderTable*>(this)->find(sender));
}

bool SenderTable::known(std::int64_t sender) const noexcept { return find(sender) != nullptr; }

std::int64_t SenderTable::last(std::int64_t sender) const noexcept {
  const Entry* e = find(sender);
  return e != nullptr ? e->queued : 0;
}

void SenderTable::queued(std::int64_t sender, std::int64_t sequence) noexcept {
  Entry* e = find(sender);
  if (e == nullptr) {
    if (used_ < kCapacity) {
      e = &entries_[used_++];
    } else {  // the least recently heard sender makes room
      e = &entries_[0];
      for (Entry& candidate : entries_) {
        if (candidate.heard < e->heard) e = &candidate;
      }
    }
    *e = Entry{sender, 0, 0, 0};
  }
  e->queued = std::max(e->queued, sequence);
  e->heard = ++clock_;
}

void SenderTable::outcome(std::int64_t sender, std::int64_t sequence, bool accepted) noexcept {
  Entry* e = find(sender);
  if (e == nullptr) return;
  if (accepted) {
    e->accepted = std::max(e->accepted, sequence);
  } else if (e->queued == sequence) {
    e->queued = e->accepted;  // as if it had never come
  }
}

// The decoded command messages, in fixed storage.
struct CommandIntake::Target {
  std::int64_t utime = 0, sender = 0, sequence = 0, session = 0;
  std::int32_t key_id = 0;
  std::int8_t action = 0;
  std::array<char, kMaxNameBytes> primitive{};
  std::size_t primitive_length = 0;
  std::int32_t num_start = 0, num_goal = 0, num_query = 0;
  std::array<double, kMaxCommandDofs> start_position{}, goal{}, query{};
  std::string_view name() const noexcept { return {primitive.data(), primitive_length}; }
};
struct CommandIntake::Phase {
  std::int64_t utime = 0, sender = 0, sequence = 0, session = 0;
  std::int32_t key_id = 0;
  std::int8_t action = 0;
  double value = 0.0;
};

CommandIntake::CommandIntake(ExecutiveBase& executive)
    : executive_(executive),
      target_hash_(lcmt_target_command::getHash()),
      phase_hash_(lcmt_phase_command::getHash()),
      pose_target_hash_(lcmt_pose_target::getHash()),
      session_(random_session_id()) {
  rejections_.reserve(64);
}

void CommandIntake::set_authentication(const AuthOptions& options) {
  verifier_ = CommandVerifier(options.keys);
  auth_halts_ = options.require_for_halts;
  if (options.session != 0) session_ = options.session;
}

AuthCheck CommandIntake::verify(const void* data, std::size_t size,
                                AuthTrailer& trailer) const noexcept {
  if (!verifier_.enabled()) {
    trailer = {};
    return AuthCheck::kUnsigned;
  }
  return verifier_.check(data, size, trailer);
}

bool CommandIntake::authorized(const Command& command, const char* verb, std::string_view name,
                               AuthCheck check, const AuthTrailer& trailer, bool halt,
                               bool acknowledge) {
  if (!verifier_.enabled() || (halt && !auth_halts_)) return true;  // stopping needs no key
  const auto refuse = [&](std::int64_t& counter, Rejection rejection, const std::string& why) {
    ++counter;
    if (acknowledge) reject(command, verb, name, rejection, why);
    return false;
  };
  const auto key = [&] { return "key id " + std::to_string(trailer.key_id); };
  switch (check) {
    case AuthCheck::kVerified: break;
    case AuthCheck::kUnknownKey:
      return refuse(auth_counters_.unknown_key, Rejection::kUnknownKey, key() + " is not loaded");
    case AuthCheck::kBadMac:
      return refuse(auth_counters_.bad_mac, Rejection::kBadMac,
                    "the MAC does not verify under " + key() + " (another key, or altered bytes)");
    case AuthCheck::kUnsigned:
    case AuthCheck::kTooShort:
      return refuse(auth_counters_.no_mac, Rejection::kNotSigned,
                    "unsigned (key_id 0); sign it with the daemon's key (aldmp send --auth-key)");
  }
  if (trailer.session != session_) {
    return refuse(auth_counters_.stale_session, Rejection::kStaleSession,
                  "signed for session " + std::to_string(trailer.session) + ", this is session " +
                      std::to_string(session_) +
                      " (aldmpd restarted since the sender read its status: read it again)");
  }
  switch (window_.admit(command.sender, command.sequence)) {
    case ReplayWindow::Verdict::kFresh: return true;
    case ReplayWindow::Verdict::kReplayed:
      return refuse(auth_counters_.sequence, Rejection::kReplayed,
                    "sequence " + std::to_string(command.sequence) +
                        " is not above the last authenticated one from sender " +
                        std::to_string(command.sender) + " (" +
                        std::to_string(window_.last(command.sender)) + ")");
    case ReplayWindow::Verdict::kFull: break;
  }
  return refuse(auth_counters_.sequence, Rejection::kReplayed,
                "this session holds the sequences of " + std::to_string(ReplayWindow::kCapacity) +
                    " senders, no more: reuse a sender id or restart aldmpd");
}

std::vector<Ack> CommandIntake::take_rejections() {
  std::vector<Ack> out;
  out.swap(rejections_);
  rejections_.reserve(64);
  return out;
}

// The strings of a rejection are made here only: a valid command builds none.
void CommandIntake::reject(const Command& command, const char* verb, std::string_view name,
                           Rejection rejection, const std::string& detail) {
  if (rejections_.size() >= kMaxPending) {
    ++rejections_dropped_;
    return;
  }
  Ack ack;
  ack.sender = command.sender;
  ack.sequence = command.sequence;
  ack.accepted = false;
  ack.code = rejection;
  ack.command = verb;
  if (!name.empty()) ack.command.append(" ").append(name.substr(0, 64));
  ack.reason = to_string(rejection);
  if (!detail.empty()) ack.reason += ": " + detail;
  rejections_.push_back(std::move(ack));
}

bool CommandIntake::sequence_ok(const Command& command, const char* verb, std::string_view name) {
  if (command.kind == CommandKind::kStop || command.kind == CommandKind::kPause) return true;
  const std::int64_t last = senders_.last(command.sender);
  if (command.sequence <= last) {
    reject(command, verb, name, Rejection::kOutOfSequence,
           "sequence " + std::to_string(command.sequence) +
               " is not above the last one from sender " + std::to_string(command.sender) + " (" +
               std::to_string(last) + ")");
    return false;
  }
  return true;
}

void CommandIntake::shut_down() {
  Command stop;
  stop.kind = CommandKind::kStop;
  submit(stop, "stop", {});  // sender 0, sequence 0: the daemon's own
  shutting_down_ = true;
}

bool CommandIntake::submit(const Command& command, const char* verb, std::string_view name) {
  const bool halt = command.kind == CommandKind::kStop || command.kind == CommandKind::kPause;
  if (shutting_down_ && !halt) {
    if (command.kind == CommandKind::kStart && command.primitive >= executive_.primitive_count()) {
      abandon_slot(executive_, command.primitive);
    }
    reject(command, verb, name, Rejection::kShuttingDown, "braking to rest before exiting");
    return false;
  }
  if (halt) ++halts_submitted_;  // a generalization taken before it is superseded
  if (!executive_.submit(command)) {
    if (command.kind == CommandKind::kStart && command.primitive >= executive_.primitive_count()) {
      abandon_slot(executive_, command.primitive);  // an installed primitive nobody will start
    }
    reject(command, verb, name, Rejection::kQueueFull,
           std::to_string(CommandInbox::capacity()) + " commands waiting");
    return false;
  }
  // Only accepted commands feed the commander watchdog (robot.commander_timeout).
  executive_.note_command(MonotonicClock().now());
  // A halt's sequence is not checked, so it never moves the sender's (a STOP with sequence
  // INT64_MAX would lock its sender out).
  if (!halt) senders_.queued(command.sender, command.sequence);
  return true;
}

void CommandIntake::on_outcome(const CommandOutcome& outcome) noexcept {
  if (outcome.kind == CommandKind::kStop || outcome.kind == CommandKind::kPause) return;
  senders_.outcome(outcome.sender, outcome.sequence, outcome.rejection == Rejection::kNone);
}

bool CommandIntake::take_vector(const Command& command, const char* verb, std::string_view name,
                                const char* field, const double* values, int count,
                                std::array<double, kMaxCommandDofs>& out) {
  const int dofs = executive_.dofs();
  if (count != dofs) {
    reject(command, verb, name, Rejection::kWrongDofCount,
           std::string(field) + " has " + std::to_string(count) + " values, the primitives have " +
               std::to_string(dofs) + " degrees of freedom");
    return false;
  }
  for (int j = 0; j < dofs; ++j) {
    const double value = values[j];
    if (!std::isfinite(value)) {
      reject(command, verb, name, Rejection::kNonFinite,
             std::string(field) + "[" + std::to_string(j) + "] = " + number(value));
      return false;
    }
    out[static_cast<std::size_t>(j)] = value;
  }
  const Limits& limits = executive_.limits();
  const int outside = position_violation(limits, out.data());
  if (outside >= 0) {
    reject(command, verb, name, Rejection::kOutsideLimits,
           std::string(field) + "[" + std::to_string(outside) +
               "] = " + number(out[static_cast<std::size_t>(outside)]) + " is outside [" +
               number(limits.position_min[outside]) + ", " + number(limits.position_max[outside]) +
               "] (" + limits.position_source + ")");
    return false;
  }
  return true;
}

void CommandIntake::set_library(const Generalizer* generalizer, std::string name) {
  worker_.reset();  // after the job in flight, if any
  generalizing_ = false;
  generalizer_ = generalizer;
  library_name_ = std::move(name);
  if (generalizer_ != nullptr) worker_ = std::make_unique<Worker>(*generalizer_, executive_);
}

const std::string& CommandIntake::primitive_name(int index) const {
  static const std::string none;
  const int loaded = executive_.primitive_count();
  if (index >= 0 && index < loaded) return executive_.primitive_name(index);
  if (index >= loaded && index < loaded + PrimitiveSlots::kSlots)
    return installed_[static_cast<std::size_t>(index - loaded)].name;
  return none;
}

ExecutiveBase::Summary CommandIntake::summary(int index) const {
  const int loaded = executive_.primitive_count();
  if (index >= 0 && index < loaded) return executive_.summary(index);
  if (index >= loaded && index < loaded + PrimitiveSlots::kSlots)
    return installed_[static_cast<std::size_t>(index - loaded)].summary;
  return {};
}

// The generalization worker: one query at a time, off the LCM thread (issue 21, defect 12:
// generalizing there took 7.7-9.7 ms, longer than the robot state timeout; building the new
// Stepper in install() is most of it, 5.1 ms for a 2-DOF reach here). The LCM thread hands it
// a job and collects the result under the mutex; nothing else is shared. The worker installs
// (the executive's slots are made for a thread other than the tick) and reads the name
// and summary of what it installed; the LCM thread queues the START (the inbox keeps its one
// producer) and never reads an installed slot itself.
struct CommandIntake::Worker {
  struct Job {
    Command command;
    Eigen::VectorXd query;
    std::string label;
    std::uint64_t halts = 0;  // halts submitted before it was taken
  };
  struct Result {
    Command command;  // its primitive: the slot installed, -1 if none
    std::uint64_t halts = 0;
    Installed installed;
    Rejection rejection = Rejection::kNone;
    std::string error;
  };

  Worker(const Generalizer& library, ExecutiveBase& target)
      : generalizer(library), executive(target), thread([this] { run(); }) {}
  ~Worker() {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      stop = true;
    }
    wake.notify_one();
    thread.join();
  }
  void run() {
    std::unique_lock<std::mutex> lock(mutex);
    for (;;) {
      wake.wait(lock, [&] { return stop || job.has_value(); });
      if (stop) return;
      Job taken = std::move(*job);
      job.reset();
      lock.unlock();
      Result made{taken.command, taken.halts, {}, Rejection::kNone, {}};
      try {
        Primitive primitive = generalizer.generalize(taken.query, taken.label);
        check_plausible(primitive, "generalization");  // as the loaded ones were at load
        // The regression, the new Stepper (allocations), then a wait-free slot for the tick.
        PrimitiveSlots* slots = executive.slots();
        if (slots == nullptr)
          throw Error("generalization: pose mode has no generalized primitives");
        const int index = slots->install(std::move(primitive));
        made.command.primitive = index;
        if (index >= 0) {
          made.installed = {executive.primitive_name(index), executive.summary(index)};
        } else {
          made.rejection = Rejection::kQueueFull;
          made.error =
              "every generalization slot is busy (one running, one waiting for the motion to "
              "pause, one queued)";
        }
      } catch (const std::exception& e) {
        made.rejection = Rejection::kOutOfRange;
        made.error = e.what();
      }
      lock.lock();
      result = std::move(made);
    }
  }

  const Generalizer& generalizer;
  ExecutiveBase& executive;
  std::mutex mutex;
  std::condition_variable wake;
  bool stop = false;
  std::optional<Job> job;
  std::optional<Result> result;
  std::thread thread;  // last: started once the rest is made
};

CommandIntake::~CommandIntake() = default;

void CommandIntake::generalize_later(const Command& command, std::string_view name,
                                     const double* query, int count, const char* verb) {
  if (generalizer_ == nullptr || name != library_name_) {
    reject(command, verb, name, Rejection::kUnknownPrimitive,
           generalizer_ == nullptr
               ? "a query, but no library is loaded (--library)"
               : "a query for '" + std::string(name) + "', the library is '" + library_name_ + "'");
    return;
  }
  const Eigen::Map<const Eigen::VectorXd> q(query, count);
  if (!q.allFinite()) {
    reject(command, verb, name, Rejection::kNonFinite, "the query is not finite");
    return;
  }
  if (generalizing_) {
    reject(command, verb, name, Rejection::kQueueFull,
           "a generalization is running (one at a time): START again once it is acknowledged");
    return;
  }
  std::string label = library_name_ + "(";
  for (Eigen::Index k = 0; k < q.size(); ++k) label += (k ? "," : "") + number(q[k]);
  label += ")";
  {
    const std::lock_guard<std::mutex> lock(worker_->mutex);
    worker_->job = Worker::Job{command, q, std::move(label), halts_submitted_};
  }
  worker_->wake.notify_one();
  generalizing_ = true;
  // Its sequence is taken now: a later command from its sender must be above it.
  senders_.queued(command.sender, command.sequence);
}

void CommandIntake::collect_generalization() {
  if (!generalizing_) return;
  std::optional<Worker::Result> done;
  {
    const std::lock_guard<std::mutex> lock(worker_->mutex);
    done.swap(worker_->result);
  }
  if (!done) return;
  generalizing_ = false;
  const Command& command = done->command;
  const char* verb = to_string(command.kind);
  const auto refuse = [&](Rejection rejection, const std::string& why) {
    reject(command, verb, library_name_, rejection, why);
    senders_.outcome(command.sender, command.sequence, false);  // as if it had never come
  };
  if (done->rejection != Rejection::kNone) return refuse(done->rejection, done->error);
  // A STOP or PAUSE after it supersedes it, as the inbox supersedes a START queued before one.
  if (halts_submitted_ != done->halts) {
    abandon_slot(executive_, command.primitive);
    return refuse(Rejection::kSuperseded, "a stop or pause arrived while it was generalized");
  }
  installed_[static_cast<std::size_t>(command.primitive - executive_.primitive_count())] =
      done->installed;
  if (!submit(command, verb, library_name_))
    senders_.outcome(command.sender, command.sequence, false);
}

// Handlers run on the LCM thread: nothing may escape them (LCM would terminate the process).
void CommandIntake::on_target(const void* data, std::size_t size) noexcept {
  try {
    handle_target(data, size);
  } catch (...) {  // only std::bad_alloc can come here (rejection strings)
    ++decode_errors_target_;
  }
}

void CommandIntake::on_phase(const void* data, std::size_t size) noexcept {
  try {
    handle_phase(data, size);
  } catch (...) {
    ++decode_errors_phase_;
  }
}

void CommandIntake::handle_target(const void* data, std::size_t size) {
  AuthTrailer trailer;
  const AuthCheck check = verify(data, size, trailer);  // before anything else is read
  Target m;
  detail::WireReader in(data, size);
  const bool header = in.command_header(target_hash_, m.utime, m.sender, m.sequence);
  const bool complete = header && in.i8(m.action) && in.string(m.primitive, m.primitive_length) &&
                        in.doubles(m.num_start, m.start_position, kMaxCommandDofs) &&
                        in.doubles(m.num_goal, m.goal, kMaxCommandDofs) &&
                        in.doubles(m.num_query, m.query, kMaxQueryDimension) &&
                        in.auth_trailer(m.session, m.key_id) && in.finish();
  Command command = command_of(m.sender, m.sequence, CommandKind::kStart);
  if (!complete) {
    ++decode_errors_target_;
    if (header) reject(command, "target", {}, Rejection::kMalformed, detail::to_string(in.error()));
    return;
  }
  const std::string_view name = m.name();
  // A literal: NUL-terminated.
  const char* action = wire::name_of(wire::kTargetActions, m.action).data();
  if (!authorized(command, action, name, check, trailer, false)) return;
  if (m.action == lcmt_target_command::START) {
    const char* verb = to_string(command.kind);
    if (!sequence_ok(command, verb, name)) return;
    if (m.num_start != 0) {
      if (!take_vector(command, verb, name, "start_position", m.start_position.data(), m.num_start,
                       command.start_position)) {
        return;
      }
      command.has_start = true;
    }
    if (m.num_goal != 0) {
      if (!take_vector(command, verb, name, "goal", m.goal.data(), m.num_goal, command.goal))
        return;
      command.has_goal = true;
    }
    if (m.num_query > 0) {  // queued once the worker has generalized it
      generalize_later(command, name, m.query.data(), m.num_query, verb);
      return;
    }
    command.primitive = executive_.find_primitive(name);
    if (command.primitive < 0) {
      std::string loaded;
      for (int i = 0; i < executive_.primitive_count() && i < 20; ++i) {
        loaded += (i ? ", " : "") + executive_.primitive_name(i);
      }
      if (executive_.primitive_count() > 20) loaded += ", ...";
      reject(command, verb, name, Rejection::kUnknownPrimitive,
             "'" + std::string(name.substr(0, 64)) + "' (loaded: " + loaded + ")");
      return;
    }
    submit(command, verb, name);
  } else if (m.action == lcmt_target_command::SET_GOAL) {
    command.kind = CommandKind::kSetGoal;
    const char* verb = to_string(command.kind);
    if (!sequence_ok(command, verb, {})) return;
    if (!name.empty()) {
      command.primitive = executive_.find_primitive(name);
      if (command.primitive < 0) {
        reject(command, verb, {}, Rejection::kUnknownPrimitive,
               "'" + std::string(name.substr(0, 64)) + "'");
        return;
      }
    }
    if (!take_vector(command, verb, {}, "goal", m.goal.data(), m.num_goal, command.goal)) return;
    command.has_goal = true;
    submit(command, verb, {});
  } else {
    reject(command, "target", {}, Rejection::kUnknownAction,
           "action " + std::to_string(m.action) + " (START = 1, SET_GOAL = 2)");
  }
}

void CommandIntake::handle_phase(const void* data, std::size_t size) {
  AuthTrailer trailer;
  const AuthCheck check = verify(data, size, trailer);  // before anything else is read
  Phase m;
  detail::WireReader in(data, size);
  const bool header = in.command_header(phase_hash_, m.utime, m.sender, m.sequence);
  const bool complete = header && in.i8(m.action) && in.f64(m.value) &&
                        in.auth_trailer(m.session, m.key_id) && in.finish();
  Command command;
  command.sender = m.sender;
  command.sequence = m.sequence;
  command.value = m.value;
  if (!complete) {
    ++decode_errors_phase_;
    if (header) reject(command, "phase", {}, Rejection::kMalformed, detail::to_string(in.error()));
    return;
  }
  if (m.action == lcmt_phase_command::HEARTBEAT) {
    // Alive, if it is a commander: a sender with a command accepted before; with authentication
    // on, only an authentic fresh one (a replayed heartbeat would keep a dead commander alive).
    if (!authorized(command, "heartbeat", {}, check, trailer, false, false)) return;
    if (senders_.known(m.sender)) executive_.note_command(MonotonicClock().now());
    return;
  }
  const bool halt = m.action == lcmt_phase_command::STOP || m.action == lcmt_phase_command::PAUSE;
  const char* action = wire::name_of(wire::kPhaseActions, m.action).data();  // a literal
  if (!authorized(command, action, {}, check, trailer, halt)) return;
  bool with_value = true;
  switch (m.action) {
    case lcmt_phase_command::PAUSE:
      command.kind = CommandKind::kPause;
      with_value = false;
      break;
    case lcmt_phase_command::RESUME:
      command.kind = CommandKind::kResume;
      with_value = false;
      break;
    case lcmt_phase_command::STOP:
      command.kind = CommandKind::kStop;
      with_value = false;
      break;
    case lcmt_phase_command::SPEED: command.kind = CommandKind::kSpeed; break;
    case lcmt_phase_command::SEEK_PHASE: command.kind = CommandKind::kSeekPhase; break;
    case lcmt_phase_command::SEEK_ARC_LENGTH: command.kind = CommandKind::kSeekArcLength; break;
    default:
      reject(command, "phase", {}, Rejection::kUnknownAction,
             "action " + std::to_string(m.action) + " (PAUSE = 1 ... HEARTBEAT = 7)");
      return;
  }
  const char* verb = to_string(command.kind);
  if (!sequence_ok(command, verb, {})) return;
  if (with_value) {
    if (!std::isfinite(m.value)) {
      reject(command, verb, {}, Rejection::kNonFinite, "value = " + number(m.value));
      return;
    }
    const bool phase = command.kind == CommandKind::kSeekPhase;
    if (phase ? !(m.value > 0.0 && m.value <= 1.0) : !(m.value >= 0.0)) {
      reject(
          command, verb, {}, Rejection::kOutOfRange,
          "value = " + number(m.value) + (phase ? " (a phase is in (0, 1])" : " (must be >= 0)"));
      return;
    }
    const double top = executive_.limits().max_speed_scale;
    if (command.kind == CommandKind::kSpeed && m.value > top) {
      reject(command, verb, {}, Rejection::kAboveMaxSpeed,
             "value = " + number(m.value) + ", limits.max_speed_scale = " + number(top));
      return;
    }
  }
  submit(command, verb, {});
}

// ---------------------------------------------------------------------------------------------
void CommandIntake::on_robot_state(const void* data, std::size_t size) noexcept {
  const std::int64_t arrived = MonotonicClock().now();
  // The LCM thread's stack (the message is about 9 KB), not the tick's.
  drake_driver::RobotStateMessage message;
  drake_driver::Refusal why;
  if (!drake_driver::decode(data, size, message, why)) {
    char text[160];
    drake_driver::describe(why, text, sizeof text);
    refuse_robot_state(text);
    return;
  }
  if (message.num_dofs != executive_.dofs()) {
    refuse_robot_state("wrong number of degrees of freedom");
    return;
  }
  if (!robot_id_.empty() && message.robot_id_length != 0 &&
      std::string_view(message.robot_id.data(), message.robot_id_length) != robot_id_) {
    refuse_robot_state("another robot_id");
    return;
  }
  ++robot_states_received_;
  executive_.submit_robot_state(drake_driver::to_robot_state(message, arrived));
}

template <class Status>
void CommandIntake::take_driver_status(const void* data, std::size_t size) noexcept {
  const std::int64_t arrived = MonotonicClock().now();
  Status status;
  drake_driver::Refusal why;
  if (!drake_driver::decode(data, size, status, why)) {
    char text[160];
    drake_driver::describe(why, text, sizeof text);
    refuse_robot_state(text);
    return;
  }
  if (status.num_joints != executive_.dofs()) {
    char text[160];
    std::snprintf(text, sizeof text, "num_joints = %d: the primitives have %d degrees of freedom",
                  static_cast<int>(status.num_joints), executive_.dofs());
    refuse_robot_state(text);
    return;
  }
  ++robot_states_received_;
  executive_.submit_robot_state(drake_driver::to_robot_state(status, arrived));
  if (driver_clock_ != nullptr) driver_clock_->post(arrived, status.utime);
}

void CommandIntake::on_iiwa_status(const void* data, std::size_t size) noexcept {
  take_driver_status<drake_driver::IiwaStatus>(data, size);
}
void CommandIntake::on_panda_status(const void* data, std::size_t size) noexcept {
  take_driver_status<drake_driver::PandaStatus>(data, size);
}

void CommandIntake::refuse_robot_state(const char* why) {
  ++robot_states_rejected_;
  try {
    robot_state_error_ = why;
  } catch (...) {  // an allocation failure on a reason: the count stays right
  }
}

// ---------------------------------------------------------------------------------------------
std::string describe(const CommandOutcome& outcome, const CommandIntake& intake) {
  std::string text = to_string(outcome.kind);
  switch (outcome.kind) {
    case CommandKind::kStart:
      // Installed (generalized) primitives follow the loaded ones, named as the intake last
      // saw them installed.
      if (!intake.primitive_name(outcome.requested).empty())
        text += " " + intake.primitive_name(outcome.requested);
      break;
    case CommandKind::kSpeed:
    case CommandKind::kSeekPhase:
    case CommandKind::kSeekArcLength: text += " " + number(outcome.value); break;
    default: break;
  }
  return text;
}

ExecutiveNode::ExecutiveNode(lcm::LCM& lcm, ExecutiveBase& executive, Channels channels,
                             double status_rate, RealtimeReport realtime, lcm::LCM* publish_lcm)
    : lcm_(lcm),
      publish_lcm_(publish_lcm != nullptr ? *publish_lcm : lcm),
      executive_(executive),
      channels_(std::move(channels)),
      realtime_(std::move(realtime)),
      intake_(executive) {
  if (!lcm_.good() || !publish_lcm_.good()) {
    throw Error("executive node: the LCM instance is not initialized");
  }
  if (!(status_rate > 0.0) || !std::isfinite(status_rate) || status_rate > 1000.0) {
    throw Error("executive node: status rate must be in (0, 1000] Hz, got " + number(status_rate));
  }
  status_period_ = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / status_rate));
  next_status_ = std::chrono::steady_clock::now();
  last_status_ = next_status_ - status_period_;
  pending_.reserve(kMaxAcksPerStatus);
  if (executive_.pose_mode()) {
    subscriptions_.push_back(lcm_.subscribeFunction(
        channels_.pose_target,
        +[](const lcm::ReceiveBuffer* buffer, const std::string&, CommandIntake* intake) {
          intake->on_pose_target(buffer->data, buffer->data_size);
        },
        &intake_));
  } else {
    subscriptions_.push_back(lcm_.subscribeFunction(
        channels_.target,
        +[](const lcm::ReceiveBuffer* buffer, const std::string&, CommandIntake* intake) {
          intake->on_target(buffer->data, buffer->data_size);
        },
        &intake_));
  }
  subscriptions_.push_back(lcm_.subscribeFunction(
      channels_.phase,
      +[](const lcm::ReceiveBuffer* buffer, const std::string&, CommandIntake* intake) {
        intake->on_phase(buffer->data, buffer->data_size);
      },
      &intake_));
  if (executive_.options().robot.enabled && channels_.driver_status.empty()) {
    subscriptions_.push_back(lcm_.subscribeFunction(
        channels_.robot_state,
        +[](const lcm::ReceiveBuffer* buffer, const std::string&, CommandIntake* intake) {
          intake->on_robot_state(buffer->data, buffer->data_size);
        },
        &intake_));
  }
  identity_.joint_names = joint_names({}, executive_.dofs());
}

void ExecutiveNode::use_driver(Driver driver, DriverClock* clock) {
  if (driver == Driver::kAldmp) return;
  if (channels_.driver_status.empty())
    throw Error("driver " + std::string(to_string(driver)) + ": no status channel");
  intake_.set_driver_clock(clock);
  using Handler = void (*)(const lcm::ReceiveBuffer*, const std::string&, CommandIntake*);
  const Handler handler =
      driver == Driver::kIiwa
          ? +[](const lcm::ReceiveBuffer* buffer, const std::string&,
                CommandIntake* intake) { intake->on_iiwa_status(buffer->data, buffer->data_size); }
          : +[](const lcm::ReceiveBuffer* buffer, const std::string&, CommandIntake* intake) {
              intake->on_panda_status(buffer->data, buffer->data_size);
            };
  subscriptions_.push_back(lcm_.subscribeFunction(channels_.driver_status, handler, &intake_));
}

void ExecutiveNode::set_identity(const RobotIdentity& identity) {
  identity_.robot_id = identity.robot_id;
  identity_.joint_names = joint_names(identity, executive_.dofs());
  intake_.set_robot_id(identity.robot_id);
}

ExecutiveNode::~ExecutiveNode() {
  for (lcm::Subscription* subscription : subscriptions_) lcm_.unsubscribe(subscription);
}

void ExecutiveNode::remember(Ack ack) {
  if (ack.accepted) {
    ++accepted_;
  } else {
    ++rejected_;
  }
  recent_.push_front(ack);
  while (recent_.size() > kAcksKept) recent_.pop_back();
  // Acceptances always go out (the queue bounds them); rejections while there is room.
  if (ack.accepted || pending_.size() < kMaxAcksPerStatus) {
    pending_.push_back(std::move(ack));
  } else {
    ++acks_dropped_;
  }
}

void ExecutiveNode::collect() {
  intake_.collect_generalization();
  for (Ack& ack : intake_.take_rejections()) remember(std::move(ack));
  CommandOutcome outcome;
  while (executive_.outcomes().try_pop(outcome)) {
    intake_.on_outcome(outcome);
    Ack ack;
    ack.sender = outcome.sender;
    ack.sequence = outcome.sequence;
    ack.accepted = outcome.rejection == Rejection::kNone;
    ack.tick = outcome.tick;
    ack.code = outcome.rejection;
    ack.command = describe(outcome, intake_);
    if (!ack.accepted) {
      ack.reason = to_string(outcome.rejection);
      if (outcome.rejection == Rejection::kNotApplicable) {
        ack.reason += std::string(" (") + to_string(outcome.state) + ")";
      }
    }
    remember(std::move(ack));
  }
}

int ExecutiveNode::spin_once(int timeout_ms) {
  // With acknowledgements waiting, wake when the next status may go out.
  // Wake for the next periodic status, and with acknowledgements waiting, when the next
  // status may go out.
  auto now = std::chrono::steady_clock::now();
  const auto wake =
      pending_.empty() ? next_status_ : std::min(next_status_, last_status_ + kAckInterval);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(wake - now).count() + 1;
  timeout_ms = static_cast<int>(std::clamp<long long>(ms, 0, timeout_ms));
  if (intake_.generalizing()) timeout_ms = std::min(timeout_ms, 1);  // its START goes out soon
  const int result = lcm_.handleTimeout(timeout_ms);
  collect();
  now = std::chrono::steady_clock::now();
  const bool acks_due = !pending_.empty() && now >= last_status_ + kAckInterval;
  if (acks_due || now >= next_status_) {
    publish_status(false);
    if (now >= next_status_) {
      next_status_ += status_period_;
      if (next_status_ < now) next_status_ = now + status_period_;
    }
  }
  return result;
}

namespace {
std::vector<double> values_or_nan(const Eigen::VectorXd& values, int dofs, double none) {
  if (values.size() != dofs) return std::vector<double>(static_cast<std::size_t>(dofs), none);
  return std::vector<double>(values.data(), values.data() + dofs);
}

// lcm-gen's boolean is an int8_t.
std::int8_t flag(bool value) { return static_cast<std::int8_t>(value); }

void add_acks(lcmt_status& s, const std::vector<Ack>& pending) {
  s.num_acks = static_cast<std::int32_t>(pending.size());
  for (const Ack& ack : pending) {
    lcmt_ack a;
    a.sender = ack.sender;
    a.sequence = ack.sequence;
    a.accepted = flag(ack.accepted);
    a.tick = ack.tick;
    a.code = static_cast<std::int8_t>(ack.code);
    a.command = ack.command;
    a.reason = ack.reason;
    s.acks.push_back(std::move(a));
  }
}

// The tick's counters (ExecutiveCounters) as the status carries them.
void add_counters(lcmt_status& s, const ExecutiveCounters& c) {
  s.ticks = c.ticks;
  s.deadline_misses = c.deadline_misses;
  s.skipped_ticks = c.skipped_ticks;
  s.step_failures = c.step_failures;
  s.limit_interventions = c.limit_interventions;
  s.lost_outcomes = c.lost_outcomes;
  s.supervisor_faults = c.supervisor_faults;
  s.supervisor_fault = to_string(static_cast<SupervisorFault>(c.supervisor_fault));
  s.robot_outliers = c.robot_outliers;
  s.superseded = c.superseded;
  s.phase_brakes = c.phase_brakes;
  s.stop_time = c.stop_time;
  s.brake_time = c.brake_time;
  s.speed_cap = c.speed_cap;
}

void add_timing(lcmt_status& s, const TimingSummary& compute, const TimingSummary& latency,
                const RealtimeReport& realtime) {
  s.window_ticks = static_cast<std::int32_t>(compute.samples);
  s.compute_p50_us = compute.p50_us;
  s.compute_p99_us = compute.p99_us;
  s.compute_max_us = compute.max_us;
  s.latency_p50_us = latency.p50_us;
  s.latency_p99_us = latency.p99_us;
  s.latency_max_us = latency.max_us;
  s.realtime_scheduling = flag(realtime.fifo);
  s.realtime_priority = realtime.priority;
  s.memory_locked = flag(realtime.memory_locked);
  s.realtime_note = realtime.note;
}

void add_limits(lcmt_status& s, const Limits& limits, int dofs) {
  const double inf = std::numeric_limits<double>::infinity();
  s.max_speed_scale = limits.max_speed_scale;
  s.position_min = values_or_nan(limits.position_min, dofs, -inf);
  s.position_max = values_or_nan(limits.position_max, dofs, inf);
  s.velocity_limit = values_or_nan(limits.velocity, dofs, inf);
  s.acceleration_limit = values_or_nan(limits.acceleration, dofs, inf);
  s.jerk_limit = values_or_nan(limits.jerk, dofs, inf);
  s.position_limits_source = limits.position_source;
  s.velocity_limits_source = limits.velocity_source;
  s.acceleration_limits_source = limits.acceleration_source;
  s.jerk_limits_source = limits.jerk_source;
}

// Why the motion is held back, in words, with the numbers and what to do.
std::string hold_reason(const RobotLoopReport& r, const ExecutiveCounters& c) {
  std::string reason = to_string(r.reason);
  switch (r.reason) {
    case HoldReason::kNone: break;
    case HoldReason::kWaitingForRobot:
      if (r.reason_value == 1.0)
        reason = "waiting: the measured robot is outside the position limits";
      else if (r.reason_value == 2.0)
        reason = "waiting: the driver's start-up guard (" + number(r.reason_limit) +
                 " s after its first status, no command)";
      break;
    case HoldReason::kRobotStateStale:
      reason += r.reason_value < 0.0
                    ? std::string(": none arrived")
                    : ": " + number(r.reason_value) + " s old > " + number(r.reason_limit) + " s";
      reason += "; START again once it is fresh";
      break;
    case HoldReason::kCommanderSilent:
      reason +=
          ": " + number(r.reason_value) + " s > " + number(r.reason_limit) + " s; RESUME continues";
      break;
    case HoldReason::kTrackingPause:
      reason +=
          " " + number(r.reason_value) + " > " + number(r.reason_limit) + "; RESUME continues";
      break;
    case HoldReason::kTrackingStop:
      reason += " " + number(r.reason_value) + " > " + number(r.reason_limit) +
                "; holding the measured position, START again";
      break;
    case HoldReason::kPhaseStopping:
      reason += ": tracking error " + number(r.reason_value) + " > " + number(r.reason_limit);
      break;
    case HoldReason::kExternalTorque:
      reason += ": " + number(r.reason_value) + " N m > " + number(r.reason_limit) + " N m";
      break;
    case HoldReason::kStartFromRest: reason += "; STOP or PAUSE cancels it"; break;
    case HoldReason::kDriverPeriod:
      reason += " " + number(1e3 * r.reason_value) + " ms is shorter than the configured " +
                number(1e3 * r.reason_limit) + " ms (rate: the driver's rate); START again";
      break;
    case HoldReason::kSupervisor:
      reason += ": " +
                std::string(to_string(static_cast<SupervisorFault>(
                    c.supervisor_fault != 0 ? c.supervisor_fault
                                            : static_cast<std::uint8_t>(r.reason_value)))) +
                "; holding, START again";
      break;
    case HoldReason::kRobotOutliers:
      reason += ": " + number(r.reason_value) + " of the last " + number(r.reason_limit) +
                " samples; holding, START again";
      break;
    case HoldReason::kSpeedCap:
      reason += ": speed scale " + number(r.reason_value) + " of " + number(r.reason_limit) +
                " commanded";
      break;
  }
  return reason;
}

// The motion in progress, and the robot loop as configured and as measured.
void add_motion(lcmt_status& s, const RobotLoopReport& r, const ExecutiveBase::Summary& active,
                const RobotLoopOptions& robot, int dofs) {
  s.goal.assign(r.goal.begin(), r.goal.begin() + dofs);
  s.path_length = active.path_length;
  s.duration = active.duration;
  s.arc_length = r.arc_length;
  s.progress = r.progress;
  s.speed_scale = r.speed_scale;
  s.robot_state_enabled = flag(robot.enabled);
  s.robot_state_fresh = flag(r.fresh);
  s.robot_state_age = r.age;
  s.measured_position.assign(r.measured.begin(), r.measured.begin() + dofs);
  s.tracking_error = r.tracking_error;
  s.phase_stop_factor = r.phase_stop_factor;
  s.tracking_slow_from = robot.slow_from;
  s.tracking_halt_at = robot.halt_at;
  s.tracking_pause_beyond = robot.pause_beyond;
  s.tracking_stop_beyond = robot.stop_beyond;
  s.commander_age = r.commander_age;
}
// Whether commands are authenticated, this run's session, and what the authentication refused.
void add_authentication(lcmt_status& s, const CommandIntake& intake) {
  s.session = intake.session();
  s.auth_enabled = flag(intake.authentication());
  s.auth_halts = flag(intake.halts_authenticated());
  s.auth_keys = static_cast<std::int32_t>(intake.auth_keys());
  const AuthCounters& a = intake.auth_counters();
  s.auth_no_mac = a.no_mac;
  s.auth_bad_mac = a.bad_mac;
  s.auth_unknown_key = a.unknown_key;
  s.auth_stale_session = a.stale_session;
  s.auth_sequence = a.sequence;
}
}  // namespace

lcmt_status ExecutiveNode::make_status(bool shutting_down) const {
  const ExecutiveCounters c = executive_.counters();
  lcmt_status s;
  s.utime = epoch_microseconds();
  s.tick = c.last_tick;
  s.state = static_cast<std::int8_t>(c.state);
  s.primitive = intake_.primitive_name(c.primitive);
  s.num_primitives = executive_.primitive_count();
  for (int i = 0; i < s.num_primitives; ++i) s.primitives.push_back(executive_.primitive_name(i));
  s.num_dofs = executive_.dofs();
  s.rate = executive_.options().rate;
  s.shutting_down = flag(shutting_down);
  add_acks(s, pending_);
  s.acks_dropped = acks_dropped_ + intake_.rejections_dropped();
  add_counters(s, c);
  s.commands_accepted = accepted_;
  s.commands_rejected = rejected_;
  s.decode_errors_target = intake_.decode_errors_target();
  s.decode_errors_phase = intake_.decode_errors_phase();
  s.publish_failures = setpoint_sender_ != nullptr ? setpoint_sender_->failures() : 0;
  s.dropped_setpoints = setpoint_sender_ != nullptr ? setpoint_sender_->dropped() : 0;
  s.lost_halt_acks = executive_.inbox().lost_halt_acks();
  const TimingSummary compute = executive_.compute_window().summarize();
  const TimingSummary latency = executive_.latency_window().summarize();
  add_timing(s, compute, latency, realtime_);
  const Limits& limits = executive_.limits();
  const int dofs = executive_.dofs();
  add_limits(s, limits, dofs);

  // Readable: who, what state in words, why held back, the motion in progress.
  const RobotLoopReport r = executive_.robot_report();
  const RobotLoopOptions& robot = executive_.options().robot;
  s.robot_id = identity_.robot_id;
  s.joint_names = identity_.joint_names;
  if (r.waiting) s.state = wire::kWaitingState;  // lcmt_setpoint.WAITING
  s.state_text =
      r.waiting ? std::string(wire::state_name(wire::kWaitingState)) : to_string(c.state);
  std::string reason = hold_reason(r, c);
  // A signal: braking to rest (statuses go on), then the final status.
  if (shutting_down) {
    reason = "shutting down: final state " + s.state_text + (reason.empty() ? "" : "; " + reason);
  } else if (braking_for_shutdown_) {
    reason = "shutting down: braking to rest" + (reason.empty() ? "" : "; " + reason);
  }
  s.reason = reason;
  const ExecutiveBase::Summary active = intake_.summary(c.primitive);
  add_motion(s, r, active, robot, dofs);
  add_authentication(s, intake_);
  s.robot_states_received = intake_.robot_states_received();
  s.robot_states_rejected = intake_.robot_states_rejected();
  s.robot_state_error = intake_.robot_state_error();
  return s;
}

void ExecutiveNode::publish_status(bool shutting_down) {
  const lcmt_status status = make_status(shutting_down);
  publish_lcm_.publish(channels_.status, &status);
  pending_.clear();
  last_status_ = std::chrono::steady_clock::now();
  ++statuses_;
}

}  // namespace aldmp

#include "aldmp/executive_node.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "aldmp/error.hpp"

namespace aldmp {
namespace {

std::string number(double value) {
  std::ostringstream out;
  out.precision(10);
  out << value;
  return out.str();
}

// Capacity kept in the decoded messages so that a valid command decodes without allocating.
constexpr std::size_t kNameCapacity = 256;

}  // namespace

// ---------------------------------------------------------------------------------------------
LcmSetpointPublisher::LcmSetpointPublisher(lcm::LCM& lcm, std::string channel,
                                           std::vector<std::string> primitives, int dofs)
    : lcm_(lcm.getUnderlyingLCM()), channel_(std::move(channel)), primitives_(std::move(primitives)) {
  if (lcm_ == nullptr) throw Error("setpoint publisher: the LCM instance is not initialized");
  // The executive's two slots for installed (generalized) primitives come after the loaded
  // ones; their names change on the LCM thread, so setpoints carry a fixed label (the status
  // names the generalized primitive).
  primitives_.push_back("generalized-1");
  primitives_.push_back("generalized-2");
  std::size_t longest = 0;
  for (const std::string& name : primitives_) longest = std::max(longest, name.size());
  message_.primitive.reserve(longest);
  message_.num_dofs = dofs;
  message_.position.assign(static_cast<std::size_t>(dofs), 0.0);
  message_.velocity.assign(static_cast<std::size_t>(dofs), 0.0);
  message_.acceleration.assign(static_cast<std::size_t>(dofs), 0.0);
  message_.primitive.assign(longest, 'x');
  buffer_.resize(static_cast<std::size_t>(message_.getEncodedSize()));
  message_.primitive.clear();
  // The first encode initializes the type's static hash; do it here, not in the tick.
  message_.encode(buffer_.data(), 0, static_cast<int>(buffer_.size()));
}

void LcmSetpointPublisher::publish(const Setpoint& setpoint, const SetpointInfo& info) noexcept {
  lcmt_setpoint& m = message_;
  m.utime = info.utime;
  m.tick = info.tick;
  m.state = static_cast<std::int8_t>(setpoint.state);
  const std::string& name = primitives_[static_cast<std::size_t>(info.primitive)];
  m.primitive.assign(name.data(), name.size());  // within the reserved capacity
  m.sequence = info.sequence;
  m.phase = setpoint.phase;
  m.arc_length = setpoint.arc_length;
  m.arc_speed = setpoint.arc_speed;
  m.speed_scale = setpoint.speed_scale;
  for (int j = 0; j < m.num_dofs; ++j) {
    m.position[static_cast<std::size_t>(j)] = setpoint.position[j];
    m.velocity[static_cast<std::size_t>(j)] = setpoint.velocity[j];
    m.acceleration[static_cast<std::size_t>(j)] = setpoint.acceleration[j];
  }
  const int size = m.encode(buffer_.data(), 0, static_cast<int>(buffer_.size()));
  if (size < 0 || lcm_publish(lcm_, channel_.c_str(), buffer_.data(), static_cast<unsigned>(size)) != 0) {
    failures_.store(failures_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
}

// ---------------------------------------------------------------------------------------------
CommandIntake::CommandIntake(Executive& executive) : executive_(executive) {
  target_.primitive.reserve(kNameCapacity);
  target_.start_position.reserve(kMaxCommandDofs);
  target_.goal.reserve(kMaxCommandDofs);
  rejections_.reserve(16);
}

std::vector<Ack> CommandIntake::take_rejections() {
  std::vector<Ack> out;
  out.swap(rejections_);
  rejections_.reserve(16);
  return out;
}

// The strings of a rejection are made here only: a valid command builds none.
void CommandIntake::reject(std::int64_t sequence, const char* verb, std::string_view name,
                           Rejection rejection, const std::string& detail) {
  Ack ack;
  ack.sequence = sequence;
  ack.accepted = false;
  ack.command = verb;
  if (!name.empty()) ack.command.append(" ").append(name);
  ack.reason = to_string(rejection);
  if (!detail.empty()) ack.reason += ": " + detail;
  rejections_.push_back(std::move(ack));
}

bool CommandIntake::sequence_ok(std::int64_t sequence, const char* verb, std::string_view name) {
  if (sequence <= last_sequence_) {
    reject(sequence, verb, name, Rejection::kOutOfSequence,
           "sequence " + std::to_string(sequence) + " is not above the last one received (" +
               std::to_string(last_sequence_) + ")");
    return false;
  }
  last_sequence_ = sequence;
  return true;
}

void CommandIntake::submit(const Command& command, const char* verb, std::string_view name) {
  if (!executive_.commands().try_push(command)) {
    if (command.kind == CommandKind::kStart && command.primitive >= executive_.primitive_count()) {
      executive_.abandon(command.primitive);  // an installed primitive nobody will start
    }
    reject(command.sequence, verb, name, Rejection::kQueueFull,
           std::to_string(Executive::CommandQueue::capacity()) + " commands waiting");
  }
}

bool CommandIntake::take_vector(const Command& command, const char* verb, std::string_view name,
                                const char* field, const std::vector<double>& values, int count,
                                std::array<double, kMaxCommandDofs>& out) {
  const int dofs = executive_.dofs();
  if (count != dofs || values.size() != static_cast<std::size_t>(count)) {
    reject(command.sequence, verb, name, Rejection::kWrongDofCount,
           std::string(field) + " has " + std::to_string(count) + " values, the primitives have " +
               std::to_string(dofs) + " degrees of freedom");
    return false;
  }
  for (int j = 0; j < dofs; ++j) {
    const double value = values[static_cast<std::size_t>(j)];
    if (!std::isfinite(value)) {
      reject(command.sequence, verb, name, Rejection::kNonFinite,
             std::string(field) + "[" + std::to_string(j) + "] = " + number(value));
      return false;
    }
    out[static_cast<std::size_t>(j)] = value;
  }
  const Limits& limits = executive_.options().limits;
  const int outside = position_violation(limits, out.data());
  if (outside >= 0) {
    reject(command.sequence, verb, name, Rejection::kOutsideLimits,
           std::string(field) + "[" + std::to_string(outside) + "] = " + number(out[outside]) +
               " is outside [" + number(limits.position_min[outside]) + ", " +
               number(limits.position_max[outside]) + "]");
    return false;
  }
  return true;
}

void CommandIntake::set_library(const Generalizer* generalizer, std::string name) {
  generalizer_ = generalizer;
  library_name_ = std::move(name);
}

int CommandIntake::generalized(const lcmt_target_command& m, const char* verb) {
  if (generalizer_ == nullptr || m.primitive != library_name_) {
    reject(m.sequence, verb, m.primitive, Rejection::kUnknownPrimitive,
           generalizer_ == nullptr ? "a query, but no library is loaded (--library)"
                                   : "a query for '" + m.primitive + "', the library is '" + library_name_ + "'");
    return -1;
  }
  const Eigen::Map<const Eigen::VectorXd> query(m.query.data(), static_cast<Eigen::Index>(m.query.size()));
  if (m.num_query != static_cast<int>(m.query.size()) || !query.allFinite()) {
    reject(m.sequence, verb, m.primitive, Rejection::kNonFinite, "the query is not finite");
    return -1;
  }
  std::string name = library_name_ + "(";
  for (Eigen::Index k = 0; k < query.size(); ++k) name += (k ? "," : "") + number(query[k]);
  name += ")";
  try {
    // Outside the tick: the regression, the new Stepper (allocations), then a wait-free slot.
    const int index = executive_.install(generalizer_->generalize(query, name));
    if (index < 0) {
      reject(m.sequence, verb, m.primitive, Rejection::kQueueFull,
             "both generalization slots are busy (one running, one queued)");
    }
    return index;
  } catch (const Error& e) {
    reject(m.sequence, verb, m.primitive, Rejection::kOutOfRange, e.what());
    return -1;
  }
}

void CommandIntake::on_target(const void* data, std::size_t size) {
  if (target_.decode(data, 0, static_cast<int>(size)) < 0) {
    ++decode_errors_;
    return;
  }
  const lcmt_target_command& m = target_;
  Command command;
  command.sequence = m.sequence;
  if (m.action == lcmt_target_command::START) {
    command.kind = CommandKind::kStart;
    const char* verb = to_string(command.kind);
    if (!sequence_ok(m.sequence, verb, m.primitive)) return;
    // Validate start and goal before generalizing (which takes a slot).
    if (m.num_query > 0 && (m.num_start != 0 || m.num_goal != 0)) {
      std::array<double, kMaxCommandDofs> scratch{};
      if (m.num_start != 0 && !take_vector(command, verb, m.primitive, "start_position", m.start_position,
                                           m.num_start, scratch)) {
        return;
      }
      if (m.num_goal != 0 && !take_vector(command, verb, m.primitive, "goal", m.goal, m.num_goal, scratch)) {
        return;
      }
    }
    command.primitive = m.num_query > 0 ? generalized(m, verb) : executive_.find_primitive(m.primitive);
    if (m.num_query > 0 && command.primitive < 0) return;  // rejected with its reason
    if (command.primitive < 0) {
      std::string loaded;
      for (int i = 0; i < executive_.primitive_count(); ++i) {
        loaded += (i ? ", " : "") + executive_.primitive(i).name();
      }
      reject(m.sequence, verb, m.primitive, Rejection::kUnknownPrimitive,
             "'" + m.primitive + "' (loaded: " + loaded + ")");
      return;
    }
    if (m.num_start != 0) {
      if (!take_vector(command, verb, m.primitive, "start_position", m.start_position,
                       m.num_start, command.start_position)) {
        return;
      }
      command.has_start = true;
    }
    if (m.num_goal != 0) {
      if (!take_vector(command, verb, m.primitive, "goal", m.goal, m.num_goal, command.goal)) {
        return;
      }
      command.has_goal = true;
    }
    submit(command, verb, m.primitive);
  } else if (m.action == lcmt_target_command::SET_GOAL) {
    command.kind = CommandKind::kSetGoal;
    const char* verb = to_string(command.kind);
    if (!sequence_ok(m.sequence, verb, {})) return;
    if (!m.primitive.empty()) {
      command.primitive = executive_.find_primitive(m.primitive);
      if (command.primitive < 0) {
        reject(m.sequence, verb, {}, Rejection::kUnknownPrimitive, "'" + m.primitive + "'");
        return;
      }
    }
    if (!take_vector(command, verb, {}, "goal", m.goal, m.num_goal, command.goal)) return;
    command.has_goal = true;
    submit(command, verb, {});
  } else {
    if (!sequence_ok(m.sequence, "target", {})) return;
    reject(m.sequence, "target", {}, Rejection::kUnknownAction,
           "action " + std::to_string(m.action) + " (START = 1, SET_GOAL = 2)");
  }
}

void CommandIntake::on_phase(const void* data, std::size_t size) {
  if (phase_.decode(data, 0, static_cast<int>(size)) < 0) {
    ++decode_errors_;
    return;
  }
  const lcmt_phase_command& m = phase_;
  Command command;
  command.sequence = m.sequence;
  command.value = m.value;
  bool with_value = true;
  switch (m.action) {
    case lcmt_phase_command::PAUSE: command.kind = CommandKind::kPause; with_value = false; break;
    case lcmt_phase_command::RESUME: command.kind = CommandKind::kResume; with_value = false; break;
    case lcmt_phase_command::STOP: command.kind = CommandKind::kStop; with_value = false; break;
    case lcmt_phase_command::SPEED: command.kind = CommandKind::kSpeed; break;
    case lcmt_phase_command::SEEK_PHASE: command.kind = CommandKind::kSeekPhase; break;
    case lcmt_phase_command::SEEK_ARC_LENGTH: command.kind = CommandKind::kSeekArcLength; break;
    default:
      if (!sequence_ok(m.sequence, "phase", {})) return;
      reject(m.sequence, "phase", {}, Rejection::kUnknownAction,
             "action " + std::to_string(m.action) + " (PAUSE = 1 ... SEEK_ARC_LENGTH = 6)");
      return;
  }
  const char* verb = to_string(command.kind);
  if (!sequence_ok(m.sequence, verb, {})) return;
  if (with_value) {
    if (!std::isfinite(m.value)) {
      reject(m.sequence, verb, {}, Rejection::kNonFinite, "value = " + number(m.value));
      return;
    }
    const bool phase = command.kind == CommandKind::kSeekPhase;
    if (phase ? !(m.value > 0.0 && m.value <= 1.0) : !(m.value >= 0.0)) {
      reject(m.sequence, verb, {}, Rejection::kOutOfRange,
             "value = " + number(m.value) + (phase ? " (a phase is in (0, 1])" : " (must be >= 0)"));
      return;
    }
  }
  submit(command, verb, {});
}

// ---------------------------------------------------------------------------------------------
std::string describe(const CommandOutcome& outcome, const Executive& executive) {
  std::string text = to_string(outcome.kind);
  switch (outcome.kind) {
    case CommandKind::kStart:
      // Installed (generalized) primitives follow the loaded ones; this runs on the LCM
      // thread, which installs them, so reading the slot is safe.
      if (outcome.requested >= 0 && outcome.requested < executive.primitive_count() + 2) {
        text += " " + executive.primitive(outcome.requested).name();
      }
      break;
    case CommandKind::kSpeed:
    case CommandKind::kSeekPhase:
    case CommandKind::kSeekArcLength: text += " " + number(outcome.value); break;
    default: break;
  }
  return text;
}

ExecutiveNode::ExecutiveNode(lcm::LCM& lcm, Executive& executive, Channels channels,
                             double status_rate, RealtimeReport realtime)
    : lcm_(lcm),
      executive_(executive),
      channels_(std::move(channels)),
      realtime_(std::move(realtime)),
      intake_(executive) {
  if (!lcm_.good()) throw Error("executive node: the LCM instance is not initialized");
  if (!(status_rate > 0.0) || !std::isfinite(status_rate)) {
    throw Error("executive node: status rate must be positive, got " + number(status_rate));
  }
  status_period_ = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / status_rate));
  next_status_ = std::chrono::steady_clock::now();
  subscriptions_.push_back(lcm_.subscribeFunction(
      channels_.target,
      +[](const lcm::ReceiveBuffer* buffer, const std::string&, CommandIntake* intake) {
        intake->on_target(buffer->data, buffer->data_size);
      },
      &intake_));
  subscriptions_.push_back(lcm_.subscribeFunction(
      channels_.phase,
      +[](const lcm::ReceiveBuffer* buffer, const std::string&, CommandIntake* intake) {
        intake->on_phase(buffer->data, buffer->data_size);
      },
      &intake_));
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
  acks_.push_front(std::move(ack));
  while (acks_.size() > kAcksKept) acks_.pop_back();
  ack_pending_ = true;
}

void ExecutiveNode::collect() {
  for (Ack& ack : intake_.take_rejections()) remember(std::move(ack));
  CommandOutcome outcome;
  while (executive_.outcomes().try_pop(outcome)) {
    Ack ack;
    ack.sequence = outcome.sequence;
    ack.accepted = outcome.rejection == Rejection::kNone;
    ack.tick = outcome.tick;
    ack.command = describe(outcome, executive_);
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
  const int result = lcm_.handleTimeout(timeout_ms);
  collect();
  const auto now = std::chrono::steady_clock::now();
  if (ack_pending_ || now >= next_status_) {
    publish_status(false);
    if (now >= next_status_) {
      next_status_ += status_period_;
      if (next_status_ < now) next_status_ = now + status_period_;
    }
  }
  return result;
}

lcmt_status ExecutiveNode::make_status(bool shutting_down) const {
  const ExecutiveCounters c = executive_.counters();
  lcmt_status s;
  s.utime = epoch_microseconds();
  s.tick = c.last_tick;
  s.state = static_cast<std::int8_t>(c.state);
  s.primitive = executive_.primitive(c.primitive).name();
  s.num_primitives = executive_.primitive_count();
  for (int i = 0; i < s.num_primitives; ++i) s.primitives.push_back(executive_.primitive(i).name());
  s.num_dofs = executive_.dofs();
  s.rate = executive_.options().rate;
  s.shutting_down = shutting_down;
  s.last_sequence = intake_.last_sequence();
  s.num_acks = static_cast<std::int32_t>(acks_.size());
  for (const Ack& ack : acks_) {
    s.ack_sequence.push_back(ack.sequence);
    s.ack_accepted.push_back(ack.accepted);
    s.ack_tick.push_back(ack.tick);
    s.ack_command.push_back(ack.command);
    s.ack_reason.push_back(ack.reason);
  }
  s.ticks = c.ticks;
  s.deadline_misses = c.deadline_misses;
  s.skipped_ticks = c.skipped_ticks;
  s.commands_accepted = accepted_;
  s.commands_rejected = rejected_;
  s.decode_errors = intake_.decode_errors();
  s.step_failures = c.step_failures;
  const TimingSummary compute = executive_.compute_window().summarize();
  const TimingSummary latency = executive_.latency_window().summarize();
  s.window_ticks = static_cast<std::int32_t>(compute.samples);
  s.compute_p50_us = compute.p50_us;
  s.compute_p99_us = compute.p99_us;
  s.compute_max_us = compute.max_us;
  s.latency_p50_us = latency.p50_us;
  s.latency_p99_us = latency.p99_us;
  s.latency_max_us = latency.max_us;
  s.realtime_scheduling = realtime_.fifo;
  s.realtime_priority = realtime_.priority;
  s.memory_locked = realtime_.memory_locked;
  s.realtime_note = realtime_.note;
  s.speed_cap = c.speed_cap;
  return s;
}

void ExecutiveNode::publish_status(bool shutting_down) {
  const lcmt_status status = make_status(shutting_down);
  lcm_.publish(channels_.status, &status);
  ack_pending_ = false;
}

}  // namespace aldmp

#include "aldmp/executive.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <unordered_set>

#include "aldmp/error.hpp"

namespace aldmp {

const char* to_string(CommandKind kind) noexcept {
  switch (kind) {
    case CommandKind::kStart: return "start";
    case CommandKind::kSetGoal: return "goal";
    case CommandKind::kPause: return "pause";
    case CommandKind::kResume: return "resume";
    case CommandKind::kStop: return "stop";
    case CommandKind::kSpeed: return "speed";
    case CommandKind::kSeekPhase: return "seek phase";
    case CommandKind::kSeekArcLength: return "seek arc length";
  }
  return "unknown";
}

const char* to_string(Rejection rejection) noexcept {
  switch (rejection) {
    case Rejection::kNone: return "";
    case Rejection::kUnknownPrimitive: return "unknown primitive";
    case Rejection::kWrongDofCount: return "wrong number of degrees of freedom";
    case Rejection::kNonFinite: return "NaN or Inf in the command";
    case Rejection::kOutsideLimits: return "outside the position limits";
    case Rejection::kOutOfSequence: return "out of sequence";
    case Rejection::kOutOfRange: return "value out of range";
    case Rejection::kNotApplicable: return "not applicable in this state";
    case Rejection::kStartWhileMoving:
      return "a start position is accepted only at rest (idle or finished); "
             "omit it to start from the current setpoint";
    case Rejection::kWrongPrimitive: return "the goal names a primitive that is not active";
    case Rejection::kUnknownAction: return "unknown action";
    case Rejection::kQueueFull: return "command queue full";
  }
  return "unknown";
}

namespace {

Rejection rejection_of(CommandResult result) noexcept {
  switch (result) {
    case CommandResult::kAccepted: return Rejection::kNone;
    case CommandResult::kNonFinite: return Rejection::kNonFinite;
    case CommandResult::kOutOfRange: return Rejection::kOutOfRange;
    case CommandResult::kNotApplicable: return Rejection::kNotApplicable;
  }
  return Rejection::kNotApplicable;
}

// Single-writer counter: the tick thread stores, others load.
void bump(std::atomic<std::int64_t>& counter, std::int64_t by = 1) noexcept {
  counter.store(counter.load(std::memory_order_relaxed) + by, std::memory_order_relaxed);
}

}  // namespace

struct Executive::Impl {
  ExecutiveOptions options;
  SetpointSink& sink;
  std::vector<std::unique_ptr<Stepper>> steppers;
  // Installed primitives (generalized on the command thread). A slot is written by the command
  // thread only while not busy; busy is set (release) before its start is queued and cleared by
  // the tick (release) when the slot is no longer needed.
  std::array<std::unique_ptr<Stepper>, 2> slots;
  std::array<std::atomic<bool>, 2> slot_busy{};
  int dofs = 0;
  std::int64_t period_ns = 0;
  bool has_dynamic_limits = false;

  CommandQueue commands;
  OutcomeQueue outcomes;

  // Tick-thread state.
  int active = 0;
  Setpoint setpoint;
  Eigen::VectorXd rest;  // zeros: the velocity of an explicit start
  double speed_scale = 1.0;  // the commanded speed scale, kept across primitives
  double cap = std::numeric_limits<double>::infinity();
  std::int64_t origin_ns = 0;
  std::int64_t origin_utime = 0;
  std::int64_t last_tick = 0;
  std::int64_t next_deadline = 0;
  std::int64_t accepted_sequence = 0;

  // Shared with other threads.
  std::atomic<std::int64_t> ticks{0};
  std::atomic<std::int64_t> published_tick{0};
  std::atomic<std::int64_t> deadline_misses{0};
  std::atomic<std::int64_t> skipped_ticks{0};
  std::atomic<std::int64_t> lost_outcomes{0};
  std::atomic<std::int64_t> step_failures{0};
  std::atomic<std::int64_t> last_sequence{0};
  std::atomic<std::uint8_t> state{static_cast<std::uint8_t>(MotionState::kIdle)};
  std::atomic<int> active_primitive{0};
  std::atomic<double> published_cap{std::numeric_limits<double>::infinity()};
  TimingWindow compute_window;
  TimingWindow latency_window;
  TimingHistogram compute_histogram;
  TimingHistogram latency_histogram;

  Impl(const ExecutiveOptions& o, SetpointSink& s)
      : options(o), sink(s), compute_window(o.timing_window), latency_window(o.timing_window) {}

  Stepper& at(int index) noexcept {
    const int loaded = static_cast<int>(steppers.size());
    return index < loaded ? *steppers[static_cast<std::size_t>(index)]
                          : *slots[static_cast<std::size_t>(index - loaded)];
  }
  Stepper& stepper() noexcept { return at(active); }
  void release_slot(int index) noexcept {
    const int slot = index - static_cast<int>(steppers.size());
    if (slot >= 0) slot_busy[static_cast<std::size_t>(slot)].store(false, std::memory_order_release);
  }

  std::int64_t deadline_of(std::int64_t tick) const noexcept { return origin_ns + tick * period_ns; }

  void report(const Command& command, Rejection rejection, MotionState before) noexcept {
    CommandOutcome outcome;
    outcome.sequence = command.sequence;
    outcome.kind = command.kind;
    outcome.rejection = rejection;
    outcome.state = before;
    outcome.requested = command.primitive;
    outcome.primitive = active;
    outcome.value = command.value;
    outcome.tick = last_tick;
    if (!outcomes.try_push(outcome)) bump(lost_outcomes);
  }

  Rejection start(const Command& command) noexcept {
    Stepper& current = stepper();
    const MotionState now = current.state();
    if (command.has_start && now != MotionState::kIdle && now != MotionState::kFinished) {
      return Rejection::kStartWhileMoving;
    }
    Stepper& next = at(command.primitive);
    if (&next != &current) {
      next.set_speed_scale(speed_scale);
      next.set_speed_cap(cap);
    }
    // From the current setpoint (position and velocity), so a switch mid-motion is continuous.
    const double* position =
        command.has_start ? command.start_position.data() : setpoint.position.data();
    const double* velocity = command.has_start ? rest.data() : setpoint.velocity.data();
    const double* goal = command.has_goal ? command.goal.data() : nullptr;
    const Rejection rejection = rejection_of(next.start(position, velocity, goal));
    if (rejection != Rejection::kNone) {
      if (command.primitive != active) release_slot(command.primitive);
      return rejection;
    }
    if (command.primitive != active) release_slot(active);
    active = command.primitive;
    return rejection;
  }

  Rejection apply(const Command& command) noexcept {
    Stepper& current = stepper();
    switch (command.kind) {
      case CommandKind::kStart: return start(command);
      case CommandKind::kSetGoal:
        if (command.primitive >= 0 && command.primitive != active) {
          return Rejection::kWrongPrimitive;
        }
        return rejection_of(current.set_goal(command.goal.data()));
      case CommandKind::kPause: return rejection_of(current.pause());
      case CommandKind::kResume: return rejection_of(current.resume());
      case CommandKind::kStop: return rejection_of(current.stop());
      case CommandKind::kSpeed: {
        const Rejection rejection = rejection_of(current.set_speed_scale(command.value));
        if (rejection == Rejection::kNone) speed_scale = command.value;
        return rejection;
      }
      case CommandKind::kSeekPhase: return rejection_of(current.seek_phase(command.value));
      case CommandKind::kSeekArcLength:
        return rejection_of(current.seek_arc_length(command.value));
    }
    return Rejection::kUnknownAction;
  }

  void drain_commands() noexcept {
    Command command;
    while (commands.try_pop(command)) {
      const MotionState before = stepper().state();
      const Rejection rejection = apply(command);
      if (rejection == Rejection::kNone) {
        accepted_sequence = command.sequence;
        last_sequence.store(command.sequence, std::memory_order_relaxed);
      }
      report(command, rejection, before);
    }
  }

  void advance() noexcept {
    if (has_dynamic_limits) {
      cap = speed_cap(options.limits, setpoint, options.stepper.period, cap);
      stepper().set_speed_cap(cap);
    }
    // A failed step holds the last position inside the stepper; the setpoint says so (idle).
    if (stepper().step(setpoint) != StepResult::kOk) bump(step_failures);
  }
};

Executive::Executive(std::vector<Primitive> primitives, const ExecutiveOptions& options,
                     SetpointSink& sink) {
  if (primitives.empty()) throw Error("executive: no primitives loaded");
  if (!(options.rate > 0.0) || !std::isfinite(options.rate) || options.rate > 1e5) {
    throw Error("executive: rate must be in (0, 100000] Hz, got " + std::to_string(options.rate));
  }
  if (options.max_catch_up_ticks < 1) throw Error("executive: max_catch_up_ticks must be >= 1");
  const int dofs = primitives.front().dofs();
  if (dofs > kMaxCommandDofs) {
    throw Error("executive: primitive '" + primitives.front().name() + "' has " +
                std::to_string(dofs) + " degrees of freedom, at most " +
                std::to_string(kMaxCommandDofs) + " are supported");
  }
  std::unordered_set<std::string> names;
  for (const Primitive& p : primitives) {
    if (p.dofs() != dofs) {
      throw Error("executive: primitive '" + p.name() + "' has " + std::to_string(p.dofs()) +
                  " degrees of freedom, '" + primitives.front().name() + "' has " +
                  std::to_string(dofs) + " (one robot: all primitives alike)");
    }
    if (!names.insert(p.name()).second) {
      throw Error("executive: two primitives are named '" + p.name() + "'");
    }
  }
  validate(options.limits, dofs, "executive");
  impl_ = std::make_unique<Impl>(options, sink);
  Impl& s = *impl_;
  s.dofs = dofs;
  s.period_ns = std::llround(1e9 / options.rate);
  s.options.stepper.period = static_cast<double>(s.period_ns) * 1e-9;
  s.has_dynamic_limits = options.limits.has_dynamics();
  s.steppers.reserve(primitives.size());
  for (Primitive& p : primitives) {
    s.steppers.push_back(std::make_unique<Stepper>(std::move(p), s.options.stepper));
  }
  Eigen::VectorXd initial = options.initial_position.size() != 0
                                ? options.initial_position
                                : s.steppers.front()->primitive().data().start;
  if (initial.size() != dofs || !initial.allFinite()) {
    throw Error("executive: initial_position needs " + std::to_string(dofs) + " finite values");
  }
  const int outside = position_violation(options.limits, initial.data());
  if (outside >= 0) {
    std::ostringstream message;
    message << "executive: the initial position [" << outside << "] = " << initial[outside]
            << " is outside the position limits [" << options.limits.position_min[outside]
            << ", " << options.limits.position_max[outside] << "]";
    throw Error(message.str());
  }
  for (auto& stepper : s.steppers) stepper->hold(initial.data());
  s.setpoint = s.steppers.front()->make_setpoint();
  s.rest = Eigen::VectorXd::Zero(dofs);
}

Executive::~Executive() = default;

int Executive::dofs() const noexcept { return impl_->dofs; }
int Executive::primitive_count() const noexcept { return static_cast<int>(impl_->steppers.size()); }
const Primitive& Executive::primitive(int index) const {
  const int loaded = static_cast<int>(impl_->steppers.size());
  if (index >= loaded && index < loaded + 2 && impl_->slots[static_cast<std::size_t>(index - loaded)]) {
    return impl_->slots[static_cast<std::size_t>(index - loaded)]->primitive();
  }
  return impl_->steppers.at(static_cast<std::size_t>(index))->primitive();
}

void Executive::abandon(int index) noexcept { impl_->release_slot(index); }

int Executive::install(Primitive primitive) {
  Impl& s = *impl_;
  if (primitive.dofs() != s.dofs) {
    throw Error("executive: primitive '" + primitive.name() + "' has " + std::to_string(primitive.dofs()) +
                " degrees of freedom, the loaded ones " + std::to_string(s.dofs));
  }
  const int loaded = static_cast<int>(s.steppers.size());
  for (int slot = 0; slot < 2; ++slot) {
    const int index = loaded + slot;
    if (s.slot_busy[static_cast<std::size_t>(slot)].load(std::memory_order_acquire)) continue;
    if (s.active_primitive.load(std::memory_order_acquire) == index) continue;
    s.slots[static_cast<std::size_t>(slot)] = std::make_unique<Stepper>(std::move(primitive), s.options.stepper);
    s.slot_busy[static_cast<std::size_t>(slot)].store(true, std::memory_order_release);
    return index;
  }
  return -1;
}
int Executive::find_primitive(std::string_view name) const noexcept {
  for (std::size_t i = 0; i < impl_->steppers.size(); ++i) {
    if (impl_->steppers[i]->primitive().name() == name) return static_cast<int>(i);
  }
  return -1;
}
std::int64_t Executive::period_ns() const noexcept { return impl_->period_ns; }
const ExecutiveOptions& Executive::options() const noexcept { return impl_->options; }
Executive::CommandQueue& Executive::commands() noexcept { return impl_->commands; }
Executive::OutcomeQueue& Executive::outcomes() noexcept { return impl_->outcomes; }

void Executive::begin(std::int64_t origin_ns, std::int64_t origin_utime) noexcept {
  Impl& s = *impl_;
  s.origin_ns = origin_ns;
  s.origin_utime = origin_utime;
  s.last_tick = 0;
  s.next_deadline = s.deadline_of(1);
}

std::int64_t Executive::tick(std::int64_t now) noexcept {
  Impl& s = *impl_;
  const std::int64_t elapsed = now - s.origin_ns;
  const std::int64_t due = elapsed < 0 ? 0 : elapsed / s.period_ns;  // the tick whose time has come
  if (due <= s.last_tick) return s.deadline_of(s.last_tick + 1);     // early: nothing to do
  const std::int64_t missed = due - s.last_tick - 1;
  if (missed > 0) {
    bump(s.deadline_misses);
    bump(s.skipped_ticks, missed);
  }
  s.drain_commands();
  const std::int64_t steps =
      std::min<std::int64_t>(due - s.last_tick, s.options.max_catch_up_ticks);
  for (std::int64_t k = 0; k < steps; ++k) s.advance();
  s.last_tick = due;

  SetpointInfo info;
  info.tick = due;
  info.utime = s.origin_utime + due * s.period_ns / 1000;
  info.primitive = s.active;
  info.sequence = s.accepted_sequence;
  s.sink.publish(s.setpoint, info);

  bump(s.ticks);
  s.published_tick.store(due, std::memory_order_relaxed);
  s.state.store(static_cast<std::uint8_t>(s.setpoint.state), std::memory_order_relaxed);
  s.active_primitive.store(s.active, std::memory_order_relaxed);
  s.published_cap.store(s.cap, std::memory_order_relaxed);
  s.next_deadline = s.deadline_of(due + 1);
  return s.next_deadline;
}

void Executive::record_timing(std::int64_t latency_ns, std::int64_t compute_ns, std::int64_t end,
                              std::int64_t next_deadline) noexcept {
  Impl& s = *impl_;
  s.latency_window.record(latency_ns);
  s.compute_window.record(compute_ns);
  s.latency_histogram.record(latency_ns);
  s.compute_histogram.record(compute_ns);
  if (end > next_deadline) bump(s.deadline_misses);
}

void Executive::run(Clock& clock, const std::atomic<bool>& stop) noexcept {
  std::int64_t deadline = impl_->next_deadline;
  while (!stop.load(std::memory_order_relaxed)) {
    clock.sleep_until(deadline);
    const std::int64_t woke = clock.now();
    const std::int64_t next = tick(woke);
    const std::int64_t done = clock.now();
    if (woke >= deadline) record_timing(woke - deadline, done - woke, done, next);
    deadline = next;
  }
}

ExecutiveCounters Executive::counters() const noexcept {
  const Impl& s = *impl_;
  ExecutiveCounters c;
  c.ticks = s.ticks.load(std::memory_order_relaxed);
  c.last_tick = s.published_tick.load(std::memory_order_relaxed);
  c.deadline_misses = s.deadline_misses.load(std::memory_order_relaxed);
  c.skipped_ticks = s.skipped_ticks.load(std::memory_order_relaxed);
  c.lost_outcomes = s.lost_outcomes.load(std::memory_order_relaxed);
  c.step_failures = s.step_failures.load(std::memory_order_relaxed);
  c.last_sequence = s.last_sequence.load(std::memory_order_relaxed);
  c.state = static_cast<MotionState>(s.state.load(std::memory_order_relaxed));
  c.primitive = s.active_primitive.load(std::memory_order_relaxed);
  c.speed_cap = s.published_cap.load(std::memory_order_relaxed);
  return c;
}

const TimingWindow& Executive::compute_window() const noexcept { return impl_->compute_window; }
const TimingWindow& Executive::latency_window() const noexcept { return impl_->latency_window; }
const TimingHistogram& Executive::compute_histogram() const noexcept {
  return impl_->compute_histogram;
}
const TimingHistogram& Executive::latency_histogram() const noexcept {
  return impl_->latency_histogram;
}

}  // namespace aldmp

#pragma once
// The executive on LCM: the setpoint publisher the tick calls (encode into a preallocated
// buffer, raw publish), the command intake of the LCM thread (decode, validate, hand over
// wait-free) and the status it publishes. Wire types: lcmtypes/*.lcm.
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <string>
#include <string_view>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "aldmp/executive.hpp"
#include "aldmp/generalize.hpp"
#include "aldmp/lcmt_phase_command.hpp"
#include "aldmp/lcmt_setpoint.hpp"
#include "aldmp/lcmt_status.hpp"
#include "aldmp/lcmt_target_command.hpp"
#include "aldmp/realtime.hpp"

namespace aldmp {

struct Channels {
  std::string setpoint = "ALDMP_SETPOINT";
  std::string status = "ALDMP_STATUS";
  std::string target = "ALDMP_TARGET";
  std::string phase = "ALDMP_PHASE";
};

// The tick's sink: fills a preallocated lcmt_setpoint, encodes it into a preallocated buffer
// and publishes the bytes with lcm_publish (the typed publish allocates).
class LcmSetpointPublisher final : public SetpointSink {
 public:
  LcmSetpointPublisher(lcm::LCM& lcm, std::string channel, std::vector<std::string> primitives,
                       int dofs);
  void publish(const Setpoint& setpoint, const SetpointInfo& info) noexcept override;
  std::int64_t failures() const noexcept { return failures_.load(std::memory_order_relaxed); }

 private:
  lcm_t* lcm_;
  std::string channel_;
  std::vector<std::string> primitives_;
  lcmt_setpoint message_;
  std::vector<std::uint8_t> buffer_;
  std::atomic<std::int64_t> failures_{0};
};

// An acknowledgement as the status carries it.
struct Ack {
  std::int64_t sequence = 0;
  bool accepted = false;
  std::int64_t tick = -1;  // -1: rejected on receipt, never reached the tick
  std::string command;     // "start curve2d", "pause", "speed 0.5", ...
  std::string reason;      // empty when accepted
};

// The LCM thread's side of the command queue. Decodes into preallocated messages and validates
// against what is fixed (names, degrees of freedom, finiteness, position limits, sequence);
// the state-dependent checks happen in the tick. A valid command costs no allocation.
class CommandIntake {
 public:
  explicit CommandIntake(Executive& executive);

  // A library to generalize from (START with a query; `name` is what `primitive` must say).
  // The generalizer must outlive the intake.
  void set_library(const Generalizer* generalizer, std::string name);

  // Raw message bytes from the command channels.
  void on_target(const void* data, std::size_t size);
  void on_phase(const void* data, std::size_t size);

  // Rejections made here since the last call, oldest first (moved out).
  std::vector<Ack> take_rejections();
  std::int64_t decode_errors() const noexcept { return decode_errors_; }
  std::int64_t last_sequence() const noexcept { return last_sequence_; }

 private:
  // `verb` and `name` say what the command was ("start" "curve2d") in a rejection.
  bool sequence_ok(std::int64_t sequence, const char* verb, std::string_view name);
  void reject(std::int64_t sequence, const char* verb, std::string_view name,
              Rejection rejection, const std::string& detail);
  void submit(const Command& command, const char* verb, std::string_view name);
  // Copies `count` values into `out`, or rejects (wrong count, non-finite, outside limits).
  bool take_vector(const Command& command, const char* verb, std::string_view name,
                   const char* field, const std::vector<double>& values, int count,
                   std::array<double, kMaxCommandDofs>& out);

  // START with a query: generalize, install; the index to start or -1 (rejected here).
  int generalized(const lcmt_target_command& m, const char* verb);

  Executive& executive_;
  const Generalizer* generalizer_ = nullptr;
  std::string library_name_;
  lcmt_target_command target_;
  lcmt_phase_command phase_;
  std::int64_t last_sequence_ = 0;
  std::int64_t decode_errors_ = 0;
  std::vector<Ack> rejections_;
};

// Subscribes the intake to the command channels, turns the tick's outcomes into
// acknowledgements and publishes lcmt_status at a fixed rate and after every acknowledgement.
// Runs on the LCM thread (allocates; never on the tick).
class ExecutiveNode {
 public:
  ExecutiveNode(lcm::LCM& lcm, Executive& executive, Channels channels, double status_rate,
                RealtimeReport realtime);
  ~ExecutiveNode();
  ExecutiveNode(const ExecutiveNode&) = delete;
  ExecutiveNode& operator=(const ExecutiveNode&) = delete;

  // Handles LCM traffic for up to timeout_ms, then collects outcomes and publishes the status
  // if one is due. Returns lcm handleTimeout's result (< 0 on an LCM error).
  int spin_once(int timeout_ms);
  void publish_status(bool shutting_down);
  lcmt_status make_status(bool shutting_down) const;
  const std::deque<Ack>& acks() const noexcept { return acks_; }
  // See CommandIntake::set_library.
  void set_library(const Generalizer* generalizer, std::string name) {
    intake_.set_library(generalizer, std::move(name));
  }

  static constexpr std::size_t kAcksKept = 8;

 private:
  void collect();
  void remember(Ack ack);

  lcm::LCM& lcm_;
  Executive& executive_;
  Channels channels_;
  RealtimeReport realtime_;
  CommandIntake intake_;
  std::chrono::steady_clock::duration status_period_;
  std::chrono::steady_clock::time_point next_status_;
  std::deque<Ack> acks_;
  std::int64_t accepted_ = 0;
  std::int64_t rejected_ = 0;
  bool ack_pending_ = false;
  std::vector<lcm::Subscription*> subscriptions_;
};

// "start curve2d", "speed 0.5", ... for an outcome of the tick.
std::string describe(const CommandOutcome& outcome, const Executive& executive);

}  // namespace aldmp

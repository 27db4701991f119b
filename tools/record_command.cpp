// aldmp record: a demonstration taught by hand, live from a robot driver's statuses over LCM
// (docs/cli.md, "Teach and repeat"). Waits for the first movement, records until the arm is at
// rest again (the rest rule of teach.hpp, as `aldmp fit` cuts a log), writes the CSV the fit
// reads, atomically: nothing on an error, a timeout or a signal before the rest.
#include <chrono>
#include <csignal>
#include <iostream>
#include <optional>
#include <string>

#include <lcm/lcm-cpp.hpp>

#include "aldmp/error.hpp"
#include "aldmp/executive/lcm_url.hpp"
#include "aldmp/primitive_io.hpp"
#include "aldmp/wire_names.hpp"
#include "cli_common.hpp"
#include "teach.hpp"

namespace aldmp::cli {
namespace {

using Clock = std::chrono::steady_clock;

volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void on_interrupt(int signal) { g_interrupted = signal; }

const CommandSpec& record_spec() {
  static const CommandSpec spec{
      "record",
      "--driver iiwa|panda|aldmp -o DEMO.csv [--channel C] [--lcm-url URL] [--timeout S]",
      "record a demonstration taught by hand from the robot driver's status",
      "Subscribes to the driver's status (iiwa: drake.lcmt_iiwa_status on IIWA_STATUS, panda:\n"
      "drake.lcmt_panda_status on PANDA_STATUS, aldmp: lcmt_robot_state on ALDMP_ROBOT_STATE),\n"
      "waits for the first movement, records until the arm has rested --rest seconds, and\n"
      "writes DEMO.csv (t,joint1..N: time from the first sample kept, measured positions) cut\n"
      "as `aldmp fit` cuts a log: from the first movement to the final rest, 0.1 s of rest\n"
      "kept at both ends. Written atomically, and only then: Ctrl-C, SIGTERM or --timeout\n"
      "before the rest leave no file (exit 1).",
      {
          {"--driver", "", "iiwa|panda|aldmp", "the driver's protocol (required)"},
          {"--output", "-o", "DEMO.csv", "output file (required)"},
          {"--channel", "-c", "C", "the status channel (default: the driver's)"},
          {"--timeout", "", "S", "give up if the arm has not moved within S s (default 60)"},
          {"--rest", "", "S",
           "at rest this long after the motion ends the recording (default 0.5)"},
          {"--lcm-url", "", "URL", "LCM URL (default: LCM's own, env LCM_DEFAULT_URL)"},
          {"--quiet", "-q", "", "print nothing on stdout"},
      },
      0,
      0};
  return spec;
}

struct Recorder {
  std::optional<StatusRecording> recording;
  std::string error;  // the first message that did not decode (handlers must not throw)
  long messages = 0;

  void on_message(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    if (!error.empty()) return;
    ++messages;
    try {
      recording->add(static_cast<const std::uint8_t*>(buffer->data), buffer->data_size,
                     "channel " + channel + ", message " + std::to_string(messages));
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
};

std::string demonstration_csv(const Demonstration& demo) {
  std::string text = "# recorded by aldmp record from " + demo.source + "\nt";
  for (const auto& name : demo.names) text += "," + name;
  text += "\n";
  for (int k = 0; k < demo.samples(); ++k) {
    append_number(text, demo.time[k]);
    for (int j = 0; j < demo.dofs(); ++j) {
      text += ",";
      append_number(text, demo.positions(k, j));
    }
    text += "\n";
  }
  return text;
}

struct Wanted {
  StatusType type;
  std::string channel;
};

Wanted wanted_from(const Arguments& args) {
  const auto driver = args.text("--driver");
  if (!driver) throw UsageError("give --driver iiwa|panda|aldmp");
  Wanted wanted{StatusType::kIiwa, "IIWA_STATUS"};
  if (*driver == "panda") {
    wanted = {StatusType::kPanda, "PANDA_STATUS"};
  } else if (*driver == "aldmp") {
    wanted = {StatusType::kRobotState, std::string(wire::kRobotStateChannel)};
  } else if (*driver != "iiwa") {
    throw UsageError("option --driver: '" + *driver + "' is not iiwa, panda or aldmp");
  }
  if (const auto channel = args.text("--channel")) wanted.channel = *channel;
  return wanted;
}

// Handles LCM until the arm came to rest after moving; throws on an error, a timeout, a signal.
void record_until_rest(lcm::LCM& lcm, Recorder& recorder, double timeout, double rest, bool quiet) {
  const auto start = Clock::now();
  auto next_check = start;
  bool moving = false;
  const std::string channel = recorder.recording->channel();
  while (true) {
    const int handled = lcm.handleTimeout(50);  // a signal ends the wait early
    if (g_interrupted != 0) {
      throw Error(
          std::string(g_interrupted == SIGINT ? "interrupted (SIGINT)" : "terminated (SIGTERM)") +
          " before the arm came to rest: nothing written");
    }
    if (handled < 0) throw Error("LCM failed while waiting for statuses");
    if (!recorder.error.empty()) throw Error(recorder.error + ": nothing written");
    const auto now = Clock::now();
    if (now < next_check) continue;
    next_check = now + std::chrono::milliseconds(100);
    const Demonstration demo = recorder.recording->demonstration(channel);
    if (!moving && find_motion(demo)) {
      moving = true;
      if (!quiet) std::cerr << "aldmp record: moving; recording until the arm rests\n";
    }
    if (moving && came_to_rest(demo, rest)) return;
    const double waited = std::chrono::duration<double>(now - start).count();
    if (!moving && waited > timeout) {
      throw Error("channel " + channel + ": " + std::to_string(recorder.recording->samples()) +
                  " statuses and no movement within --timeout " + short_number(timeout) +
                  " s: nothing written");
    }
  }
}

}  // namespace

int aldmp_record_main(int argc, char** argv) {
  const CommandSpec& spec = record_spec();
  const Arguments args = Arguments::parse(spec, argc, argv);
  if (args.help()) {
    std::cout << help_text(spec);
    return 0;
  }
  const Wanted wanted = wanted_from(args);
  const auto output = args.text("--output");
  if (!output) throw UsageError("no output: give -o DEMO.csv");
  const double timeout = args.bounded("--timeout", 0.001, bounds::kMaxTime).value_or(60.0);
  const double rest = args.bounded("--rest", 0.05, 60.0).value_or(0.5);
  const bool quiet = args.has("--quiet");
  const std::string url = args.text("--lcm-url").value_or("");
  lcm::LCM lcm(url);
  if (!lcm.good()) throw Error(lcm_open_failure(url));
  Recorder recorder;
  recorder.recording.emplace(wanted.type, wanted.channel);
  lcm.subscribeFunction(
      wanted.channel,
      +[](const lcm::ReceiveBuffer* buffer, const std::string& name, Recorder* r) {
        r->on_message(buffer, name);
      },
      &recorder);
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  if (!quiet) {
    std::cerr << "aldmp record: waiting for the first movement on " << wanted.channel << " ("
              << type_name(wanted.type) << ")\n";
  }
  record_until_rest(lcm, recorder, timeout, rest, quiet);
  const StatusRecording& recording = *recorder.recording;
  const Demonstration all = recording.demonstration("channel " + wanted.channel);
  const MotionCut motion = *find_motion(all);
  write_file_atomically(*output, demonstration_csv(cut(all, motion.begin, motion.end)));
  if (!quiet) {
    std::cout << "channel " << wanted.channel << " (" << type_name(wanted.type) << ") -> "
              << *output << ": " << recording.samples() << " statuses, "
              << seconds_text(recording.duration()) << " s; motion "
              << seconds_text(all.time[motion.first_moving]) << "-"
              << seconds_text(all.time[motion.last_moving]) << " s, kept "
              << seconds_text(all.time[motion.begin]) << "-" << seconds_text(all.time[motion.end])
              << " s: " << motion.end - motion.begin + 1 << " samples, " << recording.dofs()
              << " joints\n";
  }
  return 0;
}

}  // namespace aldmp::cli

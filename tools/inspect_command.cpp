// aldmp inspect: validate a primitive file and summarize it.
#include <iostream>

#include "aldmp/envelope.hpp"
#include "aldmp/error.hpp"
#include "aldmp/pose_io.hpp"
#include "aldmp/primitive_io.hpp"
#include "cli_common.hpp"
#include "commands.hpp"
#include "pose_commands.hpp"

namespace aldmp::cli {

const CommandSpec& inspect_command() {
  static const CommandSpec spec = [] {
    CommandSpec c;
    c.name = "inspect";
    c.synopsis = "PRIM.yaml";
    c.summary =
        "Validate a primitive file and its motion envelope, print a summary; exit 1 with the "
        "reason if invalid or implausible.";
    c.min_positional = 1;
    c.max_positional = 1;
    return c;
  }();
  return spec;
}

int run_inspect(const Arguments& args) {
  const std::string& input = args.positional().front();
  AnyPrimitive loaded = load_any_primitive(input);
  if (const auto* pose = std::get_if<PosePrimitive>(&loaded)) return inspect_pose(*pose, input);
  const Primitive primitive = std::get<Primitive>(std::move(loaded));
  // Before printing anything: an implausible primitive is an error like an invalid file.
  MotionEnvelope envelope;
  try {
    envelope = motion_envelope(primitive);
  } catch (const Error& e) {
    throw Error(input + ": " + e.what());
  }
  check_plausible(primitive, envelope, input);
  const PrimitiveData& d = primitive.data();
  std::string weight_norms;
  for (int j = 0; j < primitive.dofs(); ++j) {
    if (j > 0) weight_norms += ", ";
    weight_norms += short_number(d.weights.row(j).norm());
  }
  std::cout << "file:      " << input << " (valid)\n"
            << "name:      " << d.name << "\n"
            << "kind:      " << to_string(d.kind) << "\n"
            << "dofs:      " << primitive.dofs() << "\n"
            << "basis:     N = " << primitive.basis_count() << "\n"
            << "gains:     alpha_z = " << short_number(d.gains.alpha_z)
            << ", beta_z = " << short_number(d.gains.beta_z)
            << ", alpha_x = " << short_number(d.gains.alpha_x) << "\n"
            << "scaling:   " << to_string(d.scaling) << "\n"
            << "duration:  T = " << short_number(d.duration) << " s\n";
  if (d.kind == Kind::kAlDmp) {
    std::cout << "length:    L = " << short_number(d.length) << " (metric "
              << join_numbers(d.metric) << ")\n"
              << "speed:     v_ref = " << short_number(d.speed_reference)
              << ", |v^s| = " << short_number(d.speed_weights.norm())
              << ", |v^a| = " << short_number(d.accel_weights.norm())
              << (d.timing == Timing::kTimePhase
                      ? ", timing basis N_t = " + std::to_string(d.speed_weights.size())
                      : std::string())
              << "\n";
  }
  std::cout << "start:     " << join_numbers(d.start) << "\n"
            << "goal:      " << join_numbers(d.goal) << "\n"
            << "|w| per dof: " << weight_norms << "\n";
  // The envelope of its own rollout at speed scale 1 (src/envelope.cpp: the bounds it passed).
  std::cout << "envelope:  rollout at speed 1, path completed at t = "
            << short_number(envelope.duration) << " s\n";
  for (int j = 0; j < primitive.dofs(); ++j) {
    std::cout << "  dof " << j << ": position [" << short_number(envelope.position_min[j]) << ", "
              << short_number(envelope.position_max[j]) << "], peak |v| "
              << short_number(envelope.velocity_peak[j]) << " /s, peak |a| "
              << short_number(envelope.acceleration_peak[j]) << " /s^2\n";
  }
  return 0;
}

}  // namespace aldmp::cli

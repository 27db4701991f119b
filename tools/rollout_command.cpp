// aldmp rollout: execute a primitive offline with the daemon's Stepper and write the setpoints.
#include <iostream>

#include "aldmp/quaternion.hpp"

#include "aldmp/pose_io.hpp"
#include "aldmp/primitive_io.hpp"
#include "aldmp/rollout.hpp"
#include "cli_common.hpp"
#include "commands.hpp"
#include "pose_commands.hpp"

namespace aldmp::cli {

const CommandSpec& rollout_command() {
  static const CommandSpec spec = [] {
    CommandSpec c;
    c.name = "rollout";
    c.synopsis = "PRIM.yaml -o OUT.csv [options]";
    c.summary = "Execute a primitive with the real-time Stepper and write its setpoints as CSV.";
    c.details =
        "Columns: t,phase,s,sdot,pos_1..pos_d,vel_1..vel_d,acc_1..acc_d, one row per control\n"
        "period from t = 0 (the start, at rest) until the motion finished at the goal. A pose\n"
        "primitive: t,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,ax,ay,az,awx,awy,awz,phase,s,sdot\n"
        "(angular velocity w and acceleration aw in the world frame; --start, --goal 7 values).";
    c.options = {{"--output", "-o", "OUT.csv", "output file (required)"},
                 {"--quiet", "-q", "", "print nothing on stdout"}};
    append(c.options, rollout_option_specs());
    c.min_positional = 1;
    c.max_positional = 1;
    return c;
  }();
  return spec;
}

int run_rollout(const Arguments& args) {
  const auto output = args.text("--output");
  if (!output) throw UsageError("no output: give -o OUT.csv");
  // Usage errors first (rollout_options() checks every option; a pose's 7-value --start and
  // --goal pass it and are read again as poses).
  const RolloutOptions options = rollout_options(args);
  const std::string& input = args.positional().front();
  AnyPrimitive loaded = load_any_primitive(input);
  if (const auto* pose = std::get_if<PosePrimitive>(&loaded)) {
    const PoseRolloutOptions pose_options = pose_rollout_options(args);
    const PoseRollout run = checked_pose_rollout(*pose, pose_options, input);
    write_file_atomically(*output, pose_trajectory_csv(run));
    if (!args.has("--quiet")) {
      const Pose goal = pose_options.goal.value_or(pose->data().goal);
      std::cout << input << " -> " << *output << ": " << run.samples() << " samples at "
                << short_number(1.0 / pose_options.stepper.stepper.period) << " Hz, "
                << (run.finished ? "finished" : "not finished")
                << " at t = " << short_number(run.time[run.samples() - 1])
                << " s, path end at t = " << short_number(run.path_end_time)
                << " s, final |p - g| = "
                << short_number(
                       (run.position.row(run.samples() - 1).transpose() - goal.position).norm())
                << ", angle to the goal "
                << short_number(angle_between(run.orientation.back(), goal.orientation))
                << " rad\n";
    }
    return 0;
  }
  const Primitive primitive = std::get<Primitive>(std::move(loaded));
  check_rollout_dofs(options, primitive);
  const Trajectory trajectory = checked_rollout(primitive, options, input);
  write_file_atomically(*output, trajectory_csv(trajectory));
  if ((options.goal.size() != 0 || options.start.size() != 0) &&
      trajectory.scaling_note != ScalingNote::kExact) {
    std::cerr << "warning: " << input << ": " << scaling_fallback_message(trajectory.scaling_note)
              << "\n";
  }
  if (!args.has("--quiet")) {
    const Eigen::VectorXd goal = options.goal.size() ? options.goal : primitive.data().goal;
    const Eigen::VectorXd last = trajectory.position.row(trajectory.samples() - 1).transpose();
    std::cout << input << " -> " << *output << ": " << trajectory.samples() << " samples at "
              << short_number(1.0 / options.stepper.period) << " Hz, "
              << (trajectory.finished ? "finished" : "not finished")
              << " at t = " << short_number(trajectory.time[trajectory.samples() - 1])
              << " s, path end at t = " << short_number(trajectory.path_end_time)
              << " s, final |y - g| = " << short_number((last - goal).norm()) << "\n";
  }
  return 0;
}

}  // namespace aldmp::cli

#pragma once
// The shell tool's pose support (issue 15): pose CSVs and pose primitive files in fit, inspect,
// rollout and plot (docs/cli.md, "Poses").
#include <string>

#include "aldmp/pose.hpp"
#include "aldmp/pose_rollout.hpp"
#include "cli_args.hpp"

namespace aldmp::cli {

// True if the CSV's header row has all of t, x, y, z, qw, qx, qy, qz (how `aldmp fit` detects
// a pose recording without --pose).
bool has_pose_columns(const std::string& path);

// The pose demonstration of a CSV as `--columns` (8 names, time first) and `--time-scale` say.
PoseDemonstration read_pose_input(const std::string& path, const Arguments& args);

// --rate, --start, --goal (7 values x,y,z,qw,qx,qy,qz), --speed-scale, --integrator, --max-time.
PoseRolloutOptions pose_rollout_options(const Arguments& args);
// The rollout, refused like checked_rollout() (the chart primitive's plausibility; any value
// not finite after it), naming `input`.
PoseRollout checked_pose_rollout(const PosePrimitive& primitive, const PoseRolloutOptions& options,
                                 const std::string& input);

// "t,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,ax,ay,az,awx,awy,awz,phase,s,sdot", one row per sample.
std::string pose_trajectory_csv(const PoseRollout& run);
// "t,x,y,z,qw,qx,qy,qz" of a demonstration.
std::string pose_demonstration_csv(const PoseDemonstration& demo);

// The summary of `aldmp inspect` for a pose primitive file.
int inspect_pose(const PosePrimitive& primitive, const std::string& input);

}  // namespace aldmp::cli

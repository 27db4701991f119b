// The words of the wire (aldmp/wire_names.hpp) against the numbers of lcmtypes/*.lcm and the
// library's and the executive's names: one table, read by all.
#include <cstddef>
#include <string>

#include <gtest/gtest.h>

#include "aldmp/executive/command.hpp"
#include "aldmp/executive/executive_node.hpp"
#include "aldmp/lcmt_phase_command.hpp"
#include "aldmp/lcmt_pose_target.hpp"
#include "aldmp/lcmt_setpoint.hpp"
#include "aldmp/lcmt_target_command.hpp"
#include "aldmp/stepper.hpp"
#include "aldmp/wire_names.hpp"

namespace aldmp::test {
namespace {

TEST(WireNames, StatesAreNamedByTheirWireNumber) {
  EXPECT_EQ(wire::state_name(+lcmt_setpoint::IDLE), "idle");
  EXPECT_EQ(wire::state_name(+lcmt_setpoint::RUNNING), "running");
  EXPECT_EQ(wire::state_name(+lcmt_setpoint::PAUSED), "paused");
  EXPECT_EQ(wire::state_name(+lcmt_setpoint::SETTLING), "settling");
  EXPECT_EQ(wire::state_name(+lcmt_setpoint::FINISHED), "finished");
  EXPECT_EQ(wire::state_name(+lcmt_setpoint::STOPPING), "stopping");
  EXPECT_EQ(wire::state_name(+lcmt_setpoint::APPROACHING), "approaching");
  EXPECT_EQ(wire::state_name(+lcmt_setpoint::WAITING), "waiting for the robot");
  EXPECT_EQ(wire::kWaitingState, +lcmt_setpoint::WAITING);
  EXPECT_EQ(wire::kStateNames.size(), static_cast<std::size_t>(lcmt_setpoint::WAITING) + 1);
  EXPECT_EQ(wire::state_name(-1), "unknown");
  EXPECT_EQ(wire::state_name(8), "unknown");
}

TEST(WireNames, TheLibraryNamesEachMotionStateFromTheTable) {
  for (int state = 0; state <= static_cast<int>(MotionState::kApproaching); ++state) {
    EXPECT_EQ(std::string(to_string(static_cast<MotionState>(state))), wire::state_name(state))
        << state;
  }
}

TEST(WireNames, ActionsAreNamedByTheirWireNumber) {
  EXPECT_EQ(wire::index_of(wire::kTargetActions, "start"), +lcmt_target_command::START);
  EXPECT_EQ(wire::index_of(wire::kTargetActions, "goal"), +lcmt_target_command::SET_GOAL);
  EXPECT_EQ(+lcmt_pose_target::START, +lcmt_target_command::START);
  EXPECT_EQ(+lcmt_pose_target::SET_GOAL, +lcmt_target_command::SET_GOAL);
  EXPECT_EQ(wire::index_of(wire::kPhaseActions, "pause"), +lcmt_phase_command::PAUSE);
  EXPECT_EQ(wire::index_of(wire::kPhaseActions, "resume"), +lcmt_phase_command::RESUME);
  EXPECT_EQ(wire::index_of(wire::kPhaseActions, "stop"), +lcmt_phase_command::STOP);
  EXPECT_EQ(wire::index_of(wire::kPhaseActions, "speed"), +lcmt_phase_command::SPEED);
  EXPECT_EQ(wire::index_of(wire::kPhaseActions, "seek"), +lcmt_phase_command::SEEK_PHASE);
  EXPECT_EQ(wire::index_of(wire::kPhaseActions, "seek_arc_length"),
            +lcmt_phase_command::SEEK_ARC_LENGTH);
  EXPECT_EQ(wire::index_of(wire::kPhaseActions, "heartbeat"), +lcmt_phase_command::HEARTBEAT);
  EXPECT_EQ(wire::index_of(wire::kPhaseActions, ""), -1);
  EXPECT_EQ(wire::index_of(wire::kPhaseActions, "jump"), -1);
  EXPECT_EQ(wire::name_of(wire::kPhaseActions, 0), "unknown");
}

TEST(WireNames, TheExecutiveNamesEachCommandKindFromTheTable) {
  for (int kind = 0; kind <= static_cast<int>(CommandKind::kSeekArcLength); ++kind) {
    EXPECT_EQ(std::string(to_string(static_cast<CommandKind>(kind))),
              wire::name_of(wire::kCommandNames, kind))
        << kind;
  }
}

TEST(WireNames, TheDaemonsDefaultChannelsAreTheTables) {
  const Channels channels;
  EXPECT_EQ(channels.setpoint, wire::kSetpointChannel);
  EXPECT_EQ(channels.status, wire::kStatusChannel);
  EXPECT_EQ(channels.target, wire::kTargetChannel);
  EXPECT_EQ(channels.phase, wire::kPhaseChannel);
  EXPECT_EQ(channels.robot_state, wire::kRobotStateChannel);
  EXPECT_EQ(channels.pose_setpoint, wire::kPoseSetpointChannel);
  EXPECT_EQ(channels.pose_target, wire::kPoseTargetChannel);
  EXPECT_EQ(channels.setpoint, "ALDMP_SETPOINT");
}

}  // namespace
}  // namespace aldmp::test

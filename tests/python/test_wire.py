"""aldmp._core.wire, the wire words of aldmp/wire_names.hpp, against the lcm-gen constants of
lcmtypes/*.lcm and the client's channels: one table for the daemon, the CLI and Python."""
import aldmp
from aldmp._core import wire
from aldmp.lcmt_phase_command import lcmt_phase_command
from aldmp.lcmt_pose_target import lcmt_pose_target
from aldmp.lcmt_setpoint import lcmt_setpoint
from aldmp.lcmt_target_command import lcmt_target_command


def test_state_names_are_indexed_by_the_wire_numbers():
    names = wire.STATE_NAMES
    assert names[lcmt_setpoint.IDLE] == "idle"
    assert names[lcmt_setpoint.RUNNING] == "running"
    assert names[lcmt_setpoint.PAUSED] == "paused"
    assert names[lcmt_setpoint.SETTLING] == "settling"
    assert names[lcmt_setpoint.FINISHED] == "finished"
    assert names[lcmt_setpoint.STOPPING] == "stopping"
    assert names[lcmt_setpoint.APPROACHING] == "approaching"
    assert names[lcmt_setpoint.WAITING] == "waiting for the robot"
    assert len(names) == lcmt_setpoint.WAITING + 1


def test_actions_are_indexed_by_the_wire_numbers():
    for message in (lcmt_target_command, lcmt_pose_target):
        assert wire.TARGET_ACTIONS[message.START] == "start"
        assert wire.TARGET_ACTIONS[message.SET_GOAL] == "goal"
    phase = wire.PHASE_ACTIONS
    assert (phase[lcmt_phase_command.PAUSE], phase[lcmt_phase_command.RESUME],
            phase[lcmt_phase_command.STOP], phase[lcmt_phase_command.SPEED],
            phase[lcmt_phase_command.SEEK_PHASE], phase[lcmt_phase_command.SEEK_ARC_LENGTH],
            phase[lcmt_phase_command.HEARTBEAT]) == (
        "pause", "resume", "stop", "speed", "seek", "seek_arc_length", "heartbeat")


def test_the_client_uses_the_channels_of_the_table_behind_its_prefix():
    client = aldmp.Client("memq://", channel_prefix="R1_")
    try:
        assert client.channels["status"] == "R1_" + wire.CHANNELS["status"] == "R1_ALDMP_STATUS"
        for name in ("target", "phase", "setpoint", "pose_target", "pose_setpoint"):
            assert client.channels[name] == "R1_" + wire.CHANNELS[name]
    finally:
        client.close()

"""The two drivers' rules: which commands they take, refuse or drop, and what their statuses
hold (docs/sim_arm.md, "The protocol"). Learnt from drake-iiwa-driver
(kuka-driver/kuka_driver.cc) and drake-franka-driver (franka-driver/franka_driver.cc); no code
of theirs is used.

A driver sees the arm only through `arm.Arm` and the clock through the arguments it is given;
nothing here does input or output, so the rules can be read (and tested) on their own.
Protocol violations the real drivers throw on raise ProtocolError; the program ends with it.
"""
import math
import sys
from collections import deque

import numpy as np

from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_panda_command, lcmt_panda_status

from arm import NUM_JOINTS

NAN = float("nan")


class ProtocolError(RuntimeError):
    """A command the real driver would throw on (it ends the driver)."""


class IiwaDriver:
    """drake-iiwa-driver in position mode over FRI.

    - A command within the start-up guard (seconds after the first status; before the first
      status too) ends the driver: a controller left running from a previous run.
    - A command with utime -1 means "no command": the arm is commanded the position it had when
      commanding began (here: the pose it started in), as the real driver does.
    - Commands are clamped to the joint limits less 1 degree, as the real driver does.
    - num_torques is ignored (position mode). A command with fewer than 7 positions ends the
      driver (the real one asserts on it).
    - The status utime is -1 until the host/robot clock synchronization has had `sync_samples`
      statuses (the first sync_samples - 1 are -1), then host microseconds.
    - With an external torque limit (the real driver's --ext_trq_limit, 60 Nm there by
      default; here off unless asked for), an external torque beyond it on a joint, scaled per
      joint as the real driver scales it, ends the driver: "unsafe state".
    """

    status_channel = "IIWA_STATUS"
    command_channel = "IIWA_COMMAND"
    command_type = lcmt_iiwa_command
    default_period = 0.005
    margin = math.radians(1.0)  # the real driver's joint limit safety margin
    external_torque_scale = np.array([1, 1, 1, 0.5, 0.2, 0.2, 0.1])  # the real driver's

    def __init__(self, arm, start_guard, sync_samples, external_torque_limit=None):
        self.arm = arm
        self.start_guard = start_guard
        self.sync_samples = sync_samples
        self.external_torque_limit = (None if external_torque_limit is None
                                      else external_torque_limit * self.external_torque_scale)
        self.position_at_start = arm.position()  # "joint position when command entered"
        self.commanded = self.position_at_start.copy()
        self.statuses = 0
        self.first_status_time = None  # monotonic seconds
        self.first_command_time = None  # the first command that commanded motion
        self.latest = None

    def on_command(self, data, now):
        """A message on the command channel at monotonic time `now` [s]."""
        command = lcmt_iiwa_command.decode(data)
        since = None if self.first_status_time is None else now - self.first_status_time
        if since is None or since < self.start_guard:
            when = "before the first status" if since is None else \
                f"{since:.3f} s after the first status"
            raise ProtocolError(
                f"a command on {self.command_channel} {when}, within the start-up guard "
                f"(--start-guard {self.start_guard:g} s): aborting, as drake-iiwa-driver does "
                "(a controller left running from before?)")
        if command.utime != -1 and command.num_joints < NUM_JOINTS:
            raise ProtocolError(f"a command on {self.command_channel} with num_joints "
                                f"{command.num_joints}, fewer than the arm's {NUM_JOINTS}")
        self.latest = command

    def apply_command(self, now, host_utime):
        """The command for the next period: the arm's controller target."""
        if self.latest is None or self.latest.utime == -1:
            self.commanded = self.position_at_start.copy()
        else:
            position = np.array(self.latest.joint_position[:NUM_JOINTS], dtype=float)
            self.commanded = np.clip(position, self.arm.lower + self.margin,
                                     self.arm.upper - self.margin)
            if self.first_command_time is None:
                self.first_command_time = now
        self.arm.target = self.commanded

    stamps_at_publication = False  # utime: the instant the state is of, on the period's grid

    def count_tick(self, missed):
        pass  # the iiwa's status has no success rate

    def status(self, now, host_utime):
        """The status of the arm as it is, measured at monotonic `now`, host time `host_utime`."""
        if self.first_status_time is None:
            self.first_status_time = now
        if self.external_torque_limit is not None:
            beyond = np.flatnonzero(np.abs(self.arm.external) > self.external_torque_limit)
            if beyond.size:
                j = beyond[0]
                raise ProtocolError(
                    f"unsafe state: external torque {self.arm.external[j]:.1f} Nm on joint "
                    f"{j + 1}, beyond its limit {self.external_torque_limit[j]:g} Nm "
                    "(--ext-torque-limit): stopping, as drake-iiwa-driver does")
        self.statuses += 1
        message = lcmt_iiwa_status()
        message.utime = host_utime if self.statuses >= self.sync_samples else -1
        message.num_joints = NUM_JOINTS
        message.joint_position_measured = list(self.arm.position())
        message.joint_velocity_estimated = list(self.arm.velocity())
        message.joint_position_commanded = list(self.commanded)
        # KUKA's interpolator is not simulated: NaN, as the real driver sends in monitoring.
        message.joint_position_ipo = [NAN] * NUM_JOINTS
        # The message's conventions: the measured and commanded torques are negative w.r.t.
        # Drake's (manipulation/README), the external torque is not.
        message.joint_torque_measured = list(-self.arm.torque)
        message.joint_torque_commanded = list(-self.arm.torque)
        message.joint_torque_external = list(self.arm.external)
        return message


class PandaDriver:
    """drake-franka-driver with --control_mode=position (libfranka joint position control).

    At every control tick the latest command is checked, in the real driver's order:
    control_mode_expected must be CONTROL_MODE_POSITION and num_joint_velocity and
    num_joint_torque 0 (else the driver ends); a command whose utime is more than `expire`
    seconds from the host clock is dropped and the last position commanded kept; then
    num_joint_position must be 7 (else the driver ends).
    """

    status_channel = "PANDA_STATUS"
    command_channel = "PANDA_COMMAND"
    command_type = lcmt_panda_command
    default_period = 0.001

    def __init__(self, arm, expire, period):
        self.arm = arm
        self.expire_us = expire * 1e6
        self.period = period
        self.desired = arm.position()  # q_cmd_latest: the measured pose until a command
        self.desired_velocity = np.zeros(NUM_JOINTS)
        self.desired_acceleration = np.zeros(NUM_JOINTS)
        self.latest = None
        self.first_command_time = None
        self.dropped = 0
        self.ticks = deque(maxlen=100)  # 1 per period the robot got a command in time, else 0

    def on_command(self, data, now):
        self.latest = lcmt_panda_command.decode(data)

    def _check(self, command, host_utime):
        if command.control_mode_expected != lcmt_panda_status.CONTROL_MODE_POSITION:
            raise ProtocolError(
                f"a command on {self.command_channel} with control_mode_expected "
                f"{command.control_mode_expected}; this driver runs in position mode "
                f"(CONTROL_MODE_POSITION = {lcmt_panda_status.CONTROL_MODE_POSITION})")
        if command.num_joint_velocity != 0 or command.num_joint_torque != 0:
            raise ProtocolError(
                f"a position command on {self.command_channel} with num_joint_velocity "
                f"{command.num_joint_velocity} and num_joint_torque {command.num_joint_torque}"
                "; both must be 0")
        if abs(host_utime - command.utime) > self.expire_us:
            return False
        if command.num_joint_position != NUM_JOINTS:
            raise ProtocolError(
                f"a command on {self.command_channel} with num_joint_position "
                f"{command.num_joint_position}; the arm has {NUM_JOINTS} joints")
        return True

    def apply_command(self, now, host_utime):
        previous = self.desired
        previous_velocity = self.desired_velocity
        if self.latest is not None:
            if self._check(self.latest, host_utime):
                self.desired = np.array(self.latest.joint_position, dtype=float)
                if self.first_command_time is None:
                    self.first_command_time = now
            else:
                self.dropped += 1
                if self.dropped == 1 or self.dropped % 1000 == 0:
                    age = (host_utime - self.latest.utime) / 1e6
                    print(f"aldmp_sim_arm: a command {age:+.3f} s old, beyond --expire "
                          f"{self.expire_us / 1e6:g} s: dropped, the last position kept "
                          f"({self.dropped} so far)", file=sys.stderr)
                self.latest = None
        self.desired_velocity = (self.desired - previous) / self.period
        self.desired_acceleration = (self.desired_velocity - previous_velocity) / self.period
        self.arm.target = self.desired

    stamps_at_publication = True  # utime: the host clock when the status is sent

    def count_tick(self, missed):
        """The success rate: the share of the last 100 periods the robot ran in time (this one
        did, the `missed` ones before it did not)."""
        for _ in range(min(missed, self.ticks.maxlen)):
            self.ticks.append(0)
        self.ticks.append(1)

    def status(self, now, host_utime):
        message = lcmt_panda_status()
        message.utime = host_utime
        message.num_joints = NUM_JOINTS
        message.joint_position = list(self.arm.position())
        message.joint_position_desired = list(self.desired)
        message.joint_velocity = list(self.arm.velocity())
        message.joint_velocity_desired = list(self.desired_velocity)
        message.joint_acceleration_desired = list(self.desired_acceleration)
        # tau_J (the message's convention is Drake's) and tau_J_d, which libfranka gives
        # without gravity; tau_ext_hat_filtered is negative w.r.t. Drake's conventions.
        message.joint_torque = list(self.arm.torque)
        message.joint_torque_desired = list(self.arm.torque - self.arm.gravity)
        message.joint_torque_external = list(-self.arm.external)
        message.control_command_success_rate = (sum(self.ticks) / len(self.ticks)
                                                if self.ticks else 1.0)
        message.robot_mode = (lcmt_panda_status.kMove if self.first_command_time is not None
                              else lcmt_panda_status.kIdle)
        # franka::RobotState.time.toMSec() * 1000: the robot's own clock, in whole ms
        message.robot_utime = int(round(self.arm.time * 1e3)) * 1000
        message.control_mode = lcmt_panda_status.CONTROL_MODE_POSITION
        return message

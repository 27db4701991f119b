"""aldmp.Client: commands to a running aldmpd over LCM, and its setpoints and statuses.

The wire contract is lcmtypes/*.lcm (docs/daemon.md): commands on ALDMP_TARGET
(lcmt_target_command: start, set goal) and ALDMP_PHASE (lcmt_phase_command: pause, resume,
stop, speed, seek, heartbeat) carry this client's sender id (63 random bits) and a sequence
number that increases with every command; aldmpd acknowledges each in the lcmt_ack list of
its next lcmt_status on ALDMP_STATUS, and the client waits for that ack (as `aldmp send`
does). The types are those of lcm-gen --python, built into this package.

With a key (auth_key_file=FILE, or the file env ALDMP_AUTH_KEY_FILE names; made by `aldmp
keygen`, mode 0600) every command, heartbeats included, is signed: HMAC-SHA-256 (the standard
library's hmac) with the file's first key over the encoded message, for the daemon's session as
its latest status names it (docs/daemon.md, "Authenticated commands").

In pose mode (aldmpd with pose primitives) the setpoints are lcmt_pose_setpoint on
ALDMP_POSE_SETPOINT (pose_setpoints()) and start/goal go as lcmt_pose_target on
ALDMP_POSE_TARGET (start_pose(), set_pose_goal()); the phase commands are the same.
"""
import collections
import hashlib
import hmac
import os
import stat
import struct
import time

import lcm

from ._core import wire as _wire
from .lcmt_phase_command import lcmt_phase_command
from .lcmt_pose_setpoint import lcmt_pose_setpoint
from .lcmt_pose_target import lcmt_pose_target
from .lcmt_setpoint import lcmt_setpoint
from .lcmt_status import lcmt_status
from .lcmt_target_command import lcmt_target_command

# Messages kept for setpoints() and statuses() between reads (the oldest are dropped beyond).
QUEUE_LENGTH = 10000
# Messages LCM holds per subscription until handled (1 s of setpoints at 1 kHz).
LCM_QUEUE_CAPACITY = 1000


def _random_sender():
    sender = int.from_bytes(os.urandom(8), "little") >> 1
    return sender or 1


MAC_BYTES = 32
KEY_BYTES = 32


def load_auth_key(path):
    """(key id, key bytes) of the first key of an aldmp key file (lines '<id> <64 hex>', '#'
    comments), refused as aldmpd refuses it: not a regular file, readable or writable by group
    or others, malformed. The message never contains key material."""
    info = os.stat(path)
    if not stat.S_ISREG(info.st_mode):
        raise ValueError(f"{path}: the key file is not a regular file")
    if info.st_mode & 0o077:
        raise ValueError(f"{path}: the key file is readable or writable by group or others "
                         f"(mode {stat.S_IMODE(info.st_mode):04o}); chmod 600 {path}")
    with open(path, encoding="ascii", errors="replace") as f:
        for number, line in enumerate(f, 1):
            words = line.split()
            if not words or words[0].startswith("#"):
                continue
            where = f"{path}:{number}"
            if len(words) != 2:
                raise ValueError(f"{where}: expected '<key id> <64 hex digits>'")
            if not words[0].isdigit() or not 1 <= int(words[0]) <= 2**31 - 1:
                raise ValueError(f"{where}: the key id must be an integer in [1, 2147483647]")
            if len(words[1]) != 2 * KEY_BYTES:
                raise ValueError(f"{where}: the key must be {2 * KEY_BYTES} hex digits")
            try:
                key = bytes.fromhex(words[1])
            except ValueError:
                raise ValueError(f"{where}: the key has a character that is not hex") from None
            return int(words[0]), key
    raise ValueError(f"{path}: no key in the file (aldmp keygen -o FILE makes one)")


def sign(data, session, key_id, key):
    """The encoded command `data` with its trailer (session, key id, MAC) filled in."""
    head = bytes(data[:-(8 + 4 + MAC_BYTES)]) + struct.pack(">qi", session, key_id)
    return head + hmac.new(key, head, hashlib.sha256).digest()


def _values(array, what):
    values = [float(v) for v in (array if array is not None else [])]
    for value in values:
        if value != value or value in (float("inf"), float("-inf")):
            raise ValueError(f"{what}: {value} is not finite")
    return values


def _pose(pose, what):
    """(position, orientation w x y z) as two lists of finite numbers (3 and 4 of them)."""
    position, orientation = pose
    position = _values(position, what + " position")
    orientation = _values(orientation, what + " orientation")
    if len(position) != 3 or len(orientation) != 4:
        raise ValueError(f"{what}: a position of 3 values and an orientation of 4 (w, x, y, z), "
                         f"got {len(position)} and {len(orientation)}")
    return position, orientation


class Client:
    """A commander of aldmpd. url: an LCM URL (None: LCM's default, env LCM_DEFAULT_URL);
    channel_prefix: as aldmpd's --channel-prefix; timeout [s]: how long a command waits for
    its acknowledgement. Each command returns the lcmt_ack (accepted, tick, code, command,
    reason); no ack within the timeout raises TimeoutError. Usable as a context manager."""

    def __init__(self, url=None, *, channel_prefix="", timeout=2.0, sender=None,
                 auth_key_file=None):
        if auth_key_file is None:
            auth_key_file = os.environ.get("ALDMP_AUTH_KEY_FILE") or None
        self._key = load_auth_key(auth_key_file) if auth_key_file else None
        self.session = None  # the daemon's, from its latest status
        self.url = url
        self.lcm = lcm.LCM(url) if url else lcm.LCM()
        self.timeout = timeout
        self.sender = sender if sender is not None else _random_sender()
        self.sequence = 0  # the last one sent
        self.channels = {name: channel_prefix + _wire.CHANNELS[name]
                         for name in ("target", "phase", "status", "setpoint", "pose_target",
                                      "pose_setpoint")}
        self._statuses = collections.deque(maxlen=QUEUE_LENGTH)
        self._setpoints = collections.deque(maxlen=QUEUE_LENGTH)
        self._pose_setpoints = collections.deque(maxlen=QUEUE_LENGTH)
        self._pose_setpoint_subscription = None
        self._acks = {}  # sequence -> lcmt_ack, for this sender
        self._status_count = 0
        self._subscriptions = [self._subscribe("status", self._on_status)]
        self._setpoint_subscription = None

    # -- commands ------------------------------------------------------------------------
    def start(self, primitive, start=None, goal=None, query=None, timeout=None):
        """Start the named primitive at phase 1, from `start` (None: the current setpoint)
        towards `goal` (None: its own); `query`: generalize the daemon's library there."""
        message = lcmt_target_command()
        message.action = lcmt_target_command.START
        message.primitive = primitive
        message.start_position = _values(start, "start")
        message.goal = _values(goal, "goal")
        message.query = _values(query, "query")
        return self._send_target(message, timeout)

    def set_goal(self, goal, primitive="", timeout=None):
        """Move the goal of the motion in progress."""
        message = lcmt_target_command()
        message.action = lcmt_target_command.SET_GOAL
        message.primitive = primitive
        message.goal = _values(goal, "goal")
        return self._send_target(message, timeout)

    def start_pose(self, primitive, start=None, goal=None, timeout=None):
        """Pose mode: start the named pose primitive from `start` (None: the current setpoint;
        else (position, orientation w x y z), at rest, where the setpoint is) towards `goal`
        (None: its own; else (position, orientation))."""
        message = self._pose_target(lcmt_pose_target.START, primitive, goal)
        if start is not None:
            message.has_start = True
            message.start_position, message.start_orientation = _pose(start, "start")
        return self._send_pose_target(message, timeout)

    def set_pose_goal(self, position, orientation, primitive="", timeout=None):
        """Pose mode: move the goal pose of the motion in progress (orientation w x y z)."""
        message = self._pose_target(lcmt_pose_target.SET_GOAL, primitive, (position, orientation))
        return self._send_pose_target(message, timeout)

    def pause(self, timeout=None):
        return self._send_phase(lcmt_phase_command.PAUSE, 0.0, timeout)

    def resume(self, timeout=None):
        return self._send_phase(lcmt_phase_command.RESUME, 0.0, timeout)

    def stop(self, timeout=None):
        return self._send_phase(lcmt_phase_command.STOP, 0.0, timeout)

    def set_speed_scale(self, scale, timeout=None):
        return self._send_phase(lcmt_phase_command.SPEED, float(scale), timeout)

    def seek_phase(self, phase, timeout=None):
        return self._send_phase(lcmt_phase_command.SEEK_PHASE, float(phase), timeout)

    def seek_arc_length(self, arc_length, timeout=None):
        return self._send_phase(lcmt_phase_command.SEEK_ARC_LENGTH, float(arc_length), timeout)

    def heartbeat(self):
        """'The commander is alive' (not acknowledged). Signed, it takes the next sequence
        number (a replayed heartbeat is ignored); unsigned, the last one sent."""
        message = lcmt_phase_command()
        message.action = lcmt_phase_command.HEARTBEAT
        if self._key is not None:
            self._stamp(message)
        else:
            message.utime = int(time.time() * 1e6)
            message.sender = self.sender
            message.sequence = self.sequence
        self._publish("phase", message)

    # -- what the daemon publishes ---------------------------------------------------------
    def status(self, timeout=None):
        """The next lcmt_status that arrives from now on (those queued before are dropped);
        TimeoutError after `timeout` s (default: the client's)."""
        self._statuses.clear()
        return next(self.statuses(timeout=timeout, count=1))

    def statuses(self, timeout=None, count=None):
        """lcmt_status messages as they arrive (queued ones first), until `count` or until
        none arrived for `timeout` seconds (then TimeoutError)."""
        return self._iterate(self._statuses, "status", timeout, count)

    def setpoints(self, timeout=None, count=None):
        """lcmt_setpoint messages from now on (the subscription starts with the first call
        and stays), until `count` or until none arrived for `timeout` s (TimeoutError)."""
        if self._setpoint_subscription is None:
            self._setpoint_subscription = self._subscribe("setpoint", self._on_setpoint)
        return self._iterate(self._setpoints, "setpoint", timeout, count)

    def pose_setpoints(self, timeout=None, count=None):
        """lcmt_pose_setpoint messages (pose mode) from now on, as setpoints() does."""
        if self._pose_setpoint_subscription is None:
            self._pose_setpoint_subscription = self._subscribe(
                "pose_setpoint", lambda channel, data: self._pose_setpoints.append(lcmt_pose_setpoint.decode(data)))
        return self._iterate(self._pose_setpoints, "pose_setpoint", timeout, count)

    def close(self):
        for subscription in self._subscriptions + [self._setpoint_subscription,
                                                   self._pose_setpoint_subscription]:
            if subscription is not None:
                self.lcm.unsubscribe(subscription)
        self._subscriptions, self._setpoint_subscription = [], None
        self._pose_setpoint_subscription = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- plumbing --------------------------------------------------------------------------
    def _subscribe(self, what, handler):
        subscription = self.lcm.subscribe(self.channels[what], handler)
        # LCM keeps 30 undelivered messages per subscription by default: 30 ms of setpoints.
        subscription.set_queue_capacity(LCM_QUEUE_CAPACITY)
        return subscription

    def _on_status(self, channel, data):
        status = lcmt_status.decode(data)
        self._status_count += 1
        self.session = status.session
        for ack in status.acks:
            if ack.sender == self.sender:
                self._acks[ack.sequence] = ack
        self._statuses.append(status)

    def _on_setpoint(self, channel, data):
        self._setpoints.append(lcmt_setpoint.decode(data))

    def _stamp(self, message):
        self.sequence += 1
        message.utime = int(time.time() * 1e6)
        message.sender = self.sender
        message.sequence = self.sequence
        return self.sequence

    def _send_target(self, message, timeout):
        message.num_start = len(message.start_position)
        message.num_goal = len(message.goal)
        message.num_query = len(message.query)
        sequence = self._stamp(message)
        self._publish("target", message)
        return self._wait_ack(sequence, timeout)

    @staticmethod
    def _pose_target(action, primitive, goal):
        message = lcmt_pose_target()
        message.action = action
        message.primitive = primitive
        message.start_orientation = [1.0, 0.0, 0.0, 0.0]
        message.goal_orientation = [1.0, 0.0, 0.0, 0.0]
        if goal is not None:
            message.has_goal = True
            message.goal_position, message.goal_orientation = _pose(goal, "goal")
        return message

    def _send_pose_target(self, message, timeout):
        sequence = self._stamp(message)
        self._publish("pose_target", message)
        return self._wait_ack(sequence, timeout)

    def _send_phase(self, action, value, timeout):
        message = lcmt_phase_command()
        message.action = action
        message.value = value
        sequence = self._stamp(message)
        self._publish("phase", message)
        return self._wait_ack(sequence, timeout)

    def _publish(self, what, message):
        """The message's bytes on its channel, signed with a key (for the daemon's session,
        waiting up to the timeout for a status that names it)."""
        message.session, message.key_id = 0, 0
        message.mac = bytes(MAC_BYTES)  # lcm-gen's Python writes as many bytes as it holds
        data = message.encode()
        if self._key is not None:
            if self.session is None:
                deadline = time.monotonic() + self.timeout
                while self.session is None and time.monotonic() < deadline:
                    self.lcm.handle_timeout(10)
                if self.session is None:
                    raise TimeoutError(
                        f"no status from aldmpd on {self.channels['status']} within "
                        f"{self.timeout} s: a signed command needs its session; nothing sent")
            data = sign(data, self.session, *self._key)
        self.lcm.publish(self.channels[what], data)

    def _wait_ack(self, sequence, timeout):
        seen = self._status_count
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while sequence not in self._acks:
            left = deadline - time.monotonic()
            if left <= 0:
                why = ("aldmpd did not acknowledge it within the timeout"
                       if self._status_count > seen else
                       f"no status came from aldmpd on {self.channels['status']} "
                       f"(is it running, on this LCM URL: {self.url or 'default'}?)")
                raise TimeoutError(f"sent #{sequence} but {why}")
            self.lcm.handle_timeout(max(1, int(left * 1000)))
        return self._acks.pop(sequence)

    def _iterate(self, queue, what, timeout, count):
        timeout = self.timeout if timeout is None else timeout
        delivered = 0
        while count is None or delivered < count:
            deadline = time.monotonic() + timeout
            while not queue:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"no {what} from aldmpd on {self.channels[what]} "
                                       f"within {timeout} s")
                self.lcm.handle_timeout(max(1, int(left * 1000)))
            yield queue.popleft()
            delivered += 1

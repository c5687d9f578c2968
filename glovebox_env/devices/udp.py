"""The UDP bridge: a lab's haptic-master driver (Virtuose, Force Dimension, Touch) drives the simulation.

The driver process sends the handle's pose and buttons in one datagram per device tick (up to
1 kHz); :class:`UdpDevice` validates each one in a receive thread, keeps the latest accepted
sample for :meth:`UdpDevice.poll` and answers each accepted pose packet at once with a wrench
packet carrying the wrench last given to :meth:`UdpDevice.feedback` (the rendered feedback, for
the driver to put on the handle). ``examples/udp_replay_client.py`` is a reference driver.

Wire protocol, version 1
------------------------

Fixed-size datagrams, every field little-endian, no padding (``struct`` formats
:data:`POSE_FORMAT` and :data:`WRENCH_FORMAT`). Frames: the master frame has the world's axes
(+x right, +y into the box, +z up); positions are from the workspace centre.

Pose packet, driver -> simulation, :data:`POSE_PACKET_SIZE` = 120 bytes:

| offset | size | type | field | unit / meaning |
|---|---|---|---|---|
| 0 | 4 | bytes | magic | ``b"GBXP"`` |
| 4 | 1 | uint8 | version | 1 |
| 5 | 1 | uint8 | flags | bit 0: end of stream (the last packet of a stream); bits 1-7: 0 |
| 6 | 1 | uint8 | buttons | bit 0: clutch held; bit 1: dead-man closed (hand on the handle); bits 2-7: 0 |
| 7 | 1 | uint8 | reserved | 0 |
| 8 | 8 | uint64 | sequence | strictly increasing over the device's life (a restarted driver continues its numbering, e.g. from the Unix time in us) |
| 16 | 8 | float64 | sender time | [s] since the stream's start, on the driver's clock (a replayed stream: the stream's ``time_s``); never decreasing |
| 24 | 24 | 3 x float64 | position | handle position x, y, z [m], master frame, workspace centre = origin |
| 48 | 32 | 4 x float64 | orientation | handle unit quaternion w, x, y, z, master frame |
| 80 | 8 | float64 | gripper closure | trigger, 0 open .. 1 closed |
| 88 | 32 | bytes | tag | HMAC-SHA256 of bytes 0-87 under the shared key; without a key: 32 zero bytes |

Wrench packet, simulation -> driver, :data:`WRENCH_PACKET_SIZE` = 112 bytes, sent to the address
the pose packet came from:

| offset | size | type | field | unit / meaning |
|---|---|---|---|---|
| 0 | 4 | bytes | magic | ``b"GBXW"`` |
| 4 | 1 | uint8 | version | 1 |
| 5 | 1 | uint8 | flags | bit 0: the answered packet ended a silence that released the dead-man (the arm was held still); bit 1: end of stream received; bits 2-7: 0 |
| 6 | 2 | uint16 | reserved | 0 |
| 8 | 8 | uint64 | sequence | the answered pose packet's, echoed |
| 16 | 8 | float64 | simulation time | [s], the start of the env step whose wrench this is (the time of the poll before the last feedback); 0 before any feedback |
| 24 | 48 | 6 x float64 | wrench | rendered on the handle, master frame: force x, y, z [N], torque x, y, z [N m]; zeros before any feedback |
| 72 | 8 | uint64 | dropped | pose packets dropped so far, all reasons together |
| 80 | 32 | bytes | tag | HMAC-SHA256 of bytes 0-79 under the shared key; without a key: 32 zero bytes |

A bridge without a key requires the 32 zero bytes (a signed packet sent to an unkeyed bridge is a
misconfiguration, dropped as ``bad_tag``); a bridge with a key requires the HMAC, compared in
constant time. Only accepted pose packets are answered: a dropped packet gets no reply (no
oracle, no amplifier).

Guards
------

The bridge is a door into the simulation. It binds 127.0.0.1 by default; binding any other
address needs a shared key of at least :data:`MIN_KEY_BYTES` bytes (:class:`ConfigurationError`
otherwise). Every datagram is counted in ``counters["received"]`` and then either accepted or
dropped under exactly one reason (:data:`DROP_REASONS`, checked in this order):

| reason | the datagram |
|---|---|
| oversized | is longer than a pose packet |
| bad_magic | does not start with ``b"GBXP"`` (a datagram under 5 bytes is wrong_size before this check) |
| bad_version | carries a version other than 1 |
| wrong_size | is shorter than a pose packet (a truncated one) |
| bad_tag | fails the HMAC (or, unkeyed, has a tag other than zeros) |
| reserved_bits | sets a reserved flag or button bit, or the reserved byte |
| not_finite | carries a NaN or infinite time, position, orientation or closure |
| not_unit_quaternion | has an orientation whose norm is off 1 by more than :data:`QUATERNION_NORM_TOLERANCE` |
| gripper_range | has a gripper closure outside [0, 1] |
| outside_workspace | has a position outside the workspace cube (half side ``workspace_half_extent_m``) plus ``workspace_margin_m`` |
| replayed | repeats the sequence number of one of the last :data:`REPLAY_WINDOW` accepted packets |
| out_of_order | is older than the newest accepted: a smaller sequence number not among those, or a sender time before the newest's |
| stale | (live mode) arrived more than :data:`STALE_DELAY_S` later than the stream's timing says |
| internal_error | made the receiver fail (a bug; logged): the thread lives on |

Staleness: the one-way delay of a packet is ``receive_wall - sender_time`` less the clock offset
between driver and bridge, estimated as the smallest such difference seen; the estimate may
creep up by :data:`CLOCK_DRIFT_ALLOWANCE` seconds per second (clocks that drift apart up to
1000 ppm). Sync mode skips the check: there the sender time is the stream's clock, which a
replay runs faster or slower than the wall.

The dead-man: a live stream silent for :data:`DEADMAN_TIMEOUT_S` (wall clock, no packet accepted)
releases it; :meth:`UdpDevice.poll` then reports the last pose with ``deadman=False`` (the env
holds the arm still) until packets come again. ``counters["deadman_timeouts"]`` counts the
silences (not one after an end-of-stream packet: that stream ended in order).

Polling
-------

Live (default): :meth:`UdpDevice.poll` returns the latest accepted sample, with the dead-man
rule; before any packet, the resting pose at the workspace centre with the dead-man released.

Sync (``sync=True``, deterministic replay): :meth:`UdpDevice.poll` waits until a packet with a
sender time after ``time_s + 1e-9`` (or an end-of-stream packet) has been accepted, then returns
the latest accepted sample with sender time at or before ``time_s + 1e-9`` (the earliest, before
the stream's start): :meth:`StreamDevice.poll <glovebox_env.devices.stream.StreamDevice.poll>`'s
semantics, so a stream replayed over UDP gives the same per-tick samples as in-process. A wait
longer than ``sync_timeout_s`` (wall clock) releases the dead-man for that poll.

Latency: the receive thread's hot path is unpack, HMAC, checks, one lock, the reply; samples are
built in :meth:`UdpDevice.poll`. While a device is open, the interpreter's thread switch interval
is lowered to :data:`SWITCH_INTERVAL_S` so that the receive thread gets the GIL from a simulation
running Python in the main thread within a fraction of a millisecond (restored on close). Compiled
code that keeps the GIL (a ``numba.njit`` function without ``nogil=True``) holds the reply back for
its whole call, whatever the interval: ``benchmarks/udp_round_trip.py`` measures the round trip
while Glovebox-v0 runs.
"""

from __future__ import annotations

import bisect
import contextlib
import hashlib
import hmac
import ipaddress
import logging
import math
import socket
import struct
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import NamedTuple

import numpy as np

from glovebox_env.devices.protocol import DeviceUnavailableError, MasterSample
from glovebox_env.errors import ConfigurationError, GloveboxError

_LOG = logging.getLogger(__name__)

PROTOCOL_VERSION = 1
POSE_MAGIC = b"GBXP"
WRENCH_MAGIC = b"GBXW"
#: Pose packet body before the tag: magic, version, flags, buttons, reserved, sequence, sender
#: time [s], position (3) [m], quaternion w, x, y, z (4), gripper closure.
POSE_FORMAT = "<4sBBBBQd3d4dd"
#: Wrench packet body before the tag: magic, version, flags, reserved, sequence, simulation time
#: [s], wrench (6) [N, N m], dropped total.
WRENCH_FORMAT = "<4sBBHQd6dQ"
TAG_SIZE = 32
POSE_BODY = struct.Struct(POSE_FORMAT)
WRENCH_BODY = struct.Struct(WRENCH_FORMAT)
POSE_PACKET_SIZE = POSE_BODY.size + TAG_SIZE
WRENCH_PACKET_SIZE = WRENCH_BODY.size + TAG_SIZE
_ZERO_TAG = bytes(TAG_SIZE)

#: Pose packet flags.
FLAG_END_OF_STREAM = 0x01
#: Pose packet buttons.
BUTTON_CLUTCH = 0x01
BUTTON_DEADMAN = 0x02
#: Wrench packet flags.
FLAG_DEADMAN_TIMED_OUT = 0x01
FLAG_END_OF_STREAM_RECEIVED = 0x02

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 47200
#: Shortest shared key [bytes].
MIN_KEY_BYTES = 16
#: A live stream silent this long releases the dead-man [s, wall clock].
DEADMAN_TIMEOUT_S = 0.100
#: A live packet delayed this much beyond the smallest delay seen is stale [s].
STALE_DELAY_S = 0.100
#: How fast the clock-offset estimate may rise [s per s]: driver and bridge clocks drifting apart.
CLOCK_DRIFT_ALLOWANCE = 1e-3
#: Largest accepted |norm - 1| of a packet's quaternion [-].
QUATERNION_NORM_TOLERANCE = 1e-3
#: MasterParams' default workspace half side [m] (the devices room does not import haptics).
DEFAULT_WORKSPACE_HALF_EXTENT_M = 0.225
#: How far outside the workspace cube a position may lie before it is refused [m].
DEFAULT_WORKSPACE_MARGIN_M = 0.05
#: Accepted sequence numbers remembered to tell a replay from an out-of-order packet.
REPLAY_WINDOW = 4096
#: Sync mode: accepted samples kept for polls that have not reached them (~2 min at 1 kHz).
SYNC_HISTORY_SAMPLES = 131072
#: Sync mode: longest wait of one poll [s, wall clock].
DEFAULT_SYNC_TIMEOUT_S = 1.0
#: The interpreter's thread switch interval while a device is open [s] (Python's default: 5 ms).
SWITCH_INTERVAL_S = 2e-4
#: Kernel receive buffer asked for [bytes]: a burst of ~1000 packets while the GIL is busy.
RECEIVE_BUFFER_BYTES = 1 << 20
#: How often the receive thread wakes without traffic, to see silences and close() [s].
_IDLE_WAKE_S = 0.01
#: A quaternion this close to unit norm is kept bit for bit (see :func:`_sample`).
_UNIT_EXACT = 1e-12

DROP_REASONS = (
    "oversized",
    "bad_magic",
    "bad_version",
    "wrong_size",
    "bad_tag",
    "reserved_bits",
    "not_finite",
    "not_unit_quaternion",
    "gripper_range",
    "outside_workspace",
    "replayed",
    "out_of_order",
    "stale",
    "internal_error",
)
#: Every counter of :attr:`UdpDevice.counters`.
COUNTERS = ("received", "accepted", *DROP_REASONS, "deadman_timeouts", "sync_overflow")


class PacketError(GloveboxError, ValueError):
    """A datagram is not a valid packet; ``reason`` is one of :data:`DROP_REASONS`."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(f"{reason}: {message}")
        self.reason = reason


class PosePacket(NamedTuple):
    """A decoded pose packet (see the module docstring's table)."""

    sequence: int
    sender_time_s: float
    position_m: tuple[float, float, float]
    quaternion_wxyz: tuple[float, float, float, float]
    clutch: bool
    deadman: bool
    gripper_closure: float
    end_of_stream: bool


class WrenchPacket(NamedTuple):
    """A decoded wrench packet (see the module docstring's table)."""

    sequence: int
    simulation_time_s: float
    wrench_master: tuple[float, float, float, float, float, float]
    dropped: int
    deadman_timed_out: bool
    end_of_stream_received: bool


def normalize_key(key: bytes | str | None) -> bytes | None:
    """The shared key as bytes (a str is UTF-8 encoded), or None; at least :data:`MIN_KEY_BYTES` long."""
    if key is None:
        return None
    raw = key.encode("utf-8") if isinstance(key, str) else bytes(key)
    if len(raw) < MIN_KEY_BYTES:
        raise ConfigurationError(f"a UDP bridge key needs at least {MIN_KEY_BYTES} bytes, got {len(raw)}")
    return raw


def read_key_file(path: Path) -> bytes:
    """The shared key in ``path``: its bytes less trailing whitespace (a final newline)."""
    path = Path(path)
    try:
        raw = path.read_bytes().rstrip()
    except OSError as error:
        raise ConfigurationError(f"{path}: cannot read the key file ({error.strerror})") from None
    key = normalize_key(raw)
    assert key is not None
    return key


def _tag(key: bytes | None, body: bytes) -> bytes:
    return _ZERO_TAG if key is None else hmac.new(key, body, hashlib.sha256).digest()


def pack_pose(
    *,
    sequence: int,
    sender_time_s: float,
    position_m: tuple[float, float, float] | np.ndarray,
    quaternion_wxyz: tuple[float, float, float, float] | np.ndarray,
    clutch: bool = False,
    deadman: bool = True,
    gripper_closure: float = 0.0,
    end_of_stream: bool = False,
    key: bytes | None = None,
) -> bytes:
    """A pose packet (120 bytes) of the values as given: the bridge, not the packer, validates them.

    Args:
        sequence: the packet's number, 0 .. 2**64 - 1.
        sender_time_s: [s] since the stream's start.
        position_m: handle position (3,) [m], master frame, from the workspace centre.
        quaternion_wxyz: handle orientation (4,), unit.
        clutch: the clutch button is held.
        deadman: the dead-man is closed (hand on the handle).
        gripper_closure: 0 open .. 1 closed.
        end_of_stream: this is the stream's last packet.
        key: the shared key (:func:`normalize_key`), or None for the zero tag.
    """
    flags = FLAG_END_OF_STREAM if end_of_stream else 0
    buttons = (BUTTON_CLUTCH if clutch else 0) | (BUTTON_DEADMAN if deadman else 0)
    body = POSE_BODY.pack(
        POSE_MAGIC,
        PROTOCOL_VERSION,
        flags,
        buttons,
        0,
        sequence,
        sender_time_s,
        *(float(value) for value in position_m),
        *(float(value) for value in quaternion_wxyz),
        gripper_closure,
    )
    return body + _tag(key, body)


def _check_header(data: bytes, size: int, magic: bytes, key: bytes | None) -> None:
    """Size, magic, version and tag, the checks both packets share (in :data:`DROP_REASONS`' order)."""
    if len(data) > size:
        raise PacketError("oversized", f"{len(data)} bytes, a packet has {size}")
    if len(data) < 5:
        raise PacketError("wrong_size", f"{len(data)} bytes, a packet has {size}")
    if data[:4] != magic:
        raise PacketError("bad_magic", f"starts {bytes(data[:4])!r}, not {magic!r}")
    if data[4] != PROTOCOL_VERSION:
        raise PacketError("bad_version", f"version {data[4]}, this bridge speaks {PROTOCOL_VERSION}")
    if len(data) != size:
        raise PacketError("wrong_size", f"{len(data)} bytes, a packet has {size}")
    body_size = size - TAG_SIZE
    if not hmac.compare_digest(data[body_size:], _tag(key, data[:body_size])):
        raise PacketError(
            "bad_tag", "the HMAC does not match" if key is not None else "an unkeyed bridge needs a zero tag"
        )


def unpack_pose(
    data: bytes,
    key: bytes | None = None,
    *,
    workspace_half_extent_m: float = DEFAULT_WORKSPACE_HALF_EXTENT_M,
    workspace_margin_m: float = DEFAULT_WORKSPACE_MARGIN_M,
) -> PosePacket:
    """The pose packet in ``data``, checked on its own; :class:`PacketError` naming why it is bad otherwise.

    The stream checks (replayed, out of order, stale) need the device's state: :class:`UdpDevice`.
    """
    _check_header(data, POSE_PACKET_SIZE, POSE_MAGIC, key)
    (_, _, flags, buttons, reserved, sequence, sender_time_s, x, y, z, qw, qx, qy, qz, gripper) = POSE_BODY.unpack_from(
        data
    )
    if flags & ~FLAG_END_OF_STREAM or buttons & ~(BUTTON_CLUTCH | BUTTON_DEADMAN) or reserved:
        raise PacketError("reserved_bits", f"flags {flags:#04x}, buttons {buttons:#04x}, reserved byte {reserved}")
    values = (sender_time_s, x, y, z, qw, qx, qy, qz, gripper)
    if not all(map(math.isfinite, values)):
        raise PacketError("not_finite", f"time, pose or closure not finite: {values}")
    norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise PacketError("not_unit_quaternion", f"quaternion norm {norm:.6g}")
    if not 0.0 <= gripper <= 1.0:
        raise PacketError("gripper_range", f"gripper closure {gripper!r} outside [0, 1]")
    limit_m = workspace_half_extent_m + workspace_margin_m
    if max(abs(x), abs(y), abs(z)) > limit_m:
        raise PacketError("outside_workspace", f"position ({x:.4g}, {y:.4g}, {z:.4g}) m beyond +-{limit_m:.4g} m")
    return PosePacket(
        sequence=sequence,
        sender_time_s=sender_time_s,
        position_m=(x, y, z),
        quaternion_wxyz=(qw, qx, qy, qz),
        clutch=bool(buttons & BUTTON_CLUTCH),
        deadman=bool(buttons & BUTTON_DEADMAN),
        gripper_closure=gripper,
        end_of_stream=bool(flags & FLAG_END_OF_STREAM),
    )


def pack_wrench(
    *,
    sequence: int,
    simulation_time_s: float,
    wrench_master: tuple[float, ...] | np.ndarray,
    dropped: int = 0,
    deadman_timed_out: bool = False,
    end_of_stream_received: bool = False,
    key: bytes | None = None,
) -> bytes:
    """A wrench packet (112 bytes): ``wrench_master`` (6,) [N, N m] answering pose packet ``sequence``."""
    flags = (FLAG_DEADMAN_TIMED_OUT if deadman_timed_out else 0) | (
        FLAG_END_OF_STREAM_RECEIVED if end_of_stream_received else 0
    )
    body = WRENCH_BODY.pack(
        WRENCH_MAGIC,
        PROTOCOL_VERSION,
        flags,
        0,
        sequence,
        simulation_time_s,
        *(float(value) for value in wrench_master),
        dropped,
    )
    return body + _tag(key, body)


def unpack_wrench(data: bytes, key: bytes | None = None) -> WrenchPacket:
    """The wrench packet in ``data``; :class:`PacketError` naming why it is bad otherwise."""
    _check_header(data, WRENCH_PACKET_SIZE, WRENCH_MAGIC, key)
    _, _, flags, reserved, sequence, simulation_time_s, *wrench, dropped = WRENCH_BODY.unpack_from(data)
    if flags & ~(FLAG_DEADMAN_TIMED_OUT | FLAG_END_OF_STREAM_RECEIVED) or reserved:
        raise PacketError("reserved_bits", f"flags {flags:#04x}, reserved {reserved}")
    if not all(map(math.isfinite, (simulation_time_s, *wrench))):
        raise PacketError("not_finite", f"time or wrench not finite: {(simulation_time_s, *wrench)}")
    return WrenchPacket(
        sequence=sequence,
        simulation_time_s=simulation_time_s,
        wrench_master=tuple(wrench),
        dropped=dropped,
        deadman_timed_out=bool(flags & FLAG_DEADMAN_TIMED_OUT),
        end_of_stream_received=bool(flags & FLAG_END_OF_STREAM_RECEIVED),
    )


def resolve_address(host: str, port: int) -> tuple[int, tuple[str, int]]:
    """The socket family and (host, port) that ``host`` (a name or an IPv4/IPv6 literal) and ``port`` name."""
    try:
        family, _, _, _, sockaddr = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)[0]
    except socket.gaierror as error:
        raise ConfigurationError(f"cannot resolve the UDP bridge host {host!r}: {error}") from None
    return family, (str(sockaddr[0]), int(sockaddr[1]))


def _resting_sample() -> MasterSample:
    """Before any packet: the handle at the workspace centre, neutral, the dead-man released."""
    return MasterSample(pose_master=np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), deadman=False)


def _sample(packet: PosePacket, *, deadman: bool) -> MasterSample:
    """The sample of an accepted packet, the dead-man as given."""
    pose = np.array((*packet.position_m, *packet.quaternion_wxyz))
    sample = MasterSample(
        pose_master=pose.copy(),  # MasterSample normalises its array in place
        clutch=packet.clutch,
        gripper_closure=packet.gripper_closure,
        deadman=deadman,
    )
    if abs(float(np.linalg.norm(pose[3:])) - 1.0) <= _UNIT_EXACT:
        # Already unit to float precision (a replayed stream's): kept bit for bit. Normalising it
        # again moves a third of such quaternions by an ulp, and a replay over the wire must give
        # the in-process samples exactly.
        object.__setattr__(sample, "pose_master", pose)
    return sample


class _SwitchInterval:
    """Lowers ``sys.setswitchinterval`` while any device is open; the last one closed restores it."""

    _lock = threading.Lock()
    _users = 0
    _saved = 0.0

    @classmethod
    def acquire(cls, interval_s: float) -> None:
        with cls._lock:
            if cls._users == 0:
                cls._saved = sys.getswitchinterval()
                sys.setswitchinterval(min(cls._saved, interval_s))
            cls._users += 1

    @classmethod
    def release(cls) -> None:
        with cls._lock:
            cls._users -= 1
            if cls._users == 0:
                sys.setswitchinterval(cls._saved)


class UdpDevice:
    """The UDP bridge's end in the simulation: an :class:`~glovebox_env.devices.protocol.InputDevice`.

    Args:
        host: address to bind; 127.0.0.1 by default, any other needs ``key``.
        port: UDP port; 0 picks a free one (:attr:`address` tells which).
        key: the shared HMAC key (bytes, or a str: UTF-8), at least :data:`MIN_KEY_BYTES` bytes;
            None: packets carry the zero tag (loopback only).
        sync: poll in sync mode (deterministic replay) instead of live (the module docstring).
        sync_timeout_s: sync mode's longest wait per poll [s, wall clock].
        workspace_half_extent_m: the master workspace cube's half side [m] (the env's
            ``MasterParams.workspace_half_extent_m``).
        workspace_margin_m: how far beyond the cube a position may lie [m].
        switch_interval_s: the thread switch interval while open [s]; None leaves it alone.
        clock: the wall clock [s], monotonic, for the dead-man and staleness (tests give a fake one).
    """

    name = "udp"

    def __init__(
        self,
        *,
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        key: bytes | str | None = None,
        sync: bool = False,
        sync_timeout_s: float = DEFAULT_SYNC_TIMEOUT_S,
        workspace_half_extent_m: float = DEFAULT_WORKSPACE_HALF_EXTENT_M,
        workspace_margin_m: float = DEFAULT_WORKSPACE_MARGIN_M,
        switch_interval_s: float | None = SWITCH_INTERVAL_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._key = normalize_key(key)
        if not 0 <= port <= 65535:
            raise ConfigurationError(f"a UDP port lies in 0 .. 65535, got {port}")
        family, sockaddr = resolve_address(host, port)
        if self._key is None and not ipaddress.ip_address(sockaddr[0].split("%")[0]).is_loopback:
            raise ConfigurationError(
                f"the UDP bridge binds {host!r} ({sockaddr[0]}), which is not a loopback address, without a key: "
                "anyone on that network could drive the arm; give a shared key (glovebox teleop --udp-key-file) or bind 127.0.0.1"
            )
        if sync_timeout_s <= 0.0 or workspace_half_extent_m <= 0.0 or workspace_margin_m < 0.0:
            raise ConfigurationError("sync_timeout_s and workspace_half_extent_m must be positive, the margin >= 0")
        self.sync = sync
        self.sync_timeout_s = sync_timeout_s
        self.workspace_half_extent_m = workspace_half_extent_m
        self.workspace_margin_m = workspace_margin_m
        self._clock = clock

        self._lock = threading.Lock()
        self._arrived = threading.Condition(self._lock)  # sync polls wait on it
        self._counters = dict.fromkeys(COUNTERS, 0)
        self._latest: PosePacket | None = None
        self._latest_wall_s = 0.0
        self._newest_sequence = -1
        self._recent_sequences: deque[int] = deque(maxlen=REPLAY_WINDOW)
        self._recent_set: set[int] = set()
        self._offset_s: float | None = None  # driver-to-bridge clock offset estimate [s]
        self._offset_wall_s = 0.0
        self._silent = False  # the current silence has released the dead-man
        self._ended = False  # the latest accepted packet ended its stream
        self._history_times_s: list[float] = []  # sync mode: accepted sender times, ascending
        self._history: list[PosePacket] = []
        # The replies' payload, replaced whole by feedback(): the receive thread reads it without the lock.
        self._reply: tuple[float, tuple[float, ...]] = (0.0, (0.0,) * 6)
        self._last_poll_s = 0.0
        self._cached: tuple[int, bool, MasterSample] | None = None

        self._socket = socket.socket(family, socket.SOCK_DGRAM)
        try:
            self._socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
            self._socket.bind(sockaddr)
        except OSError as error:
            self._socket.close()
            raise DeviceUnavailableError(
                f"the UDP bridge cannot bind {sockaddr[0]}:{port} ({error.strerror}): another bridge may hold it; "
                "give another port (0: any free one)"
            ) from None
        bound = self._socket.getsockname()
        self._address = (str(bound[0]), int(bound[1]))
        self._socket.settimeout(_IDLE_WAKE_S)
        self._stopping = False
        self._closed = False
        self._switch_interval = switch_interval_s is not None
        if switch_interval_s is not None:
            _SwitchInterval.acquire(switch_interval_s)
        self._thread = threading.Thread(target=self._receive_loop, name="glovebox-udp-bridge", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ public
    @property
    def address(self) -> tuple[str, int]:
        """The bound (host, port)."""
        return self._address

    @property
    def counters(self) -> dict[str, int]:
        """A snapshot of the counters (:data:`COUNTERS`): received = accepted + the drop reasons' sum."""
        with self._lock:
            return dict(self._counters)

    @property
    def dropped(self) -> int:
        """Datagrams dropped so far, all reasons together."""
        with self._lock:
            return self._dropped()

    @property
    def finished(self) -> bool:
        """The stream has ended: its end-of-stream packet was accepted and (sync) the polls passed its last sample.

        The teleop session ends the trial a second later; a new stream (sender time from 0,
        sequence numbers still increasing) then drives the next trial.
        """
        with self._lock:
            if not self._ended or self._latest is None:
                return False
            return not self.sync or self._last_poll_s > self._latest.sender_time_s + 1e-9

    @property
    def alive(self) -> bool:
        """The receive thread runs."""
        return self._thread.is_alive()

    def poll(self, time_s: float) -> MasterSample:
        """The sample for the env step starting at ``time_s`` [s] (live or sync: the module docstring)."""
        self._last_poll_s = float(time_s)
        if self.sync:
            return self._poll_sync(float(time_s))
        with self._lock:
            now = self._clock()
            self._note_silence(now)
            packet = self._latest
            fresh = now - self._latest_wall_s <= DEADMAN_TIMEOUT_S
        if packet is None:
            return _resting_sample()
        return self._sample_of(packet, deadman=packet.deadman and fresh)

    def feedback(self, wrench_master: np.ndarray) -> None:
        """The wrench rendered on the handle after the step, master frame (6,) [N, N m]: the next replies carry it."""
        wrench = np.asarray(wrench_master, dtype=float)
        if wrench.shape != (6,) or not np.all(np.isfinite(wrench)):
            raise ConfigurationError(f"a feedback wrench is (6,) and finite, got {wrench_master!r}")
        self._reply = (self._last_poll_s, tuple(float(value) for value in wrench))

    def close(self) -> None:
        """Stop the receive thread, close the socket and restore the switch interval; idempotent."""
        if self._closed:
            return
        self._closed = True
        with self._lock:
            self._stopping = True
            self._arrived.notify_all()
        self._thread.join(timeout=5.0)
        self._socket.close()
        if self._switch_interval:
            _SwitchInterval.release()

    def __enter__(self) -> UdpDevice:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, traceback: TracebackType | None
    ) -> None:
        self.close()

    # ------------------------------------------------------------------ polling
    def _sample_of(self, packet: PosePacket, *, deadman: bool) -> MasterSample:
        cached = self._cached
        if cached is not None and cached[0] == packet.sequence and cached[1] == deadman:
            return cached[2]
        sample = _sample(packet, deadman=deadman)
        self._cached = (packet.sequence, deadman, sample)
        return sample

    def _poll_sync(self, time_s: float) -> MasterSample:
        horizon_s = time_s + 1e-9  # StreamDevice's tolerance: the env's clock drifts by ulps

        def arrived() -> bool:
            return (
                self._ended or self._stopping or (self._latest is not None and self._latest.sender_time_s > horizon_s)
            )

        with self._arrived:
            in_time = self._arrived.wait_for(arrived, timeout=self.sync_timeout_s)
            if not in_time and self._latest is not None and not self._silent:
                self._silent = True
                self._counters["deadman_timeouts"] += 1
            if not self._history:
                packet = None
            else:
                index = max(bisect.bisect_right(self._history_times_s, horizon_s) - 1, 0)
                packet = self._history[index]
                # Polls run forward in time: what lies before this one is not needed again.
                del self._history[:index]
                del self._history_times_s[:index]
        if packet is None:
            return _resting_sample()
        return self._sample_of(packet, deadman=packet.deadman and in_time)

    # ------------------------------------------------------------------ receive thread
    def _dropped(self) -> int:
        return sum(self._counters[reason] for reason in DROP_REASONS)

    def _note_silence(self, now_s: float) -> None:
        """Count a live silence that has just released the dead-man (caller holds the lock)."""
        if (
            not self.sync
            and self._latest is not None
            and not self._silent
            and not self._ended
            and now_s - self._latest_wall_s > DEADMAN_TIMEOUT_S
        ):
            self._silent = True
            self._counters["deadman_timeouts"] += 1

    def _receive_loop(self) -> None:
        receive = self._socket.recvfrom
        reply_to = self._socket.sendto
        while not self._stopping:
            try:
                # One byte more than a pose packet: a longer datagram arrives truncated and is oversized.
                data, peer = receive(POSE_PACKET_SIZE + 1)
            except TimeoutError:
                with self._lock:
                    self._note_silence(self._clock())
                continue
            except OSError:
                if self._stopping:
                    break
                continue  # e.g. an ICMP error for an earlier reply (Windows reports those here)
            try:
                admitted = self._admit(data, self._clock())
            except Exception:  # a bug must not open the door: count, log, live on
                _LOG.exception("the UDP bridge failed on a %d-byte datagram", len(data))
                with self._lock:
                    self._counters["received"] += 1
                    self._counters["internal_error"] += 1
                continue
            if admitted is None:
                continue  # dropped: no reply (no oracle, no amplifier)
            packet, timed_out, dropped = admitted
            simulation_time_s, wrench = self._reply
            reply = pack_wrench(
                sequence=packet.sequence,
                simulation_time_s=simulation_time_s,
                wrench_master=wrench,
                dropped=dropped,
                deadman_timed_out=timed_out,
                end_of_stream_received=packet.end_of_stream,
                key=self._key,
            )
            # A failed send: the driver's socket is gone; its next pose packet brings a new address.
            with contextlib.suppress(OSError):
                reply_to(reply, peer)

    def _admit(self, data: bytes, now_s: float) -> tuple[PosePacket, bool, int] | None:
        """Count ``data`` as accepted or under its drop reason, and keep it if accepted.

        Returns the accepted packet, whether it ended a dead-man timeout, and the drop total; None
        when dropped. Nothing is counted before everything that could fail has run.
        """
        try:
            packet = unpack_pose(
                data,
                self._key,
                workspace_half_extent_m=self.workspace_half_extent_m,
                workspace_margin_m=self.workspace_margin_m,
            )
        except PacketError as error:
            with self._lock:
                self._counters["received"] += 1
                self._counters[error.reason] += 1
            return None
        with self._lock:
            counters = self._counters
            reason = self._stream_check(packet, now_s)
            if reason is not None:
                counters["received"] += 1
                counters[reason] += 1
                return None
            timed_out = self._silent or (
                not self.sync
                and self._latest is not None
                and not self._ended
                and now_s - self._latest_wall_s > DEADMAN_TIMEOUT_S
            )
            if timed_out and not self._silent:
                counters["deadman_timeouts"] += 1  # the thread did not wake during the silence
            self._silent = False
            if self._ended and self.sync:  # a new stream: its times start again
                self._history.clear()
                self._history_times_s.clear()
            self._latest = packet
            self._latest_wall_s = now_s
            self._ended = packet.end_of_stream
            self._newest_sequence = packet.sequence
            if len(self._recent_sequences) == REPLAY_WINDOW:
                self._recent_set.discard(self._recent_sequences[0])
            self._recent_sequences.append(packet.sequence)
            self._recent_set.add(packet.sequence)
            if self.sync:
                if len(self._history) >= SYNC_HISTORY_SAMPLES:
                    del self._history[0], self._history_times_s[0]
                    counters["sync_overflow"] += 1
                self._history.append(packet)
                self._history_times_s.append(packet.sender_time_s)
                self._arrived.notify_all()
            counters["received"] += 1
            counters["accepted"] += 1
            return packet, timed_out, self._dropped()

    def _stream_check(self, packet: PosePacket, now_s: float) -> str | None:
        """Why ``packet`` does not continue the stream (replayed, out of order, stale), or None; commits the clock estimate."""
        if packet.sequence <= self._newest_sequence:
            return "replayed" if packet.sequence in self._recent_set else "out_of_order"
        # After an end-of-stream packet a new stream may begin, its sender time from 0 again (the
        # sequence numbers still increase); within a stream time never runs backwards.
        new_stream = self._ended
        if self._latest is not None and not new_stream and packet.sender_time_s < self._latest.sender_time_s:
            return "out_of_order"
        if self.sync:
            return None
        observed_s = now_s - packet.sender_time_s
        offset_s = observed_s
        if self._offset_s is not None and not new_stream:  # a new stream's clock offset is its own
            offset_s = min(self._offset_s + CLOCK_DRIFT_ALLOWANCE * (now_s - self._offset_wall_s), observed_s)
        if observed_s - offset_s > STALE_DELAY_S:
            return "stale"
        self._offset_s = offset_s
        self._offset_wall_s = now_s
        return None

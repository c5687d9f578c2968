"""The UDP bridge: its wire protocol, its guards (key, validation, replay, staleness), the dead-man,
the wrench replies, a fuzzer, and a stream replayed over UDP driving the same episode as in-process.

Everything runs on loopback with ephemeral ports. Waits have deadlines (a bound, never the
assertion): what is asserted is what the bridge counted or reported. Tests of the dead-man and
staleness give the device a fake clock, so no assertion depends on how fast the machine runs.
"""

from __future__ import annotations

import collections
import hashlib
import hmac
import math
import runpy
import socket
import sys
import threading
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from glovebox_env.devices.protocol import DeviceUnavailableError, MasterSample, sample_action
from glovebox_env.devices.stream import StreamDevice, read_stream, simulated_stream, write_stream
from glovebox_env.devices.udp import (
    DROP_REASONS,
    FLAG_END_OF_STREAM,
    POSE_BODY,
    POSE_MAGIC,
    POSE_PACKET_SIZE,
    WRENCH_BODY,
    WRENCH_MAGIC,
    WRENCH_PACKET_SIZE,
    PacketError,
    UdpDevice,
    normalize_key,
    pack_pose,
    pack_wrench,
    read_key_file,
    unpack_pose,
    unpack_wrench,
)
from glovebox_env.episode import Episode, EpisodeHook
from glovebox_env.errors import ConfigurationError
from glovebox_env.fidelity import fidelity_named

KEY = b"glovebox-udp-test-key-0123456789"
OTHER_KEY = b"not-the-bridge-key-0123456789abc"
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: Bound on every wait [s]: far above what any of them takes, only there so nothing hangs.
DEADLINE_S = 20.0


class FakeClock:
    """A wall clock the test moves by hand [s]."""

    def __init__(self, start_s: float = 1000.0) -> None:
        self.now_s = start_s

    def __call__(self) -> float:
        return self.now_s


def wait_until(predicate, what: str) -> None:
    deadline = time.monotonic() + DEADLINE_S
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"not within {DEADLINE_S} s: {what}")
        time.sleep(0.001)


def wait_received(device: UdpDevice, count: int) -> dict[str, int]:
    wait_until(lambda: device.counters["received"] >= count, f"{count} datagrams received")
    return device.counters


def assert_every_datagram_counted(counters: dict[str, int]) -> None:
    assert counters["received"] == counters["accepted"] + sum(counters[reason] for reason in DROP_REASONS)


def raw_pose(
    key: bytes | None = KEY,
    *,
    magic: bytes = POSE_MAGIC,
    version: int = 1,
    flags: int = 0,
    buttons: int = 0x02,
    reserved: int = 0,
    sequence: int = 1,
    sender_time_s: float = 0.0,
    position_m: tuple[float, float, float] = (0.01, -0.02, 0.03),
    quaternion_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0),
    gripper_closure: float = 0.25,
) -> bytes:
    """A pose packet of any field values, signed with ``key`` (None: the zero tag)."""
    body = POSE_BODY.pack(
        magic,
        version,
        flags,
        buttons,
        reserved,
        sequence,
        sender_time_s,
        *position_m,
        *quaternion_wxyz,
        gripper_closure,
    )
    return body + (bytes(32) if key is None else hmac.new(key, body, hashlib.sha256).digest())


class Client:
    """A driver's socket on loopback."""

    def __init__(self, device: UdpDevice) -> None:
        self.address = device.address
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.bind(("127.0.0.1", 0))
        self.socket.settimeout(DEADLINE_S)

    def send(self, data: bytes) -> None:
        self.socket.sendto(data, self.address)

    def reply(self, key: bytes | None = KEY):
        return unpack_wrench(self.socket.recv(4096), key)

    def close(self) -> None:
        self.socket.close()


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def keyed(clock):
    with UdpDevice(port=0, key=KEY, clock=clock) as device:
        client = Client(device)
        yield device, client
        client.close()


# ---------------------------------------------------------------------- the wire protocol


@pytest.mark.parametrize("key", [None, KEY])
def test_pose_and_wrench_packets_round_trip(key):
    data = pack_pose(
        sequence=2**64 - 1,
        sender_time_s=12.5,
        position_m=np.array([0.1, -0.2, 0.05]),
        quaternion_wxyz=(0.5, 0.5, -0.5, 0.5),
        clutch=True,
        deadman=False,
        gripper_closure=0.75,
        end_of_stream=True,
        key=key,
    )
    assert len(data) == POSE_PACKET_SIZE == 120
    packet = unpack_pose(data, key)
    assert packet.sequence == 2**64 - 1 and packet.sender_time_s == 12.5
    assert packet.position_m == (0.1, -0.2, 0.05) and packet.quaternion_wxyz == (0.5, 0.5, -0.5, 0.5)
    assert packet.clutch and not packet.deadman and packet.gripper_closure == 0.75 and packet.end_of_stream
    assert (data[88:] == bytes(32)) is (key is None)

    wrench = (1.5, -2.0, 3.25, 0.1, -0.2, 0.3)
    reply = pack_wrench(
        sequence=7, simulation_time_s=0.42, wrench_master=wrench, dropped=3, deadman_timed_out=True, key=key
    )
    assert len(reply) == WRENCH_PACKET_SIZE == 112
    decoded = unpack_wrench(reply, key)
    assert decoded.sequence == 7 and decoded.simulation_time_s == 0.42 and decoded.wrench_master == wrench
    assert decoded.dropped == 3 and decoded.deadman_timed_out and not decoded.end_of_stream_received


def test_the_layout_is_the_documented_one():
    data = pack_pose(sequence=0x0102030405060708, sender_time_s=1.0, position_m=(0, 0, 0), quaternion_wxyz=(1, 0, 0, 0))
    assert data[:8] == b"GBXP\x01\x00\x02\x00"  # magic, version, flags, buttons (dead-man), reserved
    assert data[8:16] == bytes([8, 7, 6, 5, 4, 3, 2, 1])  # little-endian uint64
    assert data[16:24] == b"\x00\x00\x00\x00\x00\x00\xf0\x3f"  # little-endian float64 1.0
    assert data[48:56] == data[16:24]  # w = 1.0
    reply = pack_wrench(sequence=1, simulation_time_s=0.0, wrench_master=(0,) * 6, end_of_stream_received=True)
    assert reply[:8] == b"GBXW\x01\x02\x00\x00"


def _valid(**changes) -> bytes:
    return raw_pose(KEY, **changes)


BAD_POSE_PACKETS = {
    "oversized": lambda: _valid() + b"\x00",
    "bad_magic": lambda: raw_pose(KEY, magic=b"GBXW"),
    "bad_version": lambda: raw_pose(KEY, version=2),
    "wrong_size": lambda: _valid()[:-1],
    "wrong_size (empty)": lambda: b"",
    "bad_tag (unsigned)": lambda: raw_pose(None),
    "bad_tag (another key)": lambda: raw_pose(OTHER_KEY),
    "bad_tag (changed after signing)": lambda: _valid()[:30] + bytes([_valid()[30] ^ 0x10]) + _valid()[31:],
    "reserved_bits (flags)": lambda: raw_pose(KEY, flags=0x02),
    "reserved_bits (buttons)": lambda: raw_pose(KEY, buttons=0x06),
    "reserved_bits (reserved byte)": lambda: raw_pose(KEY, reserved=1),
    "not_finite (time)": lambda: raw_pose(KEY, sender_time_s=math.nan),
    "not_finite (position)": lambda: raw_pose(KEY, position_m=(0.0, math.inf, 0.0)),
    "not_finite (quaternion)": lambda: raw_pose(KEY, quaternion_wxyz=(math.nan, 0.0, 0.0, 0.0)),
    "not_finite (gripper)": lambda: raw_pose(KEY, gripper_closure=-math.inf),
    "not_unit_quaternion": lambda: raw_pose(KEY, quaternion_wxyz=(1.01, 0.0, 0.0, 0.0)),
    "not_unit_quaternion (zero)": lambda: raw_pose(KEY, quaternion_wxyz=(0.0, 0.0, 0.0, 0.0)),
    "gripper_range": lambda: raw_pose(KEY, gripper_closure=1.0001),
    "outside_workspace": lambda: raw_pose(KEY, position_m=(0.0, 0.0, -0.2751)),
}


@pytest.mark.parametrize("case", sorted(BAD_POSE_PACKETS))
def test_each_kind_of_bad_pose_packet_is_rejected_with_its_reason(case):
    with pytest.raises(PacketError) as raised:
        unpack_pose(BAD_POSE_PACKETS[case](), KEY)
    assert raised.value.reason == case.split(" ")[0]
    assert raised.value.reason in DROP_REASONS


def test_the_limits_themselves_are_accepted():
    """The bounds of the checks above are the documented ones, not tighter."""
    edge = raw_pose(KEY, position_m=(0.275, -0.275, 0.0), quaternion_wxyz=(1.0009, 0.0, 0.0, 0.0), gripper_closure=1.0)
    assert unpack_pose(edge, KEY).gripper_closure == 1.0
    assert unpack_pose(raw_pose(None), None).deadman
    with pytest.raises(PacketError, match="bad_tag"):
        unpack_pose(raw_pose(KEY), None)  # a signed packet to an unkeyed bridge


def test_bad_wrench_packets_are_rejected_with_their_reason():
    good = pack_wrench(sequence=1, simulation_time_s=0.0, wrench_master=(0,) * 6, key=KEY)
    nan_body = WRENCH_BODY.pack(WRENCH_MAGIC, 1, 0, 0, 1, 0.0, math.nan, 0, 0, 0, 0, 0, 0)
    cases = {
        "oversized": good + b"x",
        "wrong_size": good[:100],
        "bad_magic": b"GBXP" + good[4:],
        "bad_tag": good[:-1] + bytes([good[-1] ^ 1]),
        "not_finite": nan_body + hmac.new(KEY, nan_body, hashlib.sha256).digest(),
    }
    for reason, data in cases.items():
        with pytest.raises(PacketError) as raised:
            unpack_wrench(data, KEY)
        assert raised.value.reason == reason
    assert unpack_wrench(good, KEY).sequence == 1


def test_keys_are_checked_and_read_from_a_file(tmp_path):
    with pytest.raises(ConfigurationError, match="16 bytes"):
        normalize_key(b"short")
    assert normalize_key("sixteen-chars-ok") == b"sixteen-chars-ok"
    path = tmp_path / "bridge.key"
    path.write_bytes(KEY + b"\n")
    assert read_key_file(path) == KEY
    with pytest.raises(ConfigurationError, match="key file"):
        read_key_file(tmp_path / "missing.key")


# ---------------------------------------------------------------------- guards of the device


def test_a_non_loopback_bind_without_a_key_is_refused():
    with pytest.raises(ConfigurationError, match="not a loopback address"):
        UdpDevice(host="0.0.0.0", port=0)
    with pytest.raises(ConfigurationError, match="16 bytes"):
        UdpDevice(host="0.0.0.0", port=0, key=b"too short")


def test_a_port_in_use_is_reported_as_unavailable():
    with UdpDevice(port=0) as device, pytest.raises(DeviceUnavailableError, match="cannot bind"):
        UdpDevice(port=device.address[1])


def test_with_a_key_only_signed_packets_are_accepted():
    with UdpDevice(host="0.0.0.0", port=0, key=KEY) as device:
        assert device.address[0] == "0.0.0.0"
        client = Client(device)
        client.address = ("127.0.0.1", device.address[1])
        for data in (raw_pose(None), raw_pose(OTHER_KEY), BAD_POSE_PACKETS["bad_tag (changed after signing)"]()):
            client.send(data)
        counters = wait_received(device, 3)
        assert counters["bad_tag"] == 3 and counters["accepted"] == 0
        assert device.poll(0.0).deadman is False  # nothing accepted: the resting sample
        client.send(raw_pose(KEY, sequence=5, position_m=(0.05, 0.0, 0.0)))
        reply = client.reply(KEY)  # signed with the bridge's key
        assert reply.sequence == 5 and reply.dropped == 3
        counters = device.counters
        assert counters["accepted"] == 1 and counters["received"] == 4
        assert device.poll(0.0).pose_master[0] == 0.05
        client.close()


def test_replayed_out_of_order_and_stale_packets_are_dropped(keyed, clock):
    device, client = keyed
    client.send(raw_pose(sequence=10, sender_time_s=5.0))
    client.reply()
    client.send(raw_pose(sequence=10, sender_time_s=5.0))  # the same packet again
    client.send(raw_pose(sequence=9, sender_time_s=5.1))  # an older number never accepted
    client.send(raw_pose(sequence=11, sender_time_s=4.9))  # a newer number with an older time
    clock.now_s += 0.5  # the driver's next packet says 0.01 s passed: it spent 0.49 s under way
    client.send(raw_pose(sequence=12, sender_time_s=5.01))
    counters = wait_received(device, 5)
    assert counters["replayed"] == 1 and counters["out_of_order"] == 2 and counters["stale"] == 1
    assert counters["accepted"] == 1
    client.send(raw_pose(sequence=13, sender_time_s=5.5))  # on time again
    assert client.reply().sequence == 13
    assert_every_datagram_counted(device.counters)


def test_an_ended_stream_is_finished_and_a_new_one_may_start_from_time_zero(keyed, clock):
    device, client = keyed
    client.send(raw_pose(sequence=1, sender_time_s=7.0))
    client.reply()
    assert not device.finished
    client.send(raw_pose(sequence=2, sender_time_s=7.01, flags=FLAG_END_OF_STREAM))
    assert client.reply().end_of_stream_received
    assert device.finished
    clock.now_s += 30.0  # the driver starts its next stream half a minute later, its clock from 0
    client.send(raw_pose(sequence=3, sender_time_s=0.0, position_m=(0.05, 0.0, 0.0)))
    assert client.reply().sequence == 3
    assert not device.finished and device.poll(0.0).pose_master[0] == 0.05
    client.send(raw_pose(sequence=4, sender_time_s=-1.0))  # within a stream, time never runs back
    counters = wait_received(device, 4)
    assert counters["out_of_order"] == 1 and counters["accepted"] == 3


# ---------------------------------------------------------------------- the dead-man


def test_silence_releases_the_dead_man_and_a_packet_restores_it(keyed, clock):
    device, client = keyed
    client.send(raw_pose(sequence=1, sender_time_s=0.0, position_m=(0.02, 0.0, 0.0)))
    assert client.reply().deadman_timed_out is False
    assert device.poll(0.0).deadman is True
    clock.now_s += 0.150  # 150 ms without a packet
    wait_until(lambda: device.counters["deadman_timeouts"] == 1, "the silence counted")
    held = device.poll(0.15)
    assert held.deadman is False and held.pose_master[0] == 0.02  # the last pose, the hand off
    client.send(raw_pose(sequence=2, sender_time_s=0.15, position_m=(0.03, 0.0, 0.0)))
    assert client.reply().deadman_timed_out is True  # the driver learns the arm was held
    restored = device.poll(0.16)
    assert restored.deadman is True and restored.pose_master[0] == 0.03
    assert device.counters["deadman_timeouts"] == 1


def test_silence_on_the_wall_clock_releases_the_dead_man():
    with UdpDevice(port=0) as device:
        client = Client(device)
        client.send(raw_pose(None, sequence=1))
        client.reply(None)
        time.sleep(0.150)
        assert device.poll(0.0).deadman is False
        client.close()


def test_a_packet_with_the_dead_man_open_reports_it_open(keyed):
    device, client = keyed
    client.send(raw_pose(sequence=1, buttons=0x01))  # clutch held, dead-man open
    client.reply()
    sample = device.poll(0.0)
    assert sample.clutch is True and sample.deadman is False


def test_before_any_packet_the_device_rests_at_the_centre_with_the_dead_man_released(keyed):
    device, _ = keyed
    sample = device.poll(0.0)
    assert sample.deadman is False and np.array_equal(sample.pose_master, [0, 0, 0, 1, 0, 0, 0])


# ---------------------------------------------------------------------- replies


def test_each_accepted_packet_is_answered_with_the_latest_feedback(keyed):
    device, client = keyed
    rng = np.random.default_rng(5)
    for step in range(20):
        time_s = 0.01 * step
        device.poll(time_s)
        wrench = rng.uniform(-5.0, 5.0, size=6)
        device.feedback(wrench)
        client.send(raw_pose(sequence=100 + step, sender_time_s=time_s))
        reply = client.reply()
        assert reply.sequence == 100 + step
        assert reply.wrench_master == tuple(wrench) and reply.simulation_time_s == time_s
    with pytest.raises(ConfigurationError, match="finite"):
        device.feedback(np.array([0.0, math.nan, 0, 0, 0, 0]))
    assert device.counters["accepted"] == 20


def test_close_stops_the_thread_and_restores_the_switch_interval():
    before = sys.getswitchinterval()
    device = UdpDevice(port=0)
    assert device.alive and sys.getswitchinterval() < before
    device.close()
    device.close()
    assert not device.alive and sys.getswitchinterval() == before


# ---------------------------------------------------------------------- the fuzzer


def test_a_fuzzer_neither_crashes_the_receiver_nor_moves_the_arm(keyed, clock):
    device, client = keyed
    rng = np.random.default_rng(20240611)
    first = 1_000_000
    good = raw_pose(sequence=first, sender_time_s=10.0, position_m=(0.04, 0.05, -0.06), gripper_closure=0.5)
    client.send(good)
    client.reply()
    before = device.poll(10.0)
    clock.now_s += 1.0  # a second passes: packets that claim 10 s are late by ~1 s

    def signed(sequence: int, **changes) -> bytes:
        return raw_pose(sequence=sequence, sender_time_s=changes.pop("sender_time_s", 11.0), **changes)

    def bad_packet(index: int) -> tuple[bytes, str | None]:
        """A bad datagram and its stream reason (None: unpack_pose itself refuses it)."""
        fresh = first + 1 + index
        kind = int(rng.integers(12))
        if kind == 0:
            return rng.bytes(int(rng.integers(0, 400))), None
        if kind == 1:
            length = int(rng.integers(121, 65_000)) if rng.random() < 0.05 else int(rng.integers(121, 2_000))
            return rng.bytes(length), None
        if kind == 2:
            return signed(fresh)[: int(rng.integers(0, POSE_PACKET_SIZE))], None
        if kind == 3:
            data = bytearray(signed(fresh))
            data[int(rng.integers(len(data)))] ^= 1 << int(rng.integers(8))
            return bytes(data), None
        if kind == 4:
            return good, "replayed"
        if kind == 5:
            return signed(first, position_m=(0.1, 0.1, 0.1)), "replayed"
        if kind == 6:
            return signed(int(rng.integers(0, first))), "out_of_order"
        if kind == 7:
            return signed(fresh, sender_time_s=float(rng.uniform(0.0, 9.99))), "out_of_order"
        if kind == 8:
            field = ("sender_time_s", "position_m", "quaternion_wxyz", "gripper_closure")[int(rng.integers(4))]
            value = float(rng.choice([math.nan, math.inf, -math.inf]))
            values = {
                "sender_time_s": value,
                "position_m": (0.0, value, 0.0),
                "quaternion_wxyz": (1.0, 0.0, value, 0.0),
                "gripper_closure": value,
            }
            return signed(fresh, **{field: values[field]}), None
        if kind == 9:
            return signed(fresh, sender_time_s=float(rng.uniform(10.0, 10.5))), "stale"
        if kind == 10:
            variants = (
                {"key": None},  # unsigned
                {"magic": b"GBXX"},
                {"version": int(rng.integers(2, 256))},
                {"flags": int(rng.integers(2, 256))},
                {"buttons": int(rng.integers(4, 256))},
            )
            return raw_pose(sequence=fresh, sender_time_s=11.0, **variants[int(rng.integers(len(variants)))]), None
        choice = int(rng.integers(3))
        if choice == 0:
            direction = rng.normal(size=4)
            norm = rng.uniform(0.0, 0.99) if rng.random() < 0.5 else rng.uniform(1.01, 3.0)
            return signed(fresh, quaternion_wxyz=tuple(direction / np.linalg.norm(direction) * norm)), None
        if choice == 1:
            return signed(fresh, gripper_closure=float(rng.uniform(1.01, 100.0))), None
        return signed(fresh, position_m=(0.0, 0.0, float(rng.uniform(0.3, 1e6)))), None

    expected: collections.Counter[str] = collections.Counter()
    total = 3000
    for index in range(total):
        data, stream_reason = bad_packet(index)
        try:
            unpack_pose(data, KEY)
        except PacketError as error:
            assert stream_reason is None
            expected[error.reason] += 1
        else:
            assert stream_reason is not None  # the generator made no good packet by chance
            expected[stream_reason] += 1
        client.send(data)
        if index % 100 == 99:  # let the receiver catch up: the kernel drops what overflows its buffer
            wait_received(device, 2 + index)
    counters = wait_received(device, 1 + total)

    assert device.alive
    assert counters["received"] == 1 + total and counters["accepted"] == 1
    assert counters["internal_error"] == 0
    assert {reason: counters[reason] for reason in expected} == dict(expected)
    assert set(expected) == set(DROP_REASONS) - {"internal_error"}  # every kind of bad packet came up
    assert_every_datagram_counted(counters)
    after = device.poll(11.0)
    assert np.array_equal(after.pose_master, before.pose_master)  # the arm did not move
    assert after.gripper_closure == before.gripper_closure and after.clutch == before.clutch

    last = raw_pose(sequence=first + 10 * total, sender_time_s=11.0, position_m=(-0.01, 0.0, 0.02))
    client.send(last)
    assert client.reply().sequence == first + 10 * total  # the first reply since the good one
    assert device.counters["accepted"] == 2
    assert np.array_equal(device.poll(11.0).pose_master[:3], [-0.01, 0.0, 0.02])


# ---------------------------------------------------------------------- sync mode, the reference client


def test_a_sync_poll_waits_for_the_stream_and_times_out_into_the_dead_man():
    with UdpDevice(port=0, sync=True, sync_timeout_s=0.05) as device:
        assert device.poll(0.0).deadman is False  # nothing came within the timeout
        client = Client(device)
        for sequence, time_s in enumerate((0.0, 0.01, 0.02)):
            client.send(raw_pose(None, sequence=sequence, sender_time_s=time_s, position_m=(time_s, 0.0, 0.0)))
            client.reply(None)
        assert device.poll(0.0).pose_master[0] == 0.0  # the sample at 0, though two later ones are in
        assert device.poll(0.015).pose_master[0] == 0.01
        waited = device.poll(0.02)  # no packet after 0.02 s comes: the wait times out
        assert waited.deadman is False and waited.pose_master[0] == 0.02
        client.send(raw_pose(None, sequence=3, flags=0x01, sender_time_s=0.03, position_m=(0.03, 0.0, 0.0)))
        client.reply(None)
        assert device.poll(0.05).deadman is True  # after the end of stream: the last sample, no wait
        client.close()


def _pose_stream(path: Path, count: int = 10) -> None:
    times = [0.01 * index for index in range(count)]
    samples = [MasterSample(pose_master=np.array([0.001 * index, 0, 0, 1, 0, 0, 0])) for index in range(count)]
    write_stream(path, times, samples)


def test_the_reference_client_refuses_a_motion_stream(tmp_path, capsys):
    path = tmp_path / "motion.csv"
    write_stream(path, [0.0, 0.01], [MasterSample.resting(), MasterSample.resting()])
    client_main = runpy.run_path(str(EXAMPLES / "udp_replay_client.py"))["main"]
    assert client_main([str(path), "--port", "9"]) == 2
    assert "is a motion stream" in capsys.readouterr().err


def test_the_reference_client_signs_with_a_key_file(tmp_path, capsys):
    stream, key_file = tmp_path / "pose.csv", tmp_path / "bridge.key"
    _pose_stream(stream)
    key_file.write_bytes(KEY + b"\n")
    client_main = runpy.run_path(str(EXAMPLES / "udp_replay_client.py"))["main"]
    with UdpDevice(port=0, key=KEY, sync=True) as device:
        arguments = [str(stream), "--port", str(device.address[1]), "--key-file", str(key_file), "--speed", "100"]
        assert client_main([*arguments, "--first-sequence", "1"]) == 0
        counters = device.counters
        assert device.poll(1.0).pose_master[0] == pytest.approx(0.009)
    assert counters["accepted"] == 10 and counters["received"] == 10
    out = capsys.readouterr().out
    assert "sent 10 pose packets" in out and "10 wrench packets back" in out and "acknowledged" in out


class _JointStates(EpisodeHook):
    def __init__(self) -> None:
        self.states: list[np.ndarray] = []

    def on_start(self, episode: Episode) -> None:
        self.states.append(episode.observation["joint_state"].copy())

    def after_step(self, episode: Episode) -> None:
        self.states.append(episode.observation["joint_state"].copy())


def _drive(device, *, seed: int, steps: int, env_kwargs: dict) -> np.ndarray:
    env = gym.make("Glovebox-v0", task="post_in", **env_kwargs)
    observation, info = env.reset(seed=seed)
    core = env.unwrapped
    recorder = _JointStates()
    episode = Episode(env, observation=observation, info=info, driver=lambda _: np.zeros(9), hooks=[recorder])
    episode.driver = lambda obs: sample_action(
        device.poll(episode.steps * core.dt),  # the env's time at the step's start, as the stream's
        master_pose=obs["master_pose"],
        max_handle_speed_m_s=core.master_params.max_handle_speed_m_s,
        max_handle_rate_rad_s=core.master_params.max_handle_rate_rad_s,
        dt_s=core.dt,
    )
    while not episode.done and episode.steps < steps:
        episode.step()
        device.feedback(episode.observation["feedback_wrench"])
    env.close()
    return np.array(recorder.states)


@pytest.mark.integration
def test_a_stream_replayed_over_udp_drives_the_same_episode_as_in_process(tmp_path):
    seed = 4
    env_kwargs = fidelity_named("fast").env_kwargs()
    times, samples = simulated_stream(task="post_in", seed=seed, kind="pose", max_steps=300, **env_kwargs)
    path = tmp_path / "pose.csv"
    write_stream(path, times, samples)
    times, samples = read_stream(path)  # what the client sends: both runs replay the file's values
    steps = len(samples) + 20  # past the stream's end too
    in_process = _drive(StreamDevice(times, samples), seed=seed, steps=steps, env_kwargs=env_kwargs)

    client_main = runpy.run_path(str(EXAMPLES / "udp_replay_client.py"))["main"]
    results: list[int] = []
    with UdpDevice(port=0, sync=True) as device:
        arguments = [str(path), "--port", str(device.address[1]), "--speed", "50", "--first-sequence", "1"]
        sender = threading.Thread(target=lambda: results.append(client_main(arguments)), daemon=True)
        sender.start()
        over_udp = _drive(device, seed=seed, steps=steps, env_kwargs=env_kwargs)
        sender.join(timeout=DEADLINE_S)
        counters = device.counters
    assert results == [0]
    assert counters["accepted"] == counters["received"] == len(samples)
    assert counters["deadman_timeouts"] == 0
    assert len(in_process) > 100 and in_process.shape == over_udp.shape
    assert np.array_equal(in_process, over_udp)
    assert not np.array_equal(in_process[0], in_process[-1])  # the arm moved: the comparison means something

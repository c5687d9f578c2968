"""Reference driver of the UDP bridge: replays a pose stream to a running ``UdpDevice`` as a haptic master would.

A lab's driver process (Virtuose, Force Dimension, Touch) does what this script does with its
device's readings: one pose packet per device tick, the wrench packets that answer them put on
the handle. The wire protocol is documented in :mod:`glovebox_env.devices.udp`.

Usage:
    python examples/udp_replay_client.py STREAM.csv [--host 127.0.0.1] [--port 47200]
        [--speed 1] [--key-file KEY] [--first-sequence N] [--linger 0.5] [--summary-json PATH]

Start the simulation's side first (a process polling a ``UdpDevice`` bound to that host and
port). The client sends one pose packet per row of the stream file at the row's time divided by
``--speed`` (2: twice as fast; the packets' sender times stay the stream's), the last one marked
end of stream, reads the wrench packets between sends and for ``--linger`` seconds after the
last, and prints a summary: packets sent, wrenches received, the round trip (pose packet sent to
its wrench packet received) at p50 and p99 [ms], the peak force [N] and the bridge's drop count.
``--key-file``: the bridge's shared key (the file's bytes less trailing whitespace); without
one the packets carry the zero tag, which a bridge on 127.0.0.1 without a key accepts.
``--first-sequence``: the first packet's sequence number; by default the Unix time in
microseconds, so a client restarted against a running bridge continues its numbering.

A motion stream (a SpaceMouse's or keyboard's deflections) is refused: the bridge carries a
haptic master's poses (``simulated_stream(..., kind="pose")`` writes one from a simulated person).

A test or benchmark calls :func:`main` with the arguments, or :func:`replay` with the samples.
"""

from __future__ import annotations

import argparse
import json
import math
import select
import socket
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from glovebox_env.devices.protocol import MasterSample
from glovebox_env.devices.stream import read_stream
from glovebox_env.devices.udp import (
    DEFAULT_HOST,
    DEFAULT_PORT,
    PacketError,
    pack_pose,
    read_key_file,
    resolve_address,
    unpack_wrench,
)
from glovebox_env.errors import ConfigurationError


@dataclass
class ReplaySummary:
    """What one replay sent and got back.

    Attributes:
        sent: pose packets sent.
        received: wrench packets received that answer a sent pose packet (one each at most).
        bad_replies: datagrams that were not valid wrench packets, or answered nothing sent.
        round_trips_ms: each answered packet's round trip, send to reply received [ms].
        peak_force_n: the largest force norm in the replies [N].
        bridge_dropped: the bridge's drop count in its last reply.
        end_acknowledged: the end-of-stream packet was answered.
        duration_s: from the first send to the end of the linger [s].
    """

    sent: int = 0
    received: int = 0
    bad_replies: int = 0
    round_trips_ms: list[float] = field(default_factory=list)
    peak_force_n: float = 0.0
    bridge_dropped: int = 0
    end_acknowledged: bool = False
    duration_s: float = 0.0

    def round_trip_ms(self, percentile: float) -> float:
        """The round trip at ``percentile`` (0..100) [ms]; NaN without replies."""
        return float(np.percentile(self.round_trips_ms, percentile)) if self.round_trips_ms else math.nan

    def report(self) -> dict[str, float | int | bool]:
        """The summary's figures (the lists left out), for JSON."""
        figures = {key: value for key, value in asdict(self).items() if key != "round_trips_ms"}
        figures.update(
            lost=self.sent - self.received,
            round_trip_p50_ms=self.round_trip_ms(50),
            round_trip_p99_ms=self.round_trip_ms(99),
            round_trip_max_ms=max(self.round_trips_ms, default=math.nan),
        )
        return figures


def replay(
    times_s: Sequence[float] | np.ndarray,
    samples: Sequence[MasterSample],
    *,
    host: str = DEFAULT_HOST,
    port: int = DEFAULT_PORT,
    key: bytes | None = None,
    speed: float = 1.0,
    first_sequence: int = 0,
    linger_s: float = 0.5,
) -> ReplaySummary:
    """Send the pose samples at their times (divided by ``speed``) and collect the replies.

    ``times_s`` (N,) [s] and ``samples`` (N pose samples) as :func:`read_stream` gives them.
    """
    if not samples or any(sample.pose_master is None for sample in samples):
        raise ConfigurationError("the UDP bridge carries pose samples (a haptic master's), not motion ones")
    if speed <= 0.0:
        raise ConfigurationError(f"--speed must be positive, got {speed}")
    family, address = resolve_address(host, port)
    summary = ReplaySummary()
    sent_at_s: dict[int, float] = {}
    last_sequence = first_sequence + len(samples) - 1
    with socket.socket(family, socket.SOCK_DGRAM) as sock:
        sock.connect(address)  # only the bridge's replies reach this socket
        sock.setblocking(False)

        def receive_until(deadline_s: float) -> None:
            """Read replies until ``deadline_s`` (perf_counter) [s], or all are in after the last send."""
            while True:
                remaining_s = deadline_s - time.perf_counter()
                if remaining_s <= 0.0 or (summary.sent == len(samples) and not sent_at_s):
                    return
                readable, _, _ = select.select([sock], [], [], remaining_s)
                if not readable:
                    return
                try:
                    data = sock.recv(2048)
                except (BlockingIOError, ConnectionRefusedError):
                    continue  # no bridge on the port yet (Linux reports the ICMP error here)
                received_s = time.perf_counter()
                try:
                    reply = unpack_wrench(data, key)
                except PacketError:
                    summary.bad_replies += 1
                    continue
                sent_s = sent_at_s.pop(reply.sequence, None)
                if sent_s is None:
                    summary.bad_replies += 1
                    continue
                summary.received += 1
                summary.round_trips_ms.append((received_s - sent_s) * 1e3)
                summary.peak_force_n = max(summary.peak_force_n, math.hypot(*reply.wrench_master[:3]))
                summary.bridge_dropped = reply.dropped
                summary.end_acknowledged |= reply.sequence == last_sequence and reply.end_of_stream_received

        start_s = time.perf_counter()
        for index, (time_s, sample) in enumerate(zip(times_s, samples, strict=True)):
            receive_until(start_s + (float(time_s) - float(times_s[0])) / speed)
            assert sample.pose_master is not None
            sequence = first_sequence + index
            packet = pack_pose(
                sequence=sequence,
                sender_time_s=float(time_s),
                position_m=sample.pose_master[:3],
                quaternion_wxyz=sample.pose_master[3:],
                clutch=sample.clutch,
                deadman=sample.deadman,
                gripper_closure=sample.gripper_closure,
                end_of_stream=sequence == last_sequence,
                key=key,
            )
            sent_at_s[sequence] = time.perf_counter()
            try:
                sock.send(packet)
            except (BlockingIOError, ConnectionRefusedError):
                del sent_at_s[sequence]  # not sent: counts as lost
            summary.sent += 1
        receive_until(time.perf_counter() + linger_s)
        summary.duration_s = time.perf_counter() - start_s
    return summary


def print_summary(summary: ReplaySummary, speed: float) -> None:
    print(
        f"sent {summary.sent} pose packets (speed {speed:g}), {summary.received} wrench packets back "
        f"({summary.sent - summary.received} lost, {summary.bad_replies} bad) in {summary.duration_s:.2f} s"
    )
    print(f"round trip: p50 {summary.round_trip_ms(50):.3f} ms, p99 {summary.round_trip_ms(99):.3f} ms")
    print(
        f"peak force {summary.peak_force_n:.2f} N; the bridge dropped {summary.bridge_dropped} packets; "
        f"end of stream {'acknowledged' if summary.end_acknowledged else 'not acknowledged'}"
    )


def parse_arguments(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="Replay a pose stream to the glovebox UDP bridge.")
    parser.add_argument("stream", type=Path, help="a pose stream file (CSV, glovebox_env.devices.stream)")
    parser.add_argument("--host", default=DEFAULT_HOST, help="the bridge's address (default: %(default)s)")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help="the bridge's port (default: %(default)s)")
    parser.add_argument("--speed", type=float, default=1.0, help="replay speed factor (default: %(default)s)")
    parser.add_argument("--key-file", type=Path, help="the bridge's shared key")
    parser.add_argument("--first-sequence", type=int, help="first sequence number (default: Unix time in us)")
    parser.add_argument("--linger", type=float, default=0.5, help="wait for replies after the last send [s]")
    parser.add_argument("--summary-json", type=Path, help="also write the summary's figures here")
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    """Replay a stream file to the bridge and print the summary; 0 on success, 2 on a bad stream or key."""
    arguments = parse_arguments(argv)
    try:
        times_s, samples = read_stream(arguments.stream)
        if samples[0].pose_master is None:
            raise ConfigurationError(
                f"{arguments.stream} is a motion stream (a deflection device's); the UDP bridge carries a haptic "
                "master's poses: give a pose stream (simulated_stream(..., kind='pose'))"
            )
        key = None if arguments.key_file is None else read_key_file(arguments.key_file)
        first_sequence = time.time_ns() // 1000 if arguments.first_sequence is None else arguments.first_sequence
        summary = replay(
            times_s,
            samples,
            host=arguments.host,
            port=arguments.port,
            key=key,
            speed=arguments.speed,
            first_sequence=first_sequence,
            linger_s=arguments.linger,
        )
    except ConfigurationError as error:
        print(f"udp_replay_client: {error}", file=sys.stderr)
        return 2
    print_summary(summary, arguments.speed)
    if arguments.summary_json is not None:
        arguments.summary_json.write_text(json.dumps(summary.report(), indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""UDP bridge round trip while the simulation runs: pose packet in, wrench packet out, on loopback.

The main thread runs Glovebox-v0 (task ``post_in``, fidelity ``--fidelity``) paced in real time
at its 100 Hz control rate, driven by a live :class:`~glovebox_env.devices.udp.UdpDevice`: each
env step polls it and gives it the rendered feedback wrench. The reference client
(``examples/udp_replay_client.py``, a separate process as a lab's driver would be) sends a
synthetic 1 kHz pose stream (a slow Lissajous of the handle within +-5 cm of the workspace
centre, a small rotation about z, the dead-man closed) for ``--seconds`` and measures each
packet's round trip, from its send to the answering wrench packet's arrival. ``--signed``: with
a shared key (HMAC on both sides). ``--no-sim``: the main thread idles, for comparison.

Reported: round trip p50 / p99 / max [ms] (target: p99 <= 2 ms), packets lost (sent less
answered), the bridge's counters, and how well the simulation kept real time (steps, ticks that
overran their 10 ms, the mean step cost).

Usage: python benchmarks/udp_round_trip.py [--seconds 10] [--fidelity reference|fast] [--signed] [--no-sim]
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import glovebox_env  # noqa: F401  (registers Glovebox-v0)
from glovebox_env.devices.protocol import MasterSample, sample_action
from glovebox_env.devices.stream import write_stream
from glovebox_env.devices.udp import COUNTERS, UdpDevice
from glovebox_env.episode import Episode
from glovebox_env.fidelity import FIDELITIES, fidelity_named

CLIENT = Path(__file__).resolve().parents[1] / "examples" / "udp_replay_client.py"
KEY = b"udp-round-trip-benchmark-key-0123"


def lissajous_stream(seconds: float, rate_hz: float) -> tuple[np.ndarray, list[MasterSample]]:
    """A smooth handle motion sampled at ``rate_hz`` [Hz] for ``seconds`` [s]: times (N,) [s] and pose samples."""
    times_s = np.arange(round(seconds * rate_hz)) / rate_hz
    samples = []
    for time_s in times_s:
        position_m = 0.05 * np.sin(2 * np.pi * np.array([0.20, 0.13, 0.17]) * time_s) * np.array([1.0, 1.0, 0.5])
        half_angle_rad = 0.5 * 0.2 * np.sin(2 * np.pi * 0.1 * time_s)
        quaternion = np.array([np.cos(half_angle_rad), 0.0, 0.0, np.sin(half_angle_rad)])
        samples.append(MasterSample(pose_master=np.concatenate([position_m, quaternion]), deadman=True))
    return times_s, samples


def make_env(fidelity: str) -> gym.Env:
    """Glovebox-v0 on ``post_in``, stepped once: its compiled tick is loaded before the clock runs."""
    env = gym.make("Glovebox-v0", task="post_in", **fidelity_named(fidelity).env_kwargs())
    env.reset(seed=0)
    env.step(np.zeros(9))
    return env


def run_simulation(env: gym.Env, device: UdpDevice, client: subprocess.Popen[bytes], seed: int) -> dict[str, float]:
    """Step ``env`` in real time, driven by ``device``, until ``client`` exits; its pacing figures."""
    core: Any = env.unwrapped
    params = core.master_params
    steps = late = 0
    step_cost_s = 0.0

    def new_episode() -> Episode:
        observation, info = env.reset(seed=seed)
        episode = Episode(env, observation=observation, info=info, driver=lambda _: np.zeros(9))
        episode.driver = lambda obs: sample_action(
            device.poll(episode.steps * core.dt),
            master_pose=obs["master_pose"],
            max_handle_speed_m_s=params.max_handle_speed_m_s,
            max_handle_rate_rad_s=params.max_handle_rate_rad_s,
            dt_s=core.dt,
        )
        return episode

    episode = new_episode()
    start_s = time.perf_counter()
    while client.poll() is None:
        began_s = time.perf_counter()
        if episode.done:
            episode = new_episode()
        episode.step()
        device.feedback(episode.observation["feedback_wrench"])
        steps += 1
        now_s = time.perf_counter()
        step_cost_s += now_s - began_s
        due_s = start_s + steps * core.dt
        if now_s > due_s:
            late += 1
        else:
            time.sleep(due_s - now_s)
    env.close()
    return {"steps": steps, "late": late, "step_cost_ms": 1e3 * step_cost_s / max(steps, 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=10.0, help="length of the client's stream [s] (default 10)")
    parser.add_argument("--rate", type=float, default=1000.0, help="the client's packet rate [Hz] (default 1000)")
    parser.add_argument("--fidelity", choices=list(FIDELITIES), default="reference", help="simulation fidelity")
    parser.add_argument("--signed", action="store_true", help="HMAC-sign the packets (a shared key)")
    parser.add_argument("--no-sim", action="store_true", help="the main thread idles instead of simulating")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as folder:
        stream, summary_path, key_file = Path(folder, "poses.csv"), Path(folder, "summary.json"), Path(folder, "key")
        times_s, samples = lissajous_stream(args.seconds, args.rate)
        write_stream(stream, times_s.tolist(), samples)
        key_file.write_bytes(KEY)
        env = None if args.no_sim else make_env(args.fidelity)
        with UdpDevice(port=0, key=KEY if args.signed else None) as device:
            command = [sys.executable, str(CLIENT), str(stream), "--port", str(device.address[1])]
            command += ["--summary-json", str(summary_path), "--first-sequence", "1"]
            command += ["--key-file", str(key_file)] if args.signed else []
            client = subprocess.Popen(command, stdout=subprocess.DEVNULL)
            if env is None:
                client.wait()
                pacing = None
            else:
                pacing = run_simulation(env, device, client, args.seed)
            counters = device.counters
        if client.returncode != 0:
            raise SystemExit(f"the client failed (exit {client.returncode})")
        summary = json.loads(summary_path.read_text())

    print(
        f"UDP bridge round trip, {datetime.date.today().isoformat()}, {platform.node()}: "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
        f"{platform.system()} {platform.release()}"
    )
    main_thread = "idle" if args.no_sim else f"Glovebox-v0 post_in, fidelity {args.fidelity}, paced at 100 Hz"
    print(
        f"main thread: {main_thread}; client: {CLIENT.name} at {args.rate:g} Hz for {args.seconds:g} s "
        f"(subprocess, {'signed' if args.signed else 'unsigned'}), loopback"
    )
    rows = [
        ("pose packets sent", f"{summary['sent']}"),
        ("wrench packets back", f"{summary['received']}"),
        ("lost (sent - answered)", f"{summary['lost']}"),
        ("round trip p50 [ms]", f"{summary['round_trip_p50_ms']:.3f}"),
        ("round trip p99 [ms]", f"{summary['round_trip_p99_ms']:.3f}"),
        ("round trip max [ms]", f"{summary['round_trip_max_ms']:.3f}"),
        ("peak force [N]", f"{summary['peak_force_n']:.2f}"),
    ]
    if pacing is not None:
        rows += [
            ("env steps (ticks overran)", f"{pacing['steps']} ({pacing['late']})"),
            ("env step cost, mean [ms]", f"{pacing['step_cost_ms']:.2f}"),
        ]
    rows += [(f"counter {name}", str(counters[name])) for name in COUNTERS if counters[name] or name == "accepted"]
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"  {name:<{width}}  {value:>10}")
    print("target: round trip p99 <= 2 ms")


if __name__ == "__main__":
    main()

"""The teleop loop's real-time margin on one core: recogniser and assist live, against the wall clock.

``glovebox teleop`` steps Glovebox-v0 at 100 Hz in real time; each tick polls the device, steps
the env (its haptic loop inside), runs the online recogniser and the assist (arbiter and
Pinocchio completer), and hands the rendered wrench back. A tick must finish well inside its
10 ms, or the pacing falls behind the person. This benchmark pins the process to one core
(torch on one thread) and runs, per task, a simulated person's device stream from the effort
study (persona steady, each condition's own):

* ``intent`` and ``belief``: the session with that assist, unpaced, every tick timed, driven by
  the stream of the study's episode in that condition (the person rests while the assist drives);
* ``none``: the session without an assist (the recogniser still runs, for the display), driven
  by the unassisted episode's stream;
* ``raw mj_step``: the env's own MjModel stepped the same simulated time with
  ``mj_step(model, data, nstep=substeps)`` per env step and no Python between (the engine alone);
* ``paced``: the first task with the intent assist held to the wall clock as the command does,
  counting ticks that started more than one step late.

Reported per configuration: the real-time factor (simulated time over compute time; the goal
is at least 3x) and the tick's p50, p99 and max compute time [ms] against the 10 ms budget.

Usage: python benchmarks/teleop_realtime_margin.py [--tasks post_in,place_floor,return_sensor]
       [--fidelity reference] [--seed 4]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time

import gymnasium as gym
import mujoco
import numpy as np
import torch

import glovebox_env  # noqa: F401  (registers Glovebox-v0)
from agents.autocomplete.arbiter import load_arbiter_params
from agents.autocomplete.shipped import SHIPPED_ARBITER_PATH, SHIPPED_MODEL_PATH
from agents.episode.effort_episode import run_episode
from agents.episode.hooks import RecognizerSource
from agents.teleop.session import RealTimePacer, TeleopConfig, TeleopSession
from glovebox_env.devices.stream import StreamDevice, StreamRecorder
from glovebox_env.fidelity import fidelity_named
from glovebox_env.operators import NAMED_PERSONAS
from intent.model import IntentModel
from intent.online import OnlineRecognizer

#: The session's assist -> the study's condition whose person's stream drives it.
CONDITION = {"intent": "intent", "belief": "belief", "none": "unassisted"}


def study_stream(task: str, assist: str, *, seed: int, fidelity: str) -> StreamDevice:
    """The device stream of the study's episode with that assist (persona steady).

    With an assist the person rests while it drives; without, the person drives alone.
    """
    recorder = StreamRecorder()
    run_episode(
        task=task,
        persona=NAMED_PERSONAS["steady"],
        condition=CONDITION[assist],
        seed=seed,
        intent=RecognizerSource(OnlineRecognizer(IntentModel.load(SHIPPED_MODEL_PATH))),
        arbiter_params=load_arbiter_params(SHIPPED_ARBITER_PATH),
        fidelity=fidelity,
        watchers=[recorder],
    )
    return StreamDevice(np.asarray(recorder.times_s), recorder.samples)


def session_ticks(
    task: str, assist: str, device: StreamDevice, *, seed: int, fidelity: str, paced: bool = False
) -> tuple[np.ndarray, int, bool]:
    """Each tick's compute time [s] of one trial, the late ticks (paced), and whether the task succeeded."""
    config = TeleopConfig(task=task, assist=assist, seed=seed, fidelity=fidelity)
    # A first session's first steps load the compiled kernels and warm the caches: not timed.
    with TeleopSession(config, StreamDevice(device.times_s, device.samples)) as warm_up:
        warm_up.start_trial()
        for _ in range(5):
            warm_up.step()
    with TeleopSession(config, device) as session:
        pacer = RealTimePacer(session.dt_s, sleep=time.sleep if paced else lambda _: None)
        result = session.run_trial(pacer=pacer)
        return np.asarray(pacer.timing.compute_s), pacer.timing.late_ticks if paced else 0, result.success


def raw_engine_ticks(task: str, steps: int, *, seed: int, fidelity: str) -> np.ndarray:
    """mj_step on the env's model for ``steps`` env steps' worth of physics, timed per env step [s]."""
    env = gym.make("Glovebox-v0", task=task, disable_env_checker=True, **fidelity_named(fidelity).env_kwargs())
    env.reset(seed=seed)
    core = env.unwrapped
    model, data = core.physics.model, core.physics.data  # type: ignore[attr-defined]
    substeps = round(core.dt / model.opt.timestep)  # type: ignore[attr-defined]
    mujoco.mj_step(model, data, nstep=substeps)
    times = np.empty(steps)
    for index in range(steps):
        start = time.perf_counter()
        mujoco.mj_step(model, data, nstep=substeps)
        times[index] = time.perf_counter() - start
    env.close()
    return times


def row(name: str, ticks_s: np.ndarray, dt_s: float, extra: str = "") -> str:
    ms = ticks_s * 1e3
    factor = len(ticks_s) * dt_s / float(ticks_s.sum())
    return (
        f"| {name} | {len(ticks_s)} | **{factor:.1f}x** | {np.percentile(ms, 50):.2f} | "
        f"{np.percentile(ms, 99):.2f} | {ms.max():.2f} | {extra} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", default="post_in,place_floor,return_sensor", help="comma-separated tasks")
    parser.add_argument("--fidelity", default="reference", help="simulation fidelity (default reference)")
    parser.add_argument("--seed", type=int, default=4, help="start-state seed (default 4)")
    args = parser.parse_args()
    core_id = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core_id})
    torch.set_num_threads(1)
    tasks = [name.strip() for name in args.tasks.split(",") if name.strip()]
    dt_s = 0.01
    print(
        f"teleop real-time margin, {datetime.date.today()}, {platform.node()}: {platform.machine()}, "
        f"{os.cpu_count()} CPUs (pinned to core {core_id}, torch 1 thread), Python {platform.python_version()}, "
        f"fidelity {args.fidelity}"
    )
    print("\n| loop | ticks | real-time factor | tick p50 [ms] | tick p99 [ms] | tick max [ms] | |")
    print("|---|---|---|---|---|---|---|")
    totals: dict[str, list[np.ndarray]] = {"intent": [], "belief": [], "none": [], "raw mj_step": []}
    for task in tasks:
        for assist in ("intent", "belief", "none"):
            device = study_stream(task, assist, seed=args.seed, fidelity=args.fidelity)
            ticks, _, success = session_ticks(task, assist, device, seed=args.seed, fidelity=args.fidelity)
            totals[assist].append(ticks)
            print(row(f"{task}, assist {assist}", ticks, dt_s, "success" if success else "not done"))
        raw = raw_engine_ticks(task, len(totals["intent"][-1]), seed=args.seed, fidelity=args.fidelity)
        totals["raw mj_step"].append(raw)
        print(row(f"{task}, raw mj_step", raw, dt_s))
    for name, parts in totals.items():
        print(row(f"**all tasks, {name}**", np.concatenate(parts), dt_s))
    device = study_stream(tasks[0], "intent", seed=args.seed, fidelity=args.fidelity)
    ticks, late, success = session_ticks(tasks[0], "intent", device, seed=args.seed, fidelity=args.fidelity, paced=True)
    print(row(f"{tasks[0]}, assist intent, paced to the wall clock", ticks, dt_s, f"{late} late ticks"))


if __name__ == "__main__":
    main()

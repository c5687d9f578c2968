"""Dataset generation speed: simulated seconds per wall-clock second, per core.

Runs whole trials of each preset in one process (``glovebox_env.datasets.generation.run_trial``, the
function the ``glovebox generate`` workers run) at each fidelity
(:data:`~glovebox_env.fidelity.FIDELITIES`) and reports simulated time over wall time, after one
untimed trial of the preset (a worker pays for loading the compiled haptic loop and hotspot fit
once, at its first trial, not per trial). Each preset's trials run ``--rounds`` times and the
fastest round counts (as timeit does: this shared machine's load only ever slows a round). For
scale it also times raw ``mj_step`` at each fidelity's physics timestep on the same model, from
the home keyframe with the arm still, the fastest of three runs just before each preset (a
shared machine's speed drifts within a run), and gives each preset's rate as a ratio to that.
The operators run at each ``--variability`` level (data 1 has no operator: one level).

An episode's own ``mj_step`` calls cost more than that baseline's (contacts, a grasped
payload, an arm in motion), so each preset's row also gives, from MuJoCo's own timer of
``mj_step`` (``MjData.timer[mjTIMER_STEP]``) in the timed round: the physics share of the
wall time, and the **physics ceiling**, the ratio to raw ``mj_step`` the preset would reach if
everything around its physics cost nothing (raw ``mj_step``'s time per simulated second over
the episodes' own).

Usage: python benchmarks/generation_speed.py [--trials 2] [--rounds 3] [--fidelity reference,fast]
       [--variability low,realistic]
"""

from __future__ import annotations

import argparse
import time

import mujoco

from glovebox_env.datasets.generation import run_trial, trial_specs
from glovebox_env.episode import Episode, EpisodeHook
from glovebox_env.fidelity import Fidelity, fidelity_named
from glovebox_env.sim.physics import GloveboxPhysics

PRESETS = ("data1", "data2", "data3")


class PhysicsTimer(EpisodeHook):
    """Sums the wall time MuJoCo itself measured in ``mj_step`` over the episodes it watches [s].

    Counted from each episode's start, after the env's reset: the steps a task's reset takes to
    settle its scene are not the episode's.
    """

    def __init__(self) -> None:
        self.started: list[tuple[mujoco.MjData, float]] = []

    def on_start(self, episode: Episode) -> None:
        data = episode.core.physics.data
        self.started.append((data, _step_seconds(data)))

    @property
    def seconds(self) -> float:
        """``mj_step``'s wall time in every watched episode since its start [s]."""
        return sum(_step_seconds(data) - start for data, start in self.started)


def _step_seconds(data: mujoco.MjData) -> float:
    """MuJoCo's own running total of ``mj_step``'s wall time in ``data`` [s] (a reset zeroes it)."""
    return float(data.timer[mujoco.mjtTimer.mjTIMER_STEP].duration)


def raw_real_time_factor(fidelity: Fidelity, *, steps: int = 20000, runs: int = 3) -> float:
    """Simulated s per wall s of bare ``mj_step`` from the home keyframe at ``fidelity``'s physics, fastest of ``runs``."""
    timestep_s = fidelity.clocks.physics_timestep_s
    physics = GloveboxPhysics(timestep_s=timestep_s, sleep_resting_bodies=fidelity.sleep_resting_bodies)
    best_wall = float("inf")
    for _ in range(runs):
        physics.reset_to_home()
        physics.forward()
        start = time.perf_counter()
        mujoco.mj_step(physics.model, physics.data, steps)
        best_wall = min(best_wall, time.perf_counter() - start)
    return steps * timestep_s / best_wall


def preset_real_time_factor(
    preset: str, *, trials: int, fidelity: str, rounds: int, variability: str = "low"
) -> tuple[int, float, float, float]:
    """(trials, simulated s, wall s, mj_step's s) of the fastest round of whole trials of ``preset``."""
    specs = trial_specs(preset, trials=trials, seed=0, fidelity=fidelity, variability=variability)[: max(trials, 2)]
    run_trial(trial_specs(preset, trials=1, seed=1, fidelity=fidelity, variability=variability)[0])  # warm-up
    simulated, best_wall, best_physics = 0.0, float("inf"), 0.0
    for _ in range(rounds):
        simulated = 0.0
        timer = PhysicsTimer()
        start = time.perf_counter()
        for spec in specs:
            for recorded in run_trial(spec, hooks=[timer]):
                simulated += float(recorded.manifest["duration_s"])
        wall = time.perf_counter() - start
        if wall < best_wall:
            best_wall, best_physics = wall, timer.seconds
    return len(specs), simulated, best_wall, best_physics


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=2, help="trials per preset (default 2)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds per preset, the fastest counts (default 3)")
    parser.add_argument("--fidelity", default="reference,fast", help="comma-separated fidelities")
    parser.add_argument("--variability", default="low,realistic", help="comma-separated operator variability levels")
    args = parser.parse_args()
    fidelities = args.fidelity.split(",")
    levels = args.variability.split(",")
    table: dict[tuple[str, str], list[str]] = {}
    ceilings: dict[tuple[str, str], list[str]] = {}
    for fidelity in fidelities:
        settings = fidelity_named(fidelity)
        print(
            f"{fidelity}: raw mj_step at {settings.clocks.physics_timestep_s * 1e3:g} ms "
            f"(sleeping bodies: {settings.sleep_resting_bodies}), timed before each preset"
        )
        for level in levels:
            table[fidelity, level], ceilings[fidelity, level], raws = [], [], []
            for preset in PRESETS:
                if preset == "data1" and level != levels[0]:  # no operator: the first level's figure stands
                    table[fidelity, level].append(table[fidelity, levels[0]][1])  # [0]: its raw mj_step
                    ceilings[fidelity, level].append(ceilings[fidelity, levels[0]][0])
                    continue
                # Just before the preset: a shared machine's speed drifts within a run.
                raw = raw_real_time_factor(settings)
                raws.append(raw)
                count, simulated, wall, physics = preset_real_time_factor(
                    preset, trials=args.trials, fidelity=fidelity, rounds=args.rounds, variability=level
                )
                rate = simulated / wall
                ceiling = simulated / physics / raw
                print(
                    f"{fidelity}, {level}: {preset}: raw mj_step {raw:.1f}x; {count} trials, {simulated:.0f} s "
                    f"simulated in {wall:.1f} s wall: {rate:.1f}x real time per core, {rate / raw:.2f} of raw "
                    f"mj_step; mj_step {physics:.1f} s ({physics / wall:.0%} of the wall time), physics ceiling "
                    f"{ceiling:.2f} of raw mj_step"
                )
                table[fidelity, level].append(f"{rate:.1f}x ({rate / raw:.2f})")
                ceilings[fidelity, level].append(f"{physics / wall:.0%} / {ceiling:.2f}")
            table[fidelity, level].insert(0, f"{min(raws):.1f}-{max(raws):.1f}x")
    print("\n| fidelity | variability | raw mj_step | " + " | ".join(PRESETS) + " (ratio to raw) |")
    print("|---" * (len(PRESETS) + 3) + "|")
    for (fidelity, level), cells in table.items():
        print(f"| {fidelity} | {level} | " + " | ".join(cells) + " |")
    print(
        "\n| fidelity | variability | "
        + " | ".join(PRESETS)
        + " (mj_step's share of the wall time / physics ceiling) |"
    )
    print("|---" * (len(PRESETS) + 2) + "|")
    for (fidelity, level), cells in ceilings.items():
        print(f"| {fidelity} | {level} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

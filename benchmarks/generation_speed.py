"""Dataset generation speed: simulated seconds per wall-clock second, per core.

Runs whole trials of each preset in one process (``glovebox_env.datasets.generation.run_trial``, the
function the ``glovebox generate`` workers run) at each fidelity
(:data:`~glovebox_env.fidelity.FIDELITIES`) and reports simulated time over wall time, after one
untimed trial of the preset (a worker pays for loading the compiled haptic loop and hotspot fit
once, at its first trial, not per trial). Each preset's trials run ``--rounds`` times and the
fastest round counts (as timeit does: this shared machine's load only ever slows a round). For
scale
it also times raw ``mj_step`` at each fidelity's physics timestep on the same model, from the
home keyframe with the arm still, and gives each preset's rate as a ratio to it. The operators
run at each ``--variability`` level (data 1 has no operator: one level).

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
    """Sums the wall time MuJoCo itself measured in ``mj_step`` over the episodes it watches [s]."""

    def __init__(self) -> None:
        self.data: list[mujoco.MjData] = []

    def on_start(self, episode: Episode) -> None:
        self.data.append(episode.core.physics.data)

    @property
    def seconds(self) -> float:
        """``mj_step``'s wall time in every watched episode since its reset (which zeroes the timer) [s]."""
        return sum(data.timer[mujoco.mjtTimer.mjTIMER_STEP].duration for data in self.data)


def raw_real_time_factor(fidelity: Fidelity, *, steps: int = 20000) -> float:
    """Simulated s per wall s of bare ``mj_step`` from the home keyframe at ``fidelity``'s physics."""
    timestep_s = fidelity.clocks.physics_timestep_s
    physics = GloveboxPhysics(timestep_s=timestep_s, sleep_resting_bodies=fidelity.sleep_resting_bodies)
    physics.reset_to_home()
    physics.forward()
    start = time.perf_counter()
    mujoco.mj_step(physics.model, physics.data, steps)
    return steps * timestep_s / (time.perf_counter() - start)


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
        raw = raw_real_time_factor(settings)
        print(
            f"{fidelity}: raw mj_step at {settings.clocks.physics_timestep_s * 1e3:g} ms "
            f"(sleeping bodies: {settings.sleep_resting_bodies}): {raw:.1f} simulated s per wall s"
        )
        for level in levels:
            table[fidelity, level] = [f"{raw:.1f}x"]
            ceilings[fidelity, level] = []
            for preset in PRESETS:
                if preset == "data1" and level != levels[0]:  # no operator: the first level's figure stands
                    table[fidelity, level].append(table[fidelity, levels[0]][1])
                    ceilings[fidelity, level].append(ceilings[fidelity, levels[0]][0])
                    continue
                count, simulated, wall, physics = preset_real_time_factor(
                    preset, trials=args.trials, fidelity=fidelity, rounds=args.rounds, variability=level
                )
                rate = simulated / wall
                ceiling = simulated / physics / raw
                print(
                    f"{fidelity}, {level}: {preset}: {count} trials, {simulated:.0f} s simulated in {wall:.1f} s wall: "
                    f"{rate:.1f}x real time per core, {rate / raw:.2f} of raw mj_step; mj_step {physics:.1f} s "
                    f"({physics / wall:.0%} of the wall time), physics ceiling {ceiling:.2f} of raw mj_step"
                )
                table[fidelity, level].append(f"{rate:.1f}x ({rate / raw:.2f})")
                ceilings[fidelity, level].append(f"{physics / wall:.0%} / {ceiling:.2f}")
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

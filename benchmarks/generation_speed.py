"""Dataset generation speed: simulated seconds per wall-clock second, per core.

Runs whole trials of each preset in one process (``glovebox_env.generation.run_trial``, the
function the ``glovebox generate`` workers run) and reports simulated time over wall time. For
scale it also times raw ``mj_step`` at the env's physics timestep on the same model (the
ceiling any generator on this model and timestep has).

Usage: python benchmarks/generation_speed.py [--trials 2]
"""

from __future__ import annotations

import argparse
import time

import mujoco

from glovebox_env.clocks import Clocks
from glovebox_env.generation import run_trial, trial_specs
from glovebox_env.physics import GloveboxPhysics


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=2, help="trials per preset (default 2)")
    args = parser.parse_args()

    physics = GloveboxPhysics()
    physics.reset_to_home()
    physics.forward()
    steps = 20000
    start = time.perf_counter()
    mujoco.mj_step(physics.model, physics.data, steps)
    raw = steps * Clocks().physics_timestep_s / (time.perf_counter() - start)
    print(f"raw mj_step at {Clocks().physics_timestep_s * 1e3:g} ms: {raw:.1f} simulated s per wall s")

    for preset in ("data1", "data2", "data3"):
        specs = trial_specs(preset, trials=args.trials, seed=0)[: max(args.trials, 2)]
        simulated = 0.0
        start = time.perf_counter()
        for spec in specs:
            for recorded in run_trial(spec):
                simulated += float(recorded.manifest["duration_s"])
        wall = time.perf_counter() - start
        print(
            f"{preset}: {len(specs)} trials, {simulated:.0f} s simulated in {wall:.1f} s wall: "
            f"{simulated / wall:.1f}x real time per core"
        )


if __name__ == "__main__":
    main()

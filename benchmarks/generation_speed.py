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
the episodes' own). Beside it, the time inside the haptic loop (``TeleopLoop.run``: the compiled
ticks with their physics and the Python that hands them their inputs) gives the **loop
ceiling**, the ratio the preset would reach if everything outside that loop (the env's
bookkeeping, the operator, the recorder) cost nothing. A last table splits the episodes' and
the raw run's ``mj_step`` into MuJoCo's stages (its per-stage timers, :data:`STAGES`), with the
mean number of active contacts and of constraint-solver iterations: where the episodes' physics
costs more than the raw run's. Those samples are taken after each env step in the timed rounds, which adds about a microsecond
to each 10 ms step (under 0.5 % of one at ``fast``).

Usage: python benchmarks/generation_speed.py [--trials 2] [--rounds 3] [--fidelity reference,fast]
       [--variability low,realistic]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import mujoco

from glovebox_env.datasets.generation import run_trial, trial_specs
from glovebox_env.episode import Episode, EpisodeHook
from glovebox_env.fidelity import Fidelity, fidelity_named
from glovebox_env.haptics.teleop import OperatorInput, TeleopLoop
from glovebox_env.sim.physics import GloveboxPhysics

PRESETS = ("data1", "data2", "data3")


#: MuJoCo's timers of the parts of ``mj_step``, as the stages table names them. The position
#: stage's four (kinematics, inertia, collision, constraint set-up), then velocity, actuation, the
#: constraint solver and the integrator; what ``mj_step`` spends beyond them (accelerations,
#: sensors, checks) is the table's "rest".
STAGES: dict[str, tuple[mujoco.mjtTimer, ...]] = {
    "kinematics": (mujoco.mjtTimer.mjTIMER_POS_KINEMATICS,),
    "inertia": (mujoco.mjtTimer.mjTIMER_POS_INERTIA,),
    "collision": (mujoco.mjtTimer.mjTIMER_POS_COLLISION,),
    "constraint set-up": (mujoco.mjtTimer.mjTIMER_POS_MAKE, mujoco.mjtTimer.mjTIMER_POS_PROJECT),
    "velocity": (mujoco.mjtTimer.mjTIMER_VELOCITY,),
    "actuation": (mujoco.mjtTimer.mjTIMER_ACTUATION,),
    "solver": (mujoco.mjtTimer.mjTIMER_CONSTRAINT,),
    "integration": (mujoco.mjtTimer.mjTIMER_ADVANCE,),
}
_TIMERS = (mujoco.mjtTimer.mjTIMER_STEP, *(timer for timers in STAGES.values() for timer in timers))


@dataclass
class PhysicsProfile:
    """What MuJoCo measured in a run of ``mj_step`` calls.

    Attributes:
        steps: ``mj_step`` calls.
        seconds: MuJoCo's wall time of the calls [s].
        stage_seconds: of that, each of :data:`STAGES` [s].
        contacts: mean active contacts, sampled after each env step (or each chunk of bare steps).
        solver_iterations: mean iterations of the constraint solver at the same samples (the
            largest over the step's constraint islands).
    """

    steps: int
    seconds: float
    stage_seconds: dict[str, float]
    contacts: float
    solver_iterations: float

    def per_step_us(self) -> dict[str, float]:
        """Microseconds per ``mj_step`` call: "step", each stage, and "rest"."""
        per_step = {"step": 1e6 * self.seconds / self.steps}
        per_step.update({stage: 1e6 * seconds / self.steps for stage, seconds in self.stage_seconds.items()})
        per_step["rest"] = per_step["step"] - sum(per_step[stage] for stage in STAGES)
        return per_step


def _timer_totals(data: mujoco.MjData) -> tuple[int, dict[mujoco.mjtTimer, float]]:
    """(mj_step calls, each of _TIMERS' running total [s]) in ``data`` (a reset zeroes them)."""
    return int(data.timer[mujoco.mjtTimer.mjTIMER_STEP].number), {t: float(data.timer[t].duration) for t in _TIMERS}


class _ProfileSamples:
    """The timers' totals at a start, and contact and solver samples from then on."""

    def __init__(self, data: mujoco.MjData) -> None:
        self.data = data
        self.start = _timer_totals(data)
        self.contacts: list[int] = []
        self.iterations: list[int] = []
        self._solver_niter = data.solver_niter  # one view, read at each sample

    def sample(self) -> None:
        """The active contacts and the solver's iterations (the largest over its islands) of the last step."""
        data = self.data
        self.contacts.append(data.ncon)
        self.iterations.append(max(self._solver_niter[: max(data.nisland, 1)].tolist()))


def _profile(runs: list[_ProfileSamples]) -> PhysicsProfile:
    """The timers' increase since each run's start, summed, and the runs' mean samples."""
    steps, seconds = 0, dict.fromkeys(_TIMERS, 0.0)
    for run in runs:
        now_steps, now = _timer_totals(run.data)
        steps += now_steps - run.start[0]
        for timer in _TIMERS:
            seconds[timer] += now[timer] - run.start[1][timer]
    contacts = [count for run in runs for count in run.contacts]
    iterations = [count for run in runs for count in run.iterations]
    return PhysicsProfile(
        steps=steps,
        seconds=seconds[mujoco.mjtTimer.mjTIMER_STEP],
        stage_seconds={stage: sum(seconds[timer] for timer in timers) for stage, timers in STAGES.items()},
        contacts=sum(contacts) / max(len(contacts), 1),
        solver_iterations=sum(iterations) / max(len(iterations), 1),
    )


class PhysicsTimer(EpisodeHook):
    """What MuJoCo itself measured in ``mj_step`` over the episodes it watches (:class:`PhysicsProfile`).

    Counted from each episode's start, after the env's reset: the steps a task's reset takes to
    settle its scene are not the episode's. Contacts and solver iterations are sampled after each
    env step, so they describe one physics step in each control step, the last.
    """

    def __init__(self) -> None:
        self.runs: list[_ProfileSamples] = []

    def on_start(self, episode: Episode) -> None:
        self.runs.append(_ProfileSamples(episode.core.physics.data))

    def after_step(self, episode: Episode) -> None:
        self.runs[-1].sample()

    @property
    def profile(self) -> PhysicsProfile:
        """The watched episodes' ``mj_step`` calls since their starts."""
        return _profile(self.runs)


@contextmanager
def haptic_loop_seconds() -> Iterator[list[float]]:
    """Within the block, the wall time of every ``TeleopLoop.run`` call adds up in the yielded ``[seconds]``.

    Two clock reads per env step, well under a microsecond of one.
    """
    total = [0.0]
    original = TeleopLoop.run

    def timed(self: TeleopLoop, operator: OperatorInput) -> None:
        start = time.perf_counter()
        original(self, operator)
        total[0] += time.perf_counter() - start

    TeleopLoop.run = timed  # type: ignore[method-assign]
    try:
        yield total
    finally:
        TeleopLoop.run = original  # type: ignore[method-assign]


def raw_real_time_factor(
    fidelity: Fidelity, *, steps: int = 20000, runs: int = 3, chunk: int = 50
) -> tuple[float, PhysicsProfile]:
    """Bare ``mj_step`` from the home keyframe at ``fidelity``'s physics, the fastest of ``runs``.

    Returns its simulated s per wall s, and MuJoCo's profile of that run (contacts and solver
    iterations sampled after each ``chunk`` of steps).
    """
    timestep_s = fidelity.clocks.physics_timestep_s
    physics = GloveboxPhysics(timestep_s=timestep_s, sleep_resting_bodies=fidelity.sleep_resting_bodies)
    model, data = physics.model, physics.data
    best_wall, best_profile = float("inf"), None
    for _ in range(runs):
        physics.reset_to_home()
        physics.forward()
        samples = _ProfileSamples(data)
        start = time.perf_counter()
        for _ in range(steps // chunk):
            mujoco.mj_step(model, data, chunk)
            samples.sample()
        wall = time.perf_counter() - start
        if wall < best_wall:
            best_wall, best_profile = wall, _profile([samples])
    assert best_profile is not None
    return (steps // chunk) * chunk * timestep_s / best_wall, best_profile


@dataclass
class PresetRun:
    """The fastest round of a preset's trials.

    Attributes:
        trials: trials in the round.
        simulated_s: their simulated time [s].
        wall_s: the round's wall time [s].
        haptic_loop_s: of that, inside ``TeleopLoop.run`` [s] (:func:`haptic_loop_seconds`).
        physics: MuJoCo's profile of the trials' ``mj_step`` calls (inside the haptic loop).
    """

    trials: int
    simulated_s: float
    wall_s: float
    haptic_loop_s: float
    physics: PhysicsProfile


def preset_real_time_factor(
    preset: str, *, trials: int, fidelity: str, rounds: int, variability: str = "low"
) -> PresetRun:
    """The fastest of ``rounds`` rounds of ``preset``'s first ``trials`` trials (at least two)."""
    specs = trial_specs(preset, trials=trials, seed=0, fidelity=fidelity, variability=variability)[: max(trials, 2)]
    run_trial(trial_specs(preset, trials=1, seed=1, fidelity=fidelity, variability=variability)[0])  # warm-up
    best: PresetRun | None = None
    for _ in range(rounds):
        simulated = 0.0
        timer = PhysicsTimer()
        with haptic_loop_seconds() as loop_s:
            start = time.perf_counter()
            for spec in specs:
                for recorded in run_trial(spec, hooks=[timer]):
                    duration_s = recorded.manifest["duration_s"]
                    assert isinstance(duration_s, float)
                    simulated += duration_s
            wall = time.perf_counter() - start
        if best is None or wall < best.wall_s:
            best = PresetRun(len(specs), simulated, wall, loop_s[0], timer.profile)
    assert best is not None
    return best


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
    stages: list[tuple[str, PhysicsProfile]] = []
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
                raw, raw_profile = raw_real_time_factor(settings)
                raws.append(raw)
                run = preset_real_time_factor(
                    preset, trials=args.trials, fidelity=fidelity, rounds=args.rounds, variability=level
                )
                count, simulated, wall, profile = run.trials, run.simulated_s, run.wall_s, run.physics
                physics, loop = profile.seconds, run.haptic_loop_s
                stages += [
                    (f"{fidelity} | raw, before {preset}", raw_profile),
                    (f"{fidelity} | {preset}, {level}", profile),
                ]
                rate = simulated / wall
                ceiling = simulated / physics / raw
                loop_ceiling = simulated / loop / raw
                print(
                    f"{fidelity}, {level}: {preset}: raw mj_step {raw:.1f}x; {count} trials, {simulated:.0f} s "
                    f"simulated in {wall:.1f} s wall: {rate:.1f}x real time per core, {rate / raw:.2f} of raw "
                    f"mj_step; mj_step {physics:.1f} s ({physics / wall:.0%} of the wall time), physics ceiling "
                    f"{ceiling:.2f} of raw mj_step; haptic loop {loop:.1f} s ({loop / wall:.0%}), loop ceiling "
                    f"{loop_ceiling:.2f}"
                )
                table[fidelity, level].append(f"{rate:.1f}x ({rate / raw:.2f})")
                ceilings[fidelity, level].append(
                    f"{physics / wall:.0%} / {ceiling:.2f} / {loop / wall:.0%} / {loop_ceiling:.2f}"
                )
            table[fidelity, level].insert(0, f"{min(raws):.1f}-{max(raws):.1f}x")
    print("\n| fidelity | variability | raw mj_step | " + " | ".join(PRESETS) + " (ratio to raw) |")
    print("|---" * (len(PRESETS) + 3) + "|")
    for (fidelity, level), cells in table.items():
        print(f"| {fidelity} | {level} | " + " | ".join(cells) + " |")
    print(
        "\n| fidelity | variability | "
        + " | ".join(PRESETS)
        + " (mj_step's share of the wall time / physics ceiling / haptic loop's share / loop ceiling) |"
    )
    print("|---" * (len(PRESETS) + 2) + "|")
    for (fidelity, level), cells in ceilings.items():
        print(f"| {fidelity} | {level} | " + " | ".join(cells) + " |")
    columns = ["step", *STAGES, "rest"]
    print("\nMuJoCo's own timers, us per mj_step, and the mean contacts and solver iterations:")
    print("| fidelity | run | " + " | ".join(columns) + " | contacts | solver iterations |")
    print("|---" * (len(columns) + 4) + "|")
    for label, profile in stages:
        per_step = profile.per_step_us()
        row = " | ".join(f"{per_step[column]:.1f}" for column in columns)
        print(f"| {label} | {row} | {profile.contacts:.1f} | {profile.solver_iterations:.2f} |")


if __name__ == "__main__":
    main()

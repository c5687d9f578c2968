"""Where a Glovebox-v0 control step's time goes, at each fidelity, with a simulated operator.

Runs whole episodes (persona "steady", seeds 0, 1, 2) after one warm-up step (which loads or
compiles the haptic loop) and times, per 10 ms control step: the haptic loop with the MuJoCo
steps it makes (the buttons and state hand-over in Python, then the compiled ticks: force
rendering, hand, master, slave controller and physics, plus the once-per-step Jacobian work),
split into the episode's own ``mj_step`` calls (MuJoCo's own timer, ``mjTIMER_STEP``) and the
loop around them; the operator's decision; and the rest of ``env.step`` (contacts, grasp, task
scoring, radiation, observation, info, wrappers). For scale it also times the same number of
bare ``mj_step`` calls on the same model from the episode's start state. The timers themselves
add a few microseconds per step.

A second table isolates the loop: ``TeleopLoop.run`` with the hand still, against bare
``mj_step(model, data, n)`` (n physics steps per control step) from the same state, best of 7
rounds of 500 steps each; the difference is what the loop costs beyond its physics. It splits the
loop too (:func:`loop_overhead`): its compiled call alone, that call with no ticks (its fixed
cost), the ticks' own work with the physics off, and the rest of the call, its physics.

Usage: python benchmarks/step_cost_breakdown.py [--tasks post_in,grid_survey] [--fidelity reference,fast]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import glovebox_env  # noqa: F401  (registers Glovebox-v0)
from glovebox_env.action_layout import ACTION_SIZE
from glovebox_env.fidelity import fidelity_named
from glovebox_env.haptics.teleop import OperatorInput, TeleopLoop
from glovebox_env.operators import NAMED_PERSONAS, HumanOperator

SECONDS: dict[str, float] = {"teleop": 0.0}


def _timed(function: Callable[..., Any], key: str) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        result = function(*args, **kwargs)
        SECONDS[key] += time.perf_counter() - start
        return result

    return wrapper


def breakdown(task: str, fidelity: str, *, seeds: int = 3) -> tuple[float, dict[str, float]]:
    """(real-time factor, microseconds per control step by part) over ``seeds`` episodes."""
    for key in SECONDS:
        SECONDS[key] = 0.0
    env = gym.make("Glovebox-v0", task=task, **fidelity_named(fidelity).env_kwargs())
    env.reset(seed=0)
    env.step(np.zeros(ACTION_SIZE))  # warm-up: loads (or compiles) the haptic loop
    SECONDS["teleop"] = 0.0
    steps, operator_s, episode_physics = 0, 0.0, 0.0
    start = time.perf_counter()
    for seed in range(seeds):
        observation, _ = env.reset(seed=seed)
        core = env.unwrapped
        # MuJoCo's own total of mj_step's wall time, from here (a task's reset may settle its
        # scene with a few steps of its own).
        physics_at_start = core.physics.data.timer[mujoco.mjtTimer.mjTIMER_STEP].duration
        operator = HumanOperator.for_env(core, persona=NAMED_PERSONAS["steady"], rng=np.random.default_rng(seed))
        done = False
        while not done:
            decided = time.perf_counter()
            action = operator.act(observation)
            operator_s += time.perf_counter() - decided
            observation, _, terminated, truncated, _ = env.step(action)
            steps += 1
            done = terminated or truncated
        episode_physics += core.physics.data.timer[mujoco.mjtTimer.mjTIMER_STEP].duration - physics_at_start
    wall = time.perf_counter() - start
    physics = env.unwrapped.physics
    env.reset(seed=0)
    n_physics = env.unwrapped.clocks.physics_steps_per_control_step
    bare_start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(physics.model, physics.data, n_physics)
    bare = time.perf_counter() - bare_start
    env.close()
    per_step = 1e6 / steps
    parts = {
        "bare mj_step": bare * per_step,
        "haptic loop with physics": SECONDS["teleop"] * per_step,
        "episode mj_step": episode_physics * per_step,
        "operator": operator_s * per_step,
        "rest of env.step": (wall - SECONDS["teleop"] - operator_s) * per_step,
        "total": wall * per_step,
    }
    return steps * 0.01 / wall, parts


#: The loop's parts in the second table, in its column order.
LOOP_PARTS = (
    "TeleopLoop.run",
    "compiled call",
    "call with no ticks",
    "ticks' own work",
    "ticks' physics",
    "bare mj_step",
)


def loop_overhead(fidelity: str, *, rounds: int = 7, steps: int = 500) -> dict[str, float]:
    """The haptic loop's parts per control step, microseconds, each the best of ``rounds``.

    With the hand still: ``TeleopLoop.run``; its compiled call alone, with the arguments the
    loop passes (the Python around it is the difference); that call with no ticks (unboxing its
    arguments, the once-per-step Jacobian work, boxing the returned state); the ticks' own work
    with no physics steps; what remains of the call, its physics; and bare ``mj_step`` for the
    same number of physics steps. Each part starts from the same saved state.
    """
    env = gym.make("Glovebox-v0", task="post_in", **fidelity_named(fidelity).env_kwargs())
    env.reset(seed=0)
    core = env.unwrapped
    still = OperatorInput(
        velocity_m_s=(0.0, 0.0, 0.0),
        rate_rad_s=(0.0, 0.0, 0.0),
        clutch_pressed=False,
        gripper_closure=0.0,
        deadman_engaged=True,
    )
    teleop = core.teleop
    for _ in range(50):
        teleop.run(still)
    model, data = core.physics.model, core.physics.data
    n_physics = core.clocks.physics_steps_per_control_step
    # The compiled call as TeleopLoop.run makes it (the loop's internals: bound by the warm-up
    # steps above, its arguments as the next step would pass them).
    run_ticks = teleop._run_ticks
    assert run_ticks is not None
    arguments = teleop._kernel_arguments()
    idle = (*arguments[:2], 0, *arguments[3:])  # no ticks
    no_physics = (*arguments[:5], arguments[5]._replace(physics_steps_per_tick=0), *arguments[6:])
    head, tail = arguments[:3], arguments[4:]
    state = [arguments[3]]

    def compiled_call() -> None:
        # Each call from the state the last one returned, as the loop does.
        state[0] = run_ticks(*head, state[0], *tail)

    parts: list[tuple[str, Callable[[], Any]]] = [
        ("TeleopLoop.run", lambda: teleop.run(still)),
        ("compiled call", compiled_call),
        ("call with no ticks", lambda: run_ticks(*idle)),
        ("ticks, no physics", lambda: run_ticks(*no_physics)),
        ("bare mj_step", lambda: mujoco.mj_step(model, data, n_physics)),
    ]
    best = {name: float("inf") for name, _ in parts}
    saved = mujoco.MjData(model)
    mujoco.mj_copyData(saved, model, data)
    for _ in range(rounds):
        for name, part in parts:
            mujoco.mj_copyData(data, model, saved)
            state[0] = arguments[3]
            start = time.perf_counter()
            for _ in range(steps):
                part()
            best[name] = min(best[name], (time.perf_counter() - start) / steps)
    mujoco.mj_copyData(data, model, saved)
    env.close()
    us = {name: seconds * 1e6 for name, seconds in best.items()}
    us["ticks' own work"] = us.pop("ticks, no physics") - us["call with no ticks"]
    us["ticks' physics"] = us["compiled call"] - us["call with no ticks"] - us["ticks' own work"]
    return {part: us[part] for part in LOOP_PARTS}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", default="post_in,grid_survey", help="comma-separated tasks")
    parser.add_argument("--fidelity", default="reference,fast", help="comma-separated fidelities")
    args = parser.parse_args()
    TeleopLoop.run = _timed(TeleopLoop.run, "teleop")  # type: ignore[method-assign]
    print(
        "| fidelity | task | real time | haptic loop with physics us | of which the episode's mj_step us "
        "| operator us | rest of env.step us | total us | bare mj_step us |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for fidelity in args.fidelity.split(","):
        for task in args.tasks.split(","):
            factor, parts = breakdown(task, fidelity)
            cells = " | ".join(
                f"{parts[key]:.0f}"
                for key in ("haptic loop with physics", "episode mj_step", "operator", "rest of env.step", "total")
            )
            print(f"| {fidelity} | {task} | {factor:.1f}x | {cells} | {parts['bare mj_step']:.0f} |")
    print("\n| fidelity | " + " us | ".join(LOOP_PARTS) + " us | loop beyond its physics us |")
    print("|---" * (len(LOOP_PARTS) + 2) + "|")
    for fidelity in args.fidelity.split(","):
        loop = loop_overhead(fidelity)
        cells = " | ".join(f"{loop[part]:.1f}" for part in LOOP_PARTS)
        print(f"| {fidelity} | {cells} | {loop['TeleopLoop.run'] - loop['bare mj_step']:.1f} |")


if __name__ == "__main__":
    main()

"""PPO training throughput on GloveboxAssist-v0 against PPO on Gymnasium's Pusher-v5, same run.

Both train SB3's PPO (MlpPolicy, SB3's default hyperparameters: 2048-step rollouts, minibatch
64, 10 epochs) on one env in a DummyVecEnv, on CPU, one torch thread, for the same number of
env steps; throughput is env steps per wall-clock second of ``model.learn`` (rollouts and
updates together). The two are timed in alternating rounds and the fastest round of each is
compared (interference from the rest of the machine only ever slows a round down).

GloveboxAssist-v0 runs at its default decision period (10 control steps of 10 ms per env step)
and, as a second row, at a decision every control step: an env step of the
first carries ten of Glovebox-v0's 100 Hz steps (each 20 physics steps of 0.5 ms, the operator
model, the recogniser and the rule-based assist), so its ratio prices the simulation itself.
Both settings run again at the ``fast`` fidelity (2 ms physics, one step per haptic tick, resting
objects asleep until touched). For scale, each env is also stepped alone with zero actions
(the residual's zero action is the rule-based assist) for ``--steps`` steps in the first round.

On one env the table also splits each PPO step in two: the time spent inside the env's
``step`` during ``learn`` (a timing wrapper around the env) and the rest, PPO's own work
(policy forward passes, the rollout buffer, the updates). With a decision every control step
both are slower than apart (PPO's torch work and the env take turns on one core and its caches).

``--envs N`` (N > 1) trains every candidate, Pusher-v5 included, on N copies in SB3's
SubprocVecEnv instead (each copy in its own process, one torch thread each; a rollout is then
2048 steps of each copy), to price the envs with the machine's cores stepping them side by side.

Usage: python benchmarks/assist_ppo_throughput.py [--steps 4096] [--rounds 2] [--envs 1]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

import agents.learned  # noqa: F401  (registers GloveboxAssist-v0)


def _single_threaded(make_env: Callable[[], gym.Env]) -> gym.Env:
    """``make_env()`` in a process whose torch runs one thread (the recogniser's inference)."""
    torch.set_num_threads(1)
    return make_env()


class StepTimer(gym.Wrapper):
    """Adds up the wall-clock seconds spent in the wrapped env's ``step`` and ``reset`` [s].

    Resets count as the env's (DummyVecEnv resets inside its step), as in the env-alone loop.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.step_s = 0.0
        self.steps = 0

    def step(self, action: Any) -> Any:
        start = time.perf_counter()
        result = self.env.step(action)
        self.step_s += time.perf_counter() - start
        self.steps += 1
        return result

    def reset(self, **kwargs: Any) -> Any:
        start = time.perf_counter()
        result = self.env.reset(**kwargs)
        self.step_s += time.perf_counter() - start
        return result


def ppo_steps_per_s(
    make_env: Callable[[], gym.Env], *, steps: int, seed: int, envs: int = 1
) -> tuple[float, float | None]:
    """(env steps per second of PPO's ``learn`` for ``steps`` env steps, s per env step spent in the env).

    Env construction is excluded. ``envs`` > 1: that many copies, each in its own process
    (SubprocVecEnv); the env's share is then not timed (None).
    """
    venv: VecEnv
    timer: StepTimer | None = None
    if envs == 1:
        timer = StepTimer(make_env())
        venv = DummyVecEnv([lambda: timer])
    else:
        venv = SubprocVecEnv([partial(_single_threaded, make_env) for _ in range(envs)])
    model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0)
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    elapsed = time.perf_counter() - start
    venv.close()
    env_s = None if timer is None else timer.step_s / timer.steps
    return model.num_timesteps / elapsed, env_s


def env_steps_per_s(make_env: Callable[[], gym.Env], *, steps: int, seed: int) -> float:
    """Env steps per second of the env alone, zero actions, resetting at episode ends."""
    env = make_env()
    env.reset(seed=seed)
    action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - start
    env.close()
    return steps / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4096, help="env steps per run (default 4096: two rollouts)")
    parser.add_argument("--rounds", type=int, default=2, help="alternating rounds (default 2)")
    parser.add_argument("--task", default="grid_survey", help="GloveboxAssist-v0 task (default grid_survey)")
    parser.add_argument("--envs", type=int, default=1, help="env copies; > 1 runs them in subprocesses (default 1)")
    args = parser.parse_args()
    if args.envs < 1:
        parser.error(f"--envs must be at least 1, got {args.envs}")
    torch.set_num_threads(1)
    candidates: dict[str, Callable[[], gym.Env]] = {"Pusher-v5": partial(gym.make, "Pusher-v5")}
    seconds_per_step = {"Pusher-v5": 0.05}
    for fidelity in ("reference", "fast"):
        for period in (10, 1):
            name = f"GloveboxAssist-v0 ({fidelity}, period {period})"
            candidates[name] = partial(
                gym.make, "GloveboxAssist-v0", task=args.task, decision_period_steps=period, fidelity=fidelity
            )
            seconds_per_step[name] = 0.01 * period
    alone = {name: env_steps_per_s(make_env, steps=args.steps, seed=0) for name, make_env in candidates.items()}
    best = dict.fromkeys(candidates, 0.0)
    inside: dict[str, float | None] = dict.fromkeys(candidates)
    for round_index in range(args.rounds):
        for name, make_env in candidates.items():
            rate, env_s = ppo_steps_per_s(make_env, steps=args.steps, seed=round_index, envs=args.envs)
            if rate > best[name]:
                best[name], inside[name] = rate, env_s
            print(f"round {round_index + 1}: {name}: {rate:,.0f} env steps/s")
    baseline = best["Pusher-v5"]
    layout = "one env" if args.envs == 1 else f"{args.envs} envs in subprocesses"
    print(f"\nPPO, {args.steps} env steps per run, {layout}, best of {args.rounds} rounds, one torch thread:")
    print(
        "| env | env steps/s | ratio to Pusher-v5 | simulated s per wall s | env alone steps/s "
        "| ms per step: env alone | env inside PPO | PPO's own |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, rate in best.items():
        env_s = inside[name]
        split = "- | -" if env_s is None else f"{env_s * 1e3:.3f} | {(1.0 / rate - env_s) * 1e3:.3f}"
        print(
            f"| {name} | {rate:,.0f} | {rate / baseline:.3f} | {rate * seconds_per_step[name]:.1f} | "
            f"{alone[name]:,.0f} | {1e3 / alone[name]:.3f} | {split} |"
        )


if __name__ == "__main__":
    main()

"""GloveboxAssist-v0 with stable-baselines3 directly: PPO on the residual assist, then one episode.

The CLI (``glovebox train-assist``) adds normalisation, evaluations, checkpoints and TensorBoard;
this is the bare loop, to show the env is a plain Gymnasium env.

Usage: python examples/assist_with_sb3.py [--steps 2048] [--task grid_survey]
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import gymnasium as gym
import numpy as np
from stable_baselines3 import PPO

import agents.learned  # noqa: F401  (registers GloveboxAssist-v0)


def run_episode(env: gym.Env, act: Callable[[np.ndarray], np.ndarray], *, seed: int) -> tuple[float, dict]:
    """Return and last info of one episode of held-out persona 'stretcher'."""
    observation, info = env.reset(seed=seed, options={"persona": "stretcher"})
    total, done = 0.0, False
    while not done:
        observation, reward, terminated, truncated, info = env.step(act(observation))
        total += float(reward)
        done = terminated or truncated
    return total, info


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2048, help="PPO env steps (default 2048)")
    parser.add_argument("--task", default="grid_survey", help="the operator's task (default grid_survey)")
    args = parser.parse_args()
    env = gym.make("GloveboxAssist-v0", task=args.task, mode="residual")
    model = PPO("MlpPolicy", env, n_steps=min(512, args.steps), batch_size=64, seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=args.steps)
    learned, info = run_episode(env, lambda obs: model.predict(obs, deterministic=True)[0], seed=1)
    rule, _ = run_episode(env, lambda obs: np.zeros(env.action_space.shape), seed=1)
    print(f"{args.task}: success={info['success']} time={info['time_s']:.1f} s")
    print(f"return after {args.steps} PPO steps: {learned:.2f}; the rule-based assist (zero residual): {rule:.2f}")
    env.close()


if __name__ == "__main__":
    main()

"""``glovebox train-assist`` with one env against two (SubprocVecEnv), in the same run.

Each round trains the same policy (PPO, residual, the task given) with ``--n-envs 1`` and then
``--n-envs 2`` through :func:`agents.learned.training.train_assist`, the command's own code, for
``--steps`` env steps (assist decisions), with no evaluation or checkpoint during training. The
rate is env steps per wall-clock second of PPO's ``learn`` (the ``learn_wall_s`` the run writes
into its settings.json): rollouts and updates together, process start-up and the reference
returns after training left out. The best round of each counts (interference from the rest of
the machine only ever slows a round down); the ratio is the two-env rate over the one-env rate.

Beside it, in the same run, the ceiling that the machine sets: the same env stepped with the
zero action and no learner, in-process against two SubprocVecEnv workers (``--stepping-steps``
vector steps each, best of the rounds). Training cannot scale better than its env does.

Usage: python benchmarks/assist_training_scaling.py [--steps 2048] [--rounds 2] [--fidelity reference]
       [--task grid_survey] [--variability low] [--stepping-steps 600]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from functools import partial
from pathlib import Path

import numpy as np

from agents.learned.assist_env import GloveboxAssistEnv
from agents.learned.training import AssistTrainingConfig, env_process_env, train_assist

ENV_COUNTS = (1, 2)


def learn_rate(config: AssistTrainingConfig, out: Path) -> float:
    """Env steps per second of ``learn`` for one training run into ``out``."""
    train_assist(config, out, progress=False)
    settings = json.loads((out / "settings.json").read_text())
    return float(settings["trained_steps"]) / float(settings["learn_wall_s"])


def stepping_rate(config: AssistTrainingConfig, n_envs: int, vector_steps: int) -> float:
    """Env steps per second of the training env alone, the zero action, ``n_envs`` as train-assist builds them."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    kwargs = config.env_kwargs(personas=("steady",))
    if n_envs == 1:
        venv = DummyVecEnv([partial(GloveboxAssistEnv, **kwargs)])
    else:
        venv = SubprocVecEnv([partial(env_process_env, **kwargs)] * n_envs, start_method="spawn")
    venv.seed(0)
    venv.reset()
    action = np.zeros((n_envs, *venv.action_space.shape))
    start = time.perf_counter()
    for _ in range(vector_steps):
        venv.step(action)
    rate = n_envs * vector_steps / (time.perf_counter() - start)
    venv.close()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2048, help="env steps per run (default 2048)")
    parser.add_argument("--rounds", type=int, default=2, help="rounds, each one-env then two-env (default 2)")
    parser.add_argument("--fidelity", default="reference", help="the env's fidelity (default reference)")
    parser.add_argument("--task", default="grid_survey", help="the operator's task (default grid_survey)")
    parser.add_argument("--variability", default="low", help="the operators' level (default low)")
    parser.add_argument(
        "--stepping-steps", type=int, default=600, help="vector steps of the env-alone ceiling (default 600)"
    )
    args = parser.parse_args()
    if args.steps < 64 or args.rounds < 1:
        parser.error("--steps must be at least 64 and --rounds at least 1")
    best = dict.fromkeys(ENV_COUNTS, 0.0)
    alone = dict.fromkeys(ENV_COUNTS, 0.0)
    with tempfile.TemporaryDirectory() as folder:
        for round_index in range(args.rounds):
            for n_envs in ENV_COUNTS:
                config = AssistTrainingConfig(
                    task=args.task,
                    steps=args.steps,
                    n_envs=n_envs,
                    seed=round_index,
                    eval_every_steps=10 * args.steps,
                    checkpoint_every_steps=10 * args.steps,
                    fidelity=args.fidelity,
                    variability=args.variability,
                )
                rate = learn_rate(config, Path(folder) / f"round{round_index}_envs{n_envs}")
                best[n_envs] = max(best[n_envs], rate)
                stepping = stepping_rate(config, n_envs, args.stepping_steps)
                alone[n_envs] = max(alone[n_envs], stepping)
                print(
                    f"round {round_index + 1}: --n-envs {n_envs}: {rate:.1f} env steps/s training, "
                    f"{stepping:.1f} stepping alone",
                    flush=True,
                )
    print(f"\nPPO residual on {args.task} at {args.fidelity}, {args.steps} env steps per run, best of {args.rounds}:\n")
    print("| --n-envs | training: env steps/s | ratio to --n-envs 1 | env alone: env steps/s | ratio |")
    print("|---|---|---|---|---|")
    for n_envs in ENV_COUNTS:
        print(
            f"| {n_envs} | {best[n_envs]:.1f} | {best[n_envs] / best[1]:.2f} | "
            f"{alone[n_envs]:.1f} | {alone[n_envs] / alone[1]:.2f} |"
        )


if __name__ == "__main__":
    main()

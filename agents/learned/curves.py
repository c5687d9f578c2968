"""Learning curves of a trained assist: training episodes and held-out evaluations against env steps."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

#: Training episodes averaged in the plotted running mean.
RUNNING_MEAN_EPISODES = 20


def training_episodes(out: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(env steps at each episode's end, return, success) of the training episodes, in time order."""
    rows: list[tuple[float, float, int, float]] = []
    for path in sorted((out / "monitor").glob("*.monitor.csv")):
        with path.open() as stream:
            next(stream)  # SB3's JSON header line
            for row in csv.DictReader(stream):
                success = float(row.get("is_success") in ("True", "1", "1.0"))
                rows.append((float(row["t"]), float(row["r"]), int(row["l"]), success))
    rows.sort()
    steps = np.cumsum([length for _, _, length, _ in rows])
    return steps, np.array([r for _, r, _, _ in rows]), np.array([s for _, _, _, s in rows])


def evaluations(out: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(env steps, mean return, success rate) of each held-out evaluation."""
    path = out / "eval" / "evaluations.npz"
    if not path.exists():
        return np.zeros(0), np.zeros(0), np.zeros(0)
    log = np.load(path)
    results = np.asarray(log["results"], dtype=float)
    successes = np.asarray(log["successes"], dtype=float) if "successes" in log.files else np.full_like(results, np.nan)
    return np.asarray(log["timesteps"]), results.mean(axis=1), successes.mean(axis=1)


def reference_returns(env_kwargs: dict[str, Any], episodes: list[list[Any]]) -> dict[str, float]:
    """Mean returns of fixed policies on the evaluation's episodes: the learned one's yardsticks.

    ``unassisted``: the assist never takes a share (direct: weight 0; residual and arbitration:
    gate closed), scored without the correction cost (closing the gate is a correction, but the
    yardstick is what the operator alone costs); ``rule-based`` (residual and arbitration): the
    zero action, i.e. the arbiter and completer alone. ``episodes``: [persona, seed] or
    [persona, seed, task] entries, as the env's ``episode_cycle``.
    """
    from agents.learned.action import RULE_MODES
    from agents.learned.assist_env import GloveboxAssistEnv

    kwargs: dict[str, Any] = {**env_kwargs, "episode_cycle": None}
    env = GloveboxAssistEnv(**kwargs)
    size = int(np.prod(env.action_space.shape or ()))
    fixed = {"unassisted": np.zeros(size)}
    fixed["unassisted"][3 if env.mode == "residual" else 0] = -1.0
    if env.mode in RULE_MODES:
        fixed["rule-based"] = np.zeros(size)
    means = {}
    for name, action in fixed.items():
        returns = []
        for persona, seed, *task in episodes:
            options = {"persona": persona, **({"task": task[0]} if task else {})}
            env.reset(seed=int(seed), options=options)
            total, done = 0.0, False
            while not done:
                _, reward, terminated, truncated, info = env.step(action)
                total += reward - info["reward_correction"]
                done = terminated or truncated
            returns.append(total)
        means[name] = float(np.mean(returns))
    env.close()
    return means


def write_learning_curve(out: Path, *, references: dict[str, float] | None = None) -> tuple[Path, Path]:
    """learning_curve.csv and learning_curve.png in ``out``; their paths.

    ``references`` (name -> mean return on the evaluation episodes) are drawn as level lines.
    """
    train_steps, train_returns, train_success = training_episodes(out)
    eval_steps, eval_returns, eval_success = evaluations(out)
    table = out / "learning_curve.csv"
    with table.open("w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(["source", "env_steps", "return", "success"])
        writer.writerows(
            ("train", int(s), float(r), float(k))
            for s, r, k in zip(train_steps, train_returns, train_success, strict=True)
        )
        writer.writerows(
            ("eval", int(s), float(r), float(k)) for s, r, k in zip(eval_steps, eval_returns, eval_success, strict=True)
        )
        writer.writerows((f"reference:{name}", "", value, "") for name, value in (references or {}).items())
    figure, axis = plt.subplots(figsize=(7.0, 4.0))
    if len(train_returns):
        window = min(RUNNING_MEAN_EPISODES, len(train_returns))
        running = np.convolve(train_returns, np.ones(window) / window, mode="valid")
        axis.plot(train_steps, train_returns, ".", color="0.75", markersize=3, label="training episode")
        axis.plot(train_steps[window - 1 :], running, color="C0", label=f"training, mean of {window}")
    if len(eval_returns):
        axis.plot(eval_steps, eval_returns, "o-", color="C1", label="held-out personas (deterministic)")
    for index, (name, value) in enumerate((references or {}).items()):
        axis.axhline(value, color=f"C{index + 2}", linestyle="--", label=f"{name} on the held-out episodes")
    axis.set_xlabel("env steps (assist decisions)")
    axis.set_ylabel("episode return")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    axis.set_title("Learned assist: learning curve")
    figure.tight_layout()
    image = out / "learning_curve.png"
    figure.savefig(image, dpi=110)
    plt.close(figure)
    return table, image

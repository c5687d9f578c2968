"""Figures of the effort study: per-task bars by condition with 95 % CIs."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from agents.episode.effort_episode import CONDITIONS, EpisodeMetrics
from agents.study.effort_study import summarize

PLOTTED = (
    ("master_path_m", "master path [m]"),
    ("clutch_count", "clutch count"),
    ("completion_time_s", "completion time [s]"),
    ("active_time_s", "operator active time [s]"),
)


def plot_effort(results: Sequence[EpisodeMetrics], path: Path) -> Path:
    """Four panels (path, clutches, time, active time): a bar per task and condition."""
    summary = summarize(results)
    tasks = sorted({task for task, _ in summary})
    conditions = [c for c in CONDITIONS if any((task, c) in summary for task in tasks)]
    figure, axes = plt.subplots(len(PLOTTED), 1, figsize=(max(6.0, 1.4 * len(tasks) + 2), 2.6 * len(PLOTTED)))
    width = 0.8 / max(1, len(conditions))
    x = np.arange(len(tasks))
    for axis, (metric, label) in zip(np.atleast_1d(axes), PLOTTED, strict=True):
        for index, condition in enumerate(conditions):
            cells = [summary.get((task, condition), {}).get(metric) for task in tasks]
            means = np.array([np.nan if c is None else c.mean for c in cells])
            low = np.array([np.nan if c is None else c.mean - c.low for c in cells])
            high = np.array([np.nan if c is None else c.high - c.mean for c in cells])
            with warnings.catch_warnings():
                # matplotlib's error-bar check converts a one-task (1,) row to a scalar.
                warnings.filterwarnings("ignore", "Conversion of an array with ndim > 0", DeprecationWarning)
                axis.bar(
                    x + (index - (len(conditions) - 1) / 2) * width,
                    means,
                    width,
                    yerr=np.vstack([low, high]),
                    capsize=2,
                    label=condition,
                )
        axis.set_ylabel(label)
        axis.set_xticks(x, tasks, rotation=20, fontsize=8)
        axis.grid(axis="y", alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=8, ncols=len(conditions))
    figure.suptitle("Operator effort by task and condition (mean, 95 % CI)")
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path

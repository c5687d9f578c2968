"""Figures: the paper's Fig. 10 (confusion matrix) and Fig. 11 (F1 per experiment), early curves."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from intent.early import EarlyReport
from intent.experiments import EXPERIMENTS, PROTOCOLS, RunResult
from intent.metrics import ClassificationScores, mean_interval


def _save(figure: Figure, path: Path) -> Path:
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def plot_confusion(scores: ClassificationScores, path: Path, *, title: str) -> Path:
    """A confusion matrix with counts in the cells (rows: true class)."""
    matrix = np.asarray(scores.confusion)
    size = 1.2 + 0.7 * len(scores.class_names)
    figure, axes = plt.subplots(figsize=(size + 1.5, size))
    image = axes.imshow(matrix, cmap="Blues")
    ticks = range(len(scores.class_names))
    axes.set_xticks(ticks, scores.class_names, rotation=40, ha="right")
    axes.set_yticks(ticks, scores.class_names)
    for row in ticks:
        for column in ticks:
            value = matrix[row, column]
            colour = "white" if value > matrix.max() / 2 else "black"
            axes.text(column, row, str(value), ha="center", va="center", color=colour)
    axes.set_xlabel("predicted")
    axes.set_ylabel("true")
    axes.set_title(f"{title}\nmacro-F1 {scores.macro_f1:.2f}")
    figure.colorbar(image, ax=axes, fraction=0.046)
    return _save(figure, path)


def plot_f1_by_experiment(results: Sequence[RunResult], path: Path) -> Path:
    """Bars of macro-F1 per experiment: the paper's figure, each protocol (CNN), duration-only."""
    names = sorted({r.experiment for r in results})
    series: list[tuple[str, list[float], list[float]]] = [
        ("paper (reported)", [EXPERIMENTS[n].paper_f1 for n in names], [0.0] * len(names))
    ]
    for protocol, method in [*((p, "cnn") for p in PROTOCOLS), ("grouped", "duration_only"), ("grouped", "minirocket")]:
        intervals = [
            mean_interval(
                [r.scores.macro_f1 for r in results if (r.experiment, r.protocol, r.method) == (n, protocol, method)]
            )
            for n in names
        ]
        if all(i.n == 0 for i in intervals):
            continue
        label = f"CNN, {protocol}" if method == "cnn" else f"{method.replace('_', '-')}, {protocol}"
        series.append((label, [i.mean for i in intervals], [i.half_width if i.n > 1 else 0.0 for i in intervals]))
    width = 0.8 / len(series)
    figure, axes = plt.subplots(figsize=(1.6 * len(names) + 3, 4.5))
    for index, (label, means, errors) in enumerate(series):
        positions = np.arange(len(names)) + (index - (len(series) - 1) / 2) * width
        axes.bar(positions, means, width, yerr=errors, capsize=2, label=label)
    axes.set_xticks(range(len(names)), names)
    axes.set_ylim(0.0, 1.05)
    axes.set_ylabel("macro-F1 (mean, 95 % CI over seeds)")
    axes.set_title("Intent CNN: E1-E8 under the paper's random splits and under grouped splits")
    axes.legend(fontsize=7, loc="lower left", ncol=2)
    axes.grid(axis="y", alpha=0.3)
    return _save(figure, path)


def plot_early(report: EarlyReport, path: Path, *, title: str) -> Path:
    """Accuracy, macro-F1 and ECE against the fraction of the trial observed."""
    figure, axes = plt.subplots(figsize=(6.5, 4.2))
    fractions = 100 * np.asarray(report.fractions)
    axes.plot(fractions, report.accuracy, "o-", label="accuracy")
    axes.plot(fractions, report.macro_f1, "s-", label="macro-F1")
    axes.plot(fractions, report.ece, "^--", label="expected calibration error")
    axes.axvline(
        100 * report.earliness,
        color="grey",
        linestyle=":",
        label=f"mean decision point ({100 * report.earliness:.0f} %)",
    )
    axes.set_xlabel("trial observed [%]")
    axes.set_ylim(0.0, 1.02)
    axes.set_title(
        f"{title}\nHM(accuracy, 1 - earliness) = {report.harmonic_mean:.2f} at confidence {report.confidence:.2f}"
    )
    axes.legend(fontsize=8, loc="center right")
    axes.grid(alpha=0.3)
    return _save(figure, path)

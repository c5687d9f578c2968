"""Figures of a teleoperated episode (matplotlib, headless Agg backend)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from agents.cli.teleop_demo import EpisodeRecord
from glovebox_env.radiation.survey import GridSurvey
from glovebox_env.sim.physics import RECORDED_JOINT_NAMES


def _shade_clutch(axis: object, time_s: np.ndarray, clutch: np.ndarray) -> None:
    edges = np.flatnonzero(np.diff(np.concatenate(([0], clutch.astype(int), [0]))))
    for start, stop in zip(edges[::2], edges[1::2], strict=False):
        axis.axvspan(time_s[start], time_s[min(stop, len(time_s) - 1)], color="0.85", lw=0)  # type: ignore[attr-defined]


def plot_episode(record: EpisodeRecord, path: Path, *, title: str = "Teleoperated episode") -> Path:
    """Four panels: TCP and handle positions, forces, joint efforts; clutch periods shaded.

    Writes a PNG to ``path`` (parent folders created) and returns it.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    time_s = np.asarray(record.time_s)
    clutch = np.asarray(record.clutch)
    ee = np.asarray(record.ee_position_world_m)
    handle = np.asarray(record.handle_position_m)
    effort = np.asarray(record.joint_effort)
    figure, axes = plt.subplots(2, 2, figsize=(12, 7.5), sharex=True)
    panels = axes.ravel()
    for axis in panels:
        _shade_clutch(axis, time_s, clutch)
        axis.grid(alpha=0.3)
    for index, label in enumerate("xyz"):
        panels[0].plot(time_s, ee[:, index], label=f"TCP {label}")
        panels[1].plot(time_s, handle[:, index], label=f"handle {label}")
    panels[0].set_ylabel("TCP position, world [m]")
    panels[1].set_ylabel("handle position, master [m]")
    panels[2].plot(time_s, record.feedback_force_n, label="rendered on handle")
    panels[2].plot(time_s, record.wrist_force_n, label="wrist contact (F/T)")
    panels[2].set_ylabel("force magnitude [N]")
    for index, name in enumerate(RECORDED_JOINT_NAMES[:7]):
        panels[3].plot(time_s, effort[:, index], lw=1, label=name)
    panels[3].set_ylabel("arm joint effort [N m]")
    for axis in panels[2:]:
        axis.set_xlabel("time [s]")
    for axis in panels:
        axis.legend(loc="upper right", fontsize=7, ncol=2)
    figure.suptitle(f"{title} (grey: clutch held)")
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def plot_dose_map(
    survey: GridSurvey, path: Path, *, true_sources_world_m: Sequence[tuple[float, float, float]] = ()
) -> Path:
    """The grid survey's dose map with the fitted hotspot (and the true sources, if known).

    Writes a PNG to ``path`` (parent folders created) and returns it.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    (x0, x1), (y0, y1) = survey.x_range_m, survey.y_range_m
    figure, axis = plt.subplots(figsize=(6.5, 4.5))
    image = axis.imshow(survey.dose_map(), origin="lower", extent=(x0, x1, y0, y1), cmap="inferno", aspect="equal")
    figure.colorbar(image, ax=axis, label="mean count rate [counts/s]")
    estimate = survey.estimate_hotspot()
    if estimate is not None:
        axis.plot(*estimate.position_world_m[:2], marker="x", color="cyan", markersize=12, mew=2, label="estimate")
    for index, source in enumerate(true_sources_world_m):
        axis.plot(
            *source[:2],
            marker="o",
            mfc="none",
            color="lime",
            markersize=12,
            mew=2,
            label="true" if index == 0 else None,
        )
    axis.set_xlabel("x, world [m]")
    axis.set_ylabel("y, world [m]")
    axis.set_title(f"Grid survey at z = {survey.survey_height_m:.2f} m: coverage {survey.coverage:.0%}")
    if estimate is not None or true_sources_world_m:
        axis.legend(loc="upper right", fontsize=8)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path

"""Figures of a teleoperated episode (matplotlib, headless Agg backend)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from glovebox_env.demo import EpisodeRecord
from glovebox_env.physics import RECORDED_JOINT_NAMES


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

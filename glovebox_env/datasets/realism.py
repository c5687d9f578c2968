"""The operator realism report: how the simulated operators vary, per task and level, beside people.

For each variability level the report simulates the ``operators`` preset (every task by every
named operator, ``trials`` times each) with a meter on the episode, and gives per task:

* the trial duration: mean, and its coefficient of variation within one operator (the mean over
  operators of each one's CV over its trials) and between operators (the CV of their means);
* clutch presses per trial and per metre of master travel;
* the pause fraction: the share of the recording in which the TCP is still (below
  :data:`STILL_SPEED_M_S` and :data:`STILL_RATE_RAD_S`);
* the path ratio: the handle's travel (master path, clutch strokes included) over the straight
  line through the task's keyframes from where the TCP starts;
* the peak TCP speed;
* recovery events per trial (overshoots, bumps, early closures, slips, re-grasps, back-offs from a
  rim);
* the success rate.

:data:`REFERENCES` puts each beside the human range it should fall in, with its source (or
"assumption" where nothing published gives one for this setting). ``glovebox operators report``
writes the table as markdown and CSV with a figure of the durations.
"""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from glovebox_env.datasets.generation import TrialSpec, run_trial, trial_specs
from glovebox_env.episode import Episode, EpisodeHook
from glovebox_env.operators.variability import HumanRange, variability_name
from scaleout import Backend, run_jobs

#: Below both, the TCP counts as still [m/s], [rad/s].
STILL_SPEED_M_S = 0.01
STILL_RATE_RAD_S = 0.05

#: The human range each measure should fall in (None: no reference).
REFERENCES: dict[str, HumanRange] = {
    "duration_cv_within": HumanRange(
        0.1, 0.3, "-", "assumption: repeated multi-step manual tasks of one person (tempo, pauses, errors together)"
    ),
    "duration_cv_between": HumanRange(0.15, 0.4, "-", "assumption: operators of one lab, trained on the same rig"),
    "clutches_per_trial": HumanRange(
        0.0, 20.0, "-", "assumption: the paper reports frequent re-indexing (no count published)"
    ),
    "clutches_per_m": HumanRange(2.0, 10.0, "1/m", "assumption: a 0.45 m workspace re-indexed every 0.1-0.5 m"),
    "pause_fraction": HumanRange(
        0.2,
        0.5,
        "-",
        "assumption after the keystroke-level model's M = 1.35 s per sub-task (Card, Moran & Newell 1980)",
    ),
    "path_ratio": HumanRange(
        1.0,
        1.3,
        "-",
        "hand paths of point-to-point moves are nearly straight (Morasso 1981, Exp. Brain Res. 42); clutch strokes "
        "add to it",
    ),
    "peak_tcp_speed_m_s": HumanRange(
        0.1, 0.5, "m/s", "free reaching peaks at 0.5-1.5 m/s (Morasso 1981); assumption: slower through a master"
    ),
    "recoveries_per_trial": HumanRange(0.0, 2.0, "-", "assumption (slips of action, Reason 1990)"),
}


@dataclass(frozen=True)
class TrialMeasures:
    """One recorded task's measures (see the module docstring); units in the names."""

    level: str
    task: str
    persona: str
    trial: int
    success: bool
    duration_s: float
    clutches: int
    master_path_m: float
    path_ratio: float
    pause_fraction: float
    peak_tcp_speed_m_s: float
    recoveries: int


class RealismMeter(EpisodeHook):
    """Per step: the time, the handle's travel, the TCP's speed and whether it moves; per task: its keyframes' length."""

    def __init__(self) -> None:
        self.time_s: list[float] = []
        self.path_m: list[float] = []
        self.speed_m_s: list[float] = []
        self.moving: list[bool] = []
        #: (start time [s], straight length through the task's keyframes [m]) per task begun.
        self.tasks: list[tuple[float, float]] = []
        self._task = ""
        self._handle = np.zeros(3)
        self._pose = np.zeros(7)

    def on_start(self, episode: Episode) -> None:
        self._handle = episode.observation["master_pose"][:3].copy()
        self._pose = episode.observation["ee_pose"].copy()
        self._begin_task(episode)

    def _begin_task(self, episode: Episode) -> None:
        core = episode.core
        self._task = core.task.active_name
        points = [
            episode.observation["ee_pose"][:3],
            *(np.asarray(w.position_world_m) for w in core.task.nominal_plan(core.physics)),
        ]
        length = float(sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(points)))
        self.tasks.append((float(episode.info["time_s"]), length))

    def after_step(self, episode: Episode) -> None:
        observation, dt = episode.observation, episode.core.dt
        handle, pose = observation["master_pose"][:3], observation["ee_pose"]
        self.path_m.append(float(np.linalg.norm(handle - self._handle)))
        speed = float(np.linalg.norm(pose[:3] - self._pose[:3])) / dt
        # The angle between the two orientations, from their quaternions' dot product.
        turn = 2.0 * math.acos(min(1.0, abs(float(np.dot(pose[3:], self._pose[3:])))))
        self.speed_m_s.append(speed)
        self.moving.append(speed > STILL_SPEED_M_S or turn / dt > STILL_RATE_RAD_S)
        self.time_s.append(float(episode.info["time_s"]))
        self._handle, self._pose = handle.copy(), pose.copy()
        if not episode.done and episode.core.task.active_name != self._task:
            self._begin_task(episode)


def measure_trial(spec: TrialSpec) -> list[TrialMeasures]:
    """Simulate one trial with a :class:`RealismMeter`; one :class:`TrialMeasures` per recorded task."""
    meter = RealismMeter()
    files = run_trial(spec, hooks=[meter])
    time_s = np.asarray(meter.time_s)
    measures = []
    for index, recorded in enumerate(files):
        start_s, end_s = float(recorded.rows[0, 0]), float(recorded.rows[-1, 0])
        window = (time_s > start_s) & (time_s <= end_s)
        master_path = float(np.sum(np.asarray(meter.path_m)[window]))
        straight = meter.tasks[min(index, len(meter.tasks) - 1)][1]
        duration = end_s - start_s
        moving_s = float(np.sum(np.asarray(meter.moving)[window])) * (time_s[1] - time_s[0] if len(time_s) > 1 else 0.0)
        manifest = recorded.manifest
        measures.append(
            TrialMeasures(
                level=spec.variability,
                task=str(manifest["task"]),
                persona=spec.persona,
                trial=spec.trial,
                success=bool(manifest["success"]),
                duration_s=duration,
                clutches=int(manifest["clutch_count"]),  # type: ignore[call-overload]
                master_path_m=master_path,
                path_ratio=master_path / straight if straight > 0.0 else math.nan,
                pause_fraction=1.0 - moving_s / duration if duration > 0.0 else math.nan,
                peak_tcp_speed_m_s=float(np.max(np.asarray(meter.speed_m_s)[window], initial=0.0)),
                recoveries=int(manifest["recoveries"]),  # type: ignore[call-overload]
            )
        )
    return measures


def measure_levels(
    levels: Sequence[str],
    *,
    trials: int = 3,
    seed: int = 0,
    fidelity: str = "fast",
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    progress: bool = True,
) -> list[TrialMeasures]:
    """Every task by every named operator, ``trials`` times, at each level; the measures of each recorded task.

    The trials run on ``backend`` (``local`` processes or Ray, :mod:`scaleout`) with ``workers``;
    the measures come back in the trials' order whatever the order they finish in.
    """
    specs = [
        replace(spec, variability=variability_name(level))
        for level in levels
        for spec in trial_specs("operators", trials=trials, seed=seed, fidelity=fidelity, variability=level)
    ]
    by_trial: dict[int, list[TrialMeasures]] = {}
    run_jobs(
        measure_trial,
        specs,
        by_trial.__setitem__,
        backend=Backend(backend, workers=workers, address=ray_address),
        desc="operators report",
        unit="trial",
        progress=progress,
        describe=lambda spec: f"{spec.task} by {spec.persona}, trial {spec.trial} at {spec.variability}",
    )
    return [measure for index in range(len(specs)) for measure in by_trial[index]]


def _cv(values: Sequence[float]) -> float:
    array = np.asarray(values, dtype=float)
    return float(np.std(array, ddof=1) / np.mean(array)) if len(array) > 1 and np.mean(array) > 0 else math.nan


def summary_rows(measures: Sequence[TrialMeasures]) -> list[dict[str, object]]:
    """One row per (level, task): the measures of the module docstring, averaged over its trials."""
    rows = []
    # Levels in the order measured, tasks in the paper's order.
    levels = list(dict.fromkeys(m.level for m in measures))
    tasks = list(dict.fromkeys(m.task for m in measures))
    keys = [
        (level, task)
        for level in levels
        for task in tasks
        if any(m.level == level and m.task == task for m in measures)
    ]
    for level, task in keys:
        group = [m for m in measures if m.level == level and m.task == task]
        personas = sorted({m.persona for m in group})
        per_persona = {p: [m.duration_s for m in group if m.persona == p] for p in personas}
        within = [_cv(durations) for durations in per_persona.values() if len(durations) > 1]
        path = sum(m.master_path_m for m in group)
        rows.append(
            {
                "level": level,
                "task": task,
                "trials": len(group),
                "success_rate": float(np.mean([m.success for m in group])),
                "duration_mean_s": float(np.mean([m.duration_s for m in group])),
                "duration_cv_within": float(np.mean(within)) if within else math.nan,
                "duration_cv_between": _cv([float(np.mean(d)) for d in per_persona.values()]),
                "clutches_per_trial": float(np.mean([m.clutches for m in group])),
                "clutches_per_m": sum(m.clutches for m in group) / path if path > 0 else math.nan,
                "pause_fraction": float(np.nanmean([m.pause_fraction for m in group])),
                "path_ratio": float(np.nanmean([m.path_ratio for m in group])),
                "peak_tcp_speed_m_s": float(np.mean([m.peak_tcp_speed_m_s for m in group])),
                "recoveries_per_trial": float(np.mean([m.recoveries for m in group])),
            }
        )
    return rows


def markdown_table(rows: Sequence[dict[str, object]]) -> str:
    """The summary as a markdown table per level, then the reference ranges with their sources."""
    columns = ["task", "trials", "success_rate", "duration_mean_s", *REFERENCES]
    lines = []
    for level in dict.fromkeys(str(row["level"]) for row in rows):
        lines += [f"**{level}**", "", "| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
        for row in rows:
            if row["level"] != level:
                continue
            cells = [f"{row[c]:.3g}" if isinstance(row[c], float) else str(row[c]) for c in columns]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["| measure | human range | source |", "|---|---|---|"]
    for name, rule in REFERENCES.items():
        lines.append(f"| {name} | {rule.low:g}-{rule.high:g} {rule.unit} | {rule.source} |")
    return "\n".join(lines) + "\n"


def write_report(measures: Sequence[TrialMeasures], out: Path) -> dict[str, Path]:
    """``trials.csv`` (one row per recorded task), ``summary.csv``, ``report.md`` and ``durations.png`` in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    paths = {"trials": out / "trials.csv", "summary": out / "summary.csv", "report": out / "report.md"}
    with paths["trials"].open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(asdict(measures[0])))
        writer.writeheader()
        writer.writerows(asdict(m) for m in measures)
    rows = summary_rows(measures)
    with paths["summary"].open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    paths["report"].write_text("# Operator realism\n\n" + markdown_table(rows))
    paths["durations"] = _plot_durations(measures, out / "durations.png")
    return paths


def _plot_durations(measures: Sequence[TrialMeasures], path: Path) -> Path:
    """Box plots of the trial durations per task, one box per level."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(dict.fromkeys(m.task for m in measures))
    levels = list(dict.fromkeys(m.level for m in measures))
    figure, axis = plt.subplots(figsize=(max(6.0, 1.6 * len(tasks)), 4.0))
    width = 0.8 / len(levels)
    for offset, level in enumerate(levels):
        data = [[m.duration_s for m in measures if m.task == task and m.level == level] for task in tasks]
        positions = [index + (offset - (len(levels) - 1) / 2) * width for index in range(len(tasks))]
        boxes = axis.boxplot(data, positions=positions, widths=0.9 * width, patch_artist=True, manage_ticks=False)
        for patch in boxes["boxes"]:
            patch.set_facecolor(f"C{offset}")
        axis.plot([], [], color=f"C{offset}", linewidth=6, label=level)
    axis.set_xticks(range(len(tasks)), tasks, rotation=20)
    axis.set_ylabel("trial duration [s]")
    axis.set_title("Trial durations of the named operators, per variability level")
    axis.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path

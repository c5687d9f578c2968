"""The operator-effort study: every task x persona x condition x seed, summarised with CIs.

Episodes are jobs of the package's runner (:mod:`scaleout`: local processes or Ray), each worker
loading the intent model once from a copy sent by value. The
summary pools a task's episodes over the personas and seeds asked for; each metric is a mean
with a 95 % t-interval (none over a single episode), and the assisted conditions carry their
% change against unassisted. :func:`markdown_table` is every metric (summary.md);
:func:`compact_table` the key figures, narrow enough for a terminal.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import math
import os
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from agents.autocomplete.arbiter import ArbiterParams
from agents.autocomplete.kinematics import ArmKinematics
from agents.episode.effort_episode import CONDITIONS, EPISODE_LIMIT_S, EpisodeMetrics, run_episode
from agents.episode.hooks import RecognizerSource
from agents.learned.policy import AssistBundle, LearnedAssistPolicy, run_learned_episode
from glovebox_env.errors import ConfigurationError
from glovebox_env.operators import NAMED_PERSONAS
from glovebox_env.operators.persona import Persona
from glovebox_env.operators.variability import DEFAULT_VARIABILITY, variability_level
from glovebox_env.sim.physics import GloveboxPhysics
from intent.metrics import mean_interval
from intent.model import IntentModel
from intent.online import OnlineRecognizer
from scaleout import Backend, FileBundle, run_jobs

#: Metrics in the summary table: (field, heading, format).
SUMMARY_METRICS: tuple[tuple[str, str, str], ...] = (
    ("success", "success", ".2f"),
    ("completion_time_s", "time s", ".1f"),
    ("master_path_m", "master path m", ".2f"),
    ("master_rotation_rad", "master rotation rad", ".2f"),
    ("clutch_count", "clutches", ".1f"),
    ("clutched_time_s", "clutched s", ".1f"),
    ("active_time_s", "active s", ".1f"),
    ("work_against_feedback_j", "work J", ".2f"),
    ("takeover_latency_s", "takeover s", ".1f"),
    ("wrong_takeovers", "wrong takeovers", ".2f"),
    ("overrides", "overrides", ".2f"),
    ("peak_contact_force_n", "peak contact N", ".1f"),
    ("contact_events", "contacts", ".2f"),
    ("survey_coverage", "coverage", ".2f"),
    ("hotspot_error_m", "hotspot error m", ".3f"),
)
#: Metrics whose change against unassisted the study's goal is stated in.
EFFORT_METRICS = ("master_path_m", "clutch_count")
#: The key figures of the compact table: (field, heading, format).
KEY_METRICS: tuple[tuple[str, str, str], ...] = (
    ("success", "success", ".2f"),
    ("completion_time_s", "time s", ".1f"),
    ("master_path_m", "path m", ".2f"),
    ("clutch_count", "clutches", ".1f"),
    ("takeover_latency_s", "takeover s", ".1f"),
    ("wrong_takeovers", "wrong", ".2f"),
)
#: What the compact table's headings mean.
KEY_LEGEND = (
    "success: rate; time: completion time [s]; path: master handle path [m]; clutches: presses; "
    "takeover: time to the first takeover on the right task [s]; wrong: wrong takeovers per episode."
)
#: Metrics whose % change against unassisted the compact table's footer gives.
KEY_CHANGES: tuple[tuple[str, str], ...] = (
    ("completion_time_s", "time"),
    ("master_path_m", "path"),
    ("clutch_count", "clutches"),
)


@dataclass(frozen=True)
class StudyPlan:
    """What to run.

    Attributes:
        tasks: task names.
        personas: persona names (named personas).
        conditions: subset of ``CONDITIONS``.
        seeds: episode seeds (each task x persona x condition runs every seed).
        model_path: the intent model (needed for ``intent`` and ``belief``; its class names for
            ``oracle``).
        arbiter: the arbiter's parameters.
        assist_path: a ``train-assist`` folder (needed for ``learned``).
        variability: the operators' level (:mod:`glovebox_env.operators.variability`; the
            learned condition only at the level its policy was trained against).
    """

    tasks: tuple[str, ...]
    personas: tuple[str, ...]
    conditions: tuple[str, ...]
    seeds: tuple[int, ...]
    model_path: Path | None
    arbiter: ArbiterParams
    assist_path: Path | None = None
    variability: str = DEFAULT_VARIABILITY

    def __post_init__(self) -> None:
        variability_level(self.variability)  # an unknown level is named before anything runs
        unknown = [name for name in self.personas if name not in NAMED_PERSONAS]
        if unknown:
            raise ConfigurationError(f"unknown personas {unknown}; named personas: {sorted(NAMED_PERSONAS)}")
        bad = [name for name in self.conditions if name not in CONDITIONS]
        if bad:
            raise ConfigurationError(f"unknown conditions {bad}; conditions: {list(CONDITIONS)}")
        for condition in ("intent", "belief"):
            if condition in self.conditions and self.model_path is None:
                raise ConfigurationError(f"the {condition} condition needs --model")
        if "learned" in self.conditions and self.assist_path is None:
            raise ConfigurationError("the learned condition needs --assist (a train-assist folder)")
        if not (self.tasks and self.personas and self.conditions and self.seeds):
            raise ConfigurationError("the study needs at least one task, persona, condition and seed")

    def jobs(self) -> list[tuple[str, str, str, int]]:
        return [
            (task, persona, condition, seed)
            for task in self.tasks
            for persona in self.personas
            for condition in self.conditions
            for seed in self.seeds
        ]


_WORKER: dict[str, object] = {}


def _init_worker(
    model: FileBundle | None, arbiter: ArbiterParams, assist: AssistBundle | None = None, variability: str = "low"
) -> None:
    """A worker's recogniser, arbiter and assist, from files sent by value (no shared filesystem).

    Torch on one thread, in the driver too (one local worker): the same episodes on any backend.
    """
    import torch

    torch.set_num_threads(1)
    _WORKER["kinematics"] = ArmKinematics(GloveboxPhysics())
    _WORKER["intent"] = (
        None if model is None else RecognizerSource(OnlineRecognizer(IntentModel.load(model.materialise())))
    )
    _WORKER["arbiter"] = arbiter
    _WORKER["assist"] = None if assist is None else assist.load()
    _WORKER["variability"] = variability


def _run_job(job: tuple[str, str, str, int]) -> EpisodeMetrics:
    task, persona, condition, seed = job
    if condition == "learned":
        policy = _WORKER["assist"]
        assert isinstance(policy, LearnedAssistPolicy)
        return run_learned_episode(policy=policy, task=task, persona=persona, seed=seed, limit_s=EPISODE_LIMIT_S)
    persona_params: Persona = NAMED_PERSONAS[persona]
    return run_episode(
        task=task,
        persona=persona_params,
        condition=condition,
        seed=seed,
        kinematics=_WORKER["kinematics"],  # type: ignore[arg-type]
        intent=_WORKER["intent"],  # type: ignore[arg-type]
        arbiter_params=_WORKER["arbiter"],  # type: ignore[arg-type]
        variability=str(_WORKER["variability"]),
    )


#: The file in an output folder where ``glovebox evaluate`` keeps each finished episode, so that
#: a rerun into the same folder continues where an interrupted one stopped.
EPISODE_CACHE = ".episodes_cache.jsonl"


def plan_fingerprint(plan: StudyPlan) -> str:
    """A SHA-256 hex digest of what an episode's metrics depend on besides its job.

    That is the model's and the learned assist's bytes, the arbiter's parameters and the
    operators' level; not the code (after changing it, rerun with ``--fresh``).
    """
    digest = hashlib.sha256()
    digest.update(json.dumps([dataclasses.asdict(plan.arbiter), plan.variability], sort_keys=True).encode())
    for path in (plan.model_path, plan.assist_path):
        if path is None:
            digest.update(b"none")
            continue
        files = (
            sorted(item for item in Path(path).rglob("*") if item.is_file()) if Path(path).is_dir() else [Path(path)]
        )
        for item in files:
            digest.update(item.name.encode())
            digest.update(item.read_bytes())
    return digest.hexdigest()


def _read_cache(path: Path, fingerprint: str) -> dict[tuple[str, str, str, int], EpisodeMetrics]:
    """The finished episodes of this plan in the cache (another plan's, or a line cut off, are passed over)."""
    done: dict[tuple[str, str, str, int], EpisodeMetrics] = {}
    if not path.exists():
        return done
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        try:
            entry = json.loads(line)
            if entry["fingerprint"] != fingerprint:
                continue
            task, persona, condition, seed = entry["job"]
            done[(task, persona, condition, int(seed))] = EpisodeMetrics(**entry["metrics"])
        except (ValueError, KeyError, TypeError):
            continue  # the last line of a run killed mid-write
    return done


def run_study(
    plan: StudyPlan,
    *,
    workers: int = 1,
    progress: bool = True,
    cache: Path | None = None,
    backend: str = "local",
    ray_address: str | None = None,
) -> list[EpisodeMetrics]:
    """Run every episode of ``plan``; results in the plan's job order.

    The episodes run on ``backend`` (:data:`scaleout.BACKENDS`) with ``workers`` processes or Ray
    CPUs (``ray_address``: a cluster to join); the model and the learned assist travel to the
    workers by value. Episodes that raise are listed in :class:`scaleout.JobsFailedError` once the
    others are kept.

    ``cache``: a JSON-lines file (:data:`EPISODE_CACHE` in the output folder) to which each
    finished episode is appended, flushed to disk as it ends; episodes already there for the
    same plan (:func:`plan_fingerprint`) are not run again, so a rerun after Ctrl-C continues.
    """
    if plan.assist_path is not None and "learned" in plan.conditions:
        policy = LearnedAssistPolicy.load(plan.assist_path)  # fail here, once, on a bad folder
        if policy.mode == "direct" and any(task != policy.task for task in plan.tasks):
            raise ConfigurationError(
                f"the direct assist in {plan.assist_path} was trained for {policy.task!r} only; study tasks {plan.tasks}"
            )
        if variability_level(policy.variability) != variability_level(plan.variability):
            raise ConfigurationError(
                f"the learned assist in {plan.assist_path} was trained against operators at {policy.variability!r}; "
                f"the study's are at {plan.variability!r} (pass --variability {policy.variability})"
            )
    if plan.model_path is not None:
        model = IntentModel.load(plan.model_path)  # fail here, once, on a bad file
        missing = [task for task in plan.tasks if task not in model.label_map.names]
        if missing:
            raise ConfigurationError(f"the intent model knows no tasks {missing}; its classes: {model.label_map.names}")
    runner = Backend(backend, workers=workers, address=ray_address)
    runner.check_available()
    jobs = plan.jobs()
    fingerprint = plan_fingerprint(plan) if cache is not None else ""
    done = _read_cache(cache, fingerprint) if cache is not None else {}
    todo = [job for job in jobs if job not in done]

    def keep(index: int, metrics: EpisodeMetrics) -> None:
        job = todo[index]
        done[job] = metrics
        if cache is None:
            return
        with cache.open("a", encoding="utf-8") as stream:
            stream.write(json.dumps({"fingerprint": fingerprint, "job": list(job), "metrics": metrics.row()}) + "\n")
            stream.flush()
            os.fsync(stream.fileno())

    model_file = None if plan.model_path is None else FileBundle.of(plan.model_path)
    assist = None if plan.assist_path is None else AssistBundle.of(plan.assist_path)
    run_jobs(
        _run_job,
        todo,
        keep,
        backend=runner,
        setup=_init_worker,
        setup_args=(model_file, plan.arbiter, assist, plan.variability),
        desc="effort study",
        unit="episode",
        progress=progress,
        done_before=len(jobs) - len(todo),
        describe=lambda job: "episode {} {} {} seed {}".format(*job),
    )
    return [done[job] for job in jobs]


@dataclass(frozen=True)
class SummaryCell:
    """A metric's mean, 95 % CI and % change of the mean against unassisted (None for unassisted).

    ``count`` is the episodes the mean is over (those with a finite value); with fewer than 2
    the interval is the mean itself, and the tables print the mean alone.
    """

    mean: float
    low: float
    high: float
    change_pct: float | None
    count: int = 0


def summarize(results: Sequence[EpisodeMetrics]) -> dict[tuple[str, str], dict[str, SummaryCell]]:
    """(task, condition) -> metric -> mean, 95 % CI and % change against unassisted."""
    groups: dict[tuple[str, str], list[EpisodeMetrics]] = {}
    for result in results:
        groups.setdefault((result.task, result.condition), []).append(result)
    summary: dict[tuple[str, str], dict[str, SummaryCell]] = {}
    for (task, condition), rows in groups.items():
        cells = {}
        for name, _, _ in SUMMARY_METRICS:
            interval = mean_interval([float(getattr(row, name)) for row in rows])
            cells[name] = SummaryCell(interval.mean, interval.low, interval.high, None, interval.n)
        summary[(task, condition)] = cells
    for (task, condition), cells in summary.items():
        base = summary.get((task, "unassisted"))
        if base is None or condition == "unassisted":
            continue
        for name, cell in cells.items():
            reference = base[name].mean
            if math.isfinite(reference) and reference != 0.0 and math.isfinite(cell.mean):
                change = 100.0 * (cell.mean - reference) / abs(reference)
                cells[name] = dataclasses.replace(cell, change_pct=change)
    return summary


def goal_check(results: Sequence[EpisodeMetrics], *, condition: str = "intent") -> dict[str, float]:
    """The issue's goal quantities for ``condition`` against unassisted, averaged over tasks.

    ``*_change_pct``: mean over tasks of the per-task % change of the mean; success and
    contacts as rates per episode; wrong takeovers per episode.
    """
    summary = summarize(results)
    tasks = sorted({task for task, cond in summary if cond == condition and (task, "unassisted") in summary})
    if not tasks:
        raise ConfigurationError(f"goal check needs both {condition!r} and 'unassisted' episodes")
    out: dict[str, float] = {}
    for name in EFFORT_METRICS:
        changes = [summary[(task, condition)][name].change_pct for task in tasks]
        out[f"{name}_change_pct"] = float(np.mean([c for c in changes if c is not None])) if changes else math.nan
    picked = [r for r in results if r.condition == condition and r.task in tasks]
    base = [r for r in results if r.condition == "unassisted" and r.task in tasks]
    out["success_rate"] = float(np.mean([r.success for r in picked]))
    out["unassisted_success_rate"] = float(np.mean([r.success for r in base]))
    out["wrong_takeover_rate"] = float(np.mean([r.wrong_takeovers > 0 for r in picked]))
    out["contact_events"] = float(np.mean([r.contact_events for r in picked]))
    out["unassisted_contact_events"] = float(np.mean([r.contact_events for r in base]))
    return out


def _format(cell: SummaryCell, spec: str) -> str:
    if not math.isfinite(cell.mean):
        return "n/a"
    text = f"{cell.mean:{spec}}"
    if cell.count >= 2:
        text += f" [{cell.low:{spec}}, {cell.high:{spec}}]"
    if cell.change_pct is not None:
        text += f" ({cell.change_pct:+.0f} %)"
    return text


def _episode_counts(results: Sequence[EpisodeMetrics]) -> dict[tuple[str, str], int]:
    counts: dict[tuple[str, str], int] = {}
    for result in results:
        counts[(result.task, result.condition)] = counts.get((result.task, result.condition), 0) + 1
    return counts


def _row_order(summary: dict[tuple[str, str], dict[str, SummaryCell]]) -> list[tuple[str, str]]:
    return sorted(summary, key=lambda key: (key[0], CONDITIONS.index(key[1])))


def markdown_table(results: Sequence[EpisodeMetrics]) -> str:
    """Means [95 % CI] (% change against unassisted), one row per task and condition; every metric.

    A cell over one episode is its mean alone (no interval).
    """
    summary = summarize(results)
    header = "| task | condition | n | " + " | ".join(heading for _, heading, _ in SUMMARY_METRICS) + " |"
    lines = [header, "|" + "---|" * (3 + len(SUMMARY_METRICS))]
    counts = _episode_counts(results)
    for task, condition in _row_order(summary):
        cells = summary[(task, condition)]
        values = " | ".join(_format(cells[name], spec) for name, _, spec in SUMMARY_METRICS)
        lines.append(f"| {task} | {condition} | {counts[(task, condition)]} | {values} |")
    return "\n".join(lines)


def _key_cell(cell: SummaryCell, spec: str, *, interval: bool) -> str:
    """A compact cell: the mean, with ± the 95 % CI's half-width over 2 or more episodes."""
    if not math.isfinite(cell.mean):
        return "n/a"
    if interval and cell.count >= 2:
        return f"{cell.mean:{spec}}±{(cell.high - cell.low) / 2.0:{spec}}"
    return f"{cell.mean:{spec}}"


def _aligned(rows: Sequence[Sequence[str]], *, numeric_from: int) -> list[str]:
    """Rows (the first the headings) as a padded Markdown table; columns from ``numeric_from`` right-aligned."""
    widths = [max(len(row[column]) for row in rows) for column in range(len(rows[0]))]

    def line(row: Sequence[str]) -> str:
        cells = [
            text.rjust(width) if column >= numeric_from else text.ljust(width)
            for column, (text, width) in enumerate(zip(row, widths, strict=True))
        ]
        return "| " + " | ".join(cells) + " |"

    rule = "|" + "|".join(("-" * (w + 1) + ":") if c >= numeric_from else "-" * (w + 2) for c, w in enumerate(widths))
    return [line(rows[0]), rule + "|", *(line(row) for row in rows[1:])]


def compact_table(results: Sequence[EpisodeMetrics], *, width: int = 100) -> str:
    """The key figures (:data:`KEY_METRICS`) as a Markdown table no wider than ``width`` characters.

    One row per task and condition: n episodes, then each figure's mean, ± the half-width of its
    95 % CI where the cell has 2 or more episodes (none over one); if those intervals would make
    a row wider than ``width``, means only (the intervals are in :func:`markdown_table`). Below
    it the legend (units) and, per assisted condition, the mean over tasks of the % change
    against unassisted of time, path and clutches; all lines wrapped to ``width``.
    """
    if width < 40:
        raise ValueError(f"width must be at least 40 characters, got {width}")
    summary = summarize(results)
    counts = _episode_counts(results)
    headings = ["task", "condition", "n", *(heading for _, heading, _ in KEY_METRICS)]
    for interval in (True, False):
        rows = [headings]
        for task, condition in _row_order(summary):
            cells = summary[(task, condition)]
            figures = [_key_cell(cells[name], spec, interval=interval) for name, _, spec in KEY_METRICS]
            rows.append([task, condition, str(counts[(task, condition)]), *figures])
        table = _aligned(rows, numeric_from=2)
        if max(len(line) for line in table) <= width:
            break
    notes = [KEY_LEGEND]
    if any(cell.count >= 2 for cells in summary.values() for cell in cells.values()):
        notes.append(
            "± is the half-width of the 95 % CI." if interval else "Means; their 95 % CIs are in the full table."
        )
    tasks = sorted({task for task, _ in summary})
    for condition in CONDITIONS:
        paired = [task for task in tasks if (task, condition) in summary and (task, "unassisted") in summary]
        if condition == "unassisted" or not paired:
            continue
        changes = []
        for name, label in KEY_CHANGES:
            values = [summary[(task, condition)][name].change_pct for task in paired]
            finite = [value for value in values if value is not None]
            changes.append(f"{label} {np.mean(finite):+.0f} %" if finite else f"{label} n/a")
        notes.append(f"{condition} vs unassisted, mean change over {len(paired)} tasks: {', '.join(changes)}.")
    wrapped = [line for note in notes for line in textwrap.wrap(note, width)]
    return "\n".join([*table, "", *wrapped])


def write_results(results: Sequence[EpisodeMetrics], out: Path) -> dict[str, Path]:
    """episodes.csv (one row per episode), summary.csv, summary.md; their paths."""
    out.mkdir(parents=True, exist_ok=True)
    names = [field.name for field in fields(EpisodeMetrics)]
    paths = {"episodes": out / "episodes.csv", "summary_csv": out / "summary.csv", "summary_md": out / "summary.md"}
    with paths["episodes"].open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=names)
        writer.writeheader()
        writer.writerows(result.row() for result in results)
    summary = summarize(results)
    with paths["summary_csv"].open("w", newline="") as stream:
        table = csv.writer(stream)
        table.writerow(["task", "condition", "metric", "mean", "ci_low", "ci_high", "change_pct_vs_unassisted"])
        for (task, condition), cells in sorted(summary.items()):
            for name, cell in cells.items():
                change = "" if cell.change_pct is None else f"{cell.change_pct:.3f}"
                table.writerow([task, condition, name, cell.mean, cell.low, cell.high, change])
    paths["summary_md"].write_text(markdown_table(results) + "\n")
    return paths

"""Choosing the arbiter's engage thresholds on validation operators.

Validation operators are personas sampled from the persona distribution with a fixed seed:
neither the training personas the intent model saw nor the held-out ones the study tests on.
Each does every task unassisted while the online recogniser runs; until the assist engages,
that probability stream is exactly what the arbiter sees, so the arbiter (on-threshold, margin,
k consecutive decisions, and its releases) can be replayed on it for every candidate setting,
counting every engagement over the whole stream, not only the first: a setting that engages
right and then, as the probabilities wobble, lets go and engages on another task is wrong.
The choice: the setting with the shortest mean time to a correct engagement among those whose
wrong streams stay at or below ``max_wrong_rate``; a stream with no correct engagement counts
its whole duration as latency (no help is the slowest help).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

import glovebox_env  # noqa: F401
from agents.autocomplete.arbiter import Arbiter, ArbiterEvent, ArbiterParams
from agents.episode.hooks import RecognizerHook, RecognizerSource
from glovebox_env.env import GloveboxEnv
from glovebox_env.episode import Episode
from glovebox_env.errors import ConfigurationError
from glovebox_env.operators import HumanOperator, sample_persona
from glovebox_env.operators.persona import Persona
from glovebox_env.operators.variability import DEFAULT_VARIABILITY, variability_level
from intent.model import IntentModel
from intent.online import OnlineRecognizer
from scaleout import Backend, FileBundle, run_jobs

#: Seed of the validation personas (other seeds give other validation operators).
VALIDATION_PERSONA_SEED = 2024
#: Candidate settings swept (the off-threshold and ramps are not part of the engage rule).
ON_THRESHOLDS = (0.7, 0.8, 0.9, 0.95)
MARGINS = (0.2, 0.4, 0.6)
CONSECUTIVE = (10, 30, 60, 100, 200, 300, 400, 600)


def validation_personas(count: int, *, seed: int = VALIDATION_PERSONA_SEED) -> list[Persona]:
    """``count`` personas sampled with ``seed``, named validation1, validation2, ..."""
    rng = np.random.default_rng(seed)
    return [sample_persona(rng, name=f"validation{index + 1}") for index in range(count)]


@dataclass(frozen=True)
class ProbabilityStream:
    """The recogniser's probabilities over one unassisted episode.

    Attributes:
        task: the task the operator did.
        persona: who did it.
        true_class: its class index.
        probabilities: (T, K), one row per env step.
        dt_s: env step [s].
    """

    task: str
    persona: str
    true_class: int
    probabilities: NDArray[np.float32]
    dt_s: float


def record_stream(
    *, model: IntentModel, task: str, persona: Persona, seed: int, variability: str = DEFAULT_VARIABILITY
) -> ProbabilityStream:
    """Run ``persona`` through ``task`` unassisted at ``variability``, recording the recogniser's output.

    The episode is the person's first trial of the task, as in the effort study.
    """
    names = tuple(model.label_map.names)
    if task not in names:
        raise ConfigurationError(f"task {task!r} is not one of the model's classes {names}")
    env = gym.make("Glovebox-v0", task=task)
    core = env.unwrapped
    assert isinstance(core, GloveboxEnv)
    observation, info = env.reset(seed=seed)
    operator = HumanOperator.first_trial(core, persona=persona, seed=seed, variability=variability)
    recognizer = RecognizerHook(RecognizerSource(OnlineRecognizer(model)), include_start=False, keep=True)
    Episode(env, observation=observation, info=info, driver=operator.act, hooks=[recognizer]).run()
    env.close()
    rows = recognizer.history
    return ProbabilityStream(task, persona.name, names.index(task), np.asarray(rows), core.dt)


def replay_engagements(
    probabilities: NDArray[np.floating], *, task_names: tuple[str, ...], params: ArbiterParams, dt_s: float
) -> list[tuple[int, int]]:
    """(step, class) of every engagement the arbiter makes on a stream (T, K).

    The stream is of an operator working alone; the real :class:`~agents.autocomplete.arbiter.Arbiter`
    releases and re-engages as the probabilities move (the operator's hand active, moving with
    the assist's heading: no override).
    """
    arbiter = Arbiter(task_names=task_names, params=params, dt_s=dt_s)
    moving = np.array([2.0 * params.active_speed_m_s + 1e-3, 0.0, 0.0])
    engagements = []
    for step, row in enumerate(probabilities):
        decision = arbiter.update(row, operator_velocity_world_m_s=moving, assist_heading_world_m=moving)
        if decision.event is ArbiterEvent.ENGAGE:
            engagements.append((step, task_names.index(str(decision.task))))
    return engagements


@dataclass(frozen=True)
class SweepRow:
    """How one candidate setting does on the validation streams."""

    on_threshold: float
    margin: float
    consecutive: int
    wrong_rate: float
    engaged_rate: float
    mean_latency_s: float


def sweep(streams: Sequence[ProbabilityStream], *, task_names: tuple[str, ...]) -> list[SweepRow]:
    """Replay every candidate setting on every stream.

    A stream counts as wrong when any engagement on it is on another task, as engaged when
    one is on its task; its latency is the time to the first engagement on its task (the whole
    stream when there is none).
    """
    if not streams:
        raise ConfigurationError("no validation streams to choose thresholds on")
    rows = []
    for on, margin, consecutive in itertools.product(ON_THRESHOLDS, MARGINS, CONSECUTIVE):
        params = ArbiterParams(
            on_threshold=on, margin=margin, consecutive=consecutive, off_threshold=_off_threshold(on)
        )
        wrong = engaged = 0
        latencies = []
        for stream in streams:
            hits = replay_engagements(stream.probabilities, task_names=task_names, params=params, dt_s=stream.dt_s)
            right = [step for step, index in hits if index == stream.true_class]
            wrong += any(index != stream.true_class for _, index in hits)
            engaged += bool(right)
            latencies.append(((right[0] + 1) if right else len(stream.probabilities)) * stream.dt_s)
        count = len(streams)
        rows.append(SweepRow(on, margin, consecutive, wrong / count, engaged / count, float(np.mean(latencies))))
    return rows


def _off_threshold(on_threshold: float) -> float:
    """The release threshold that goes with an on-threshold: the default, or 0.1 below it."""
    return min(ArbiterParams().off_threshold, on_threshold - 0.1)


def choose(rows: Sequence[SweepRow], *, max_wrong_rate: float) -> SweepRow:
    """The fastest setting within the wrong-engagement budget (the safest if none is)."""
    allowed = [row for row in rows if row.wrong_rate <= max_wrong_rate]
    if not allowed:
        return min(rows, key=lambda row: (row.wrong_rate, row.mean_latency_s))
    return min(allowed, key=lambda row: (row.mean_latency_s, -row.consecutive))


#: The intent model a validation worker process loaded (:func:`_init_worker`).
_WORKER: dict[str, IntentModel] = {}


def _init_worker(model: FileBundle) -> None:
    """A worker's intent model, from its file sent by value (no shared filesystem); torch on one thread.

    One thread in the driver too (one local worker): the same probabilities on any backend.
    """
    import torch

    torch.set_num_threads(1)
    _WORKER["model"] = IntentModel.load(model.materialise())


def _record_job(job: tuple[str, Persona, int, str]) -> ProbabilityStream:
    """One validation episode in a worker: (task, persona, seed, variability) -> its stream."""
    task, persona, seed, variability = job
    return record_stream(model=_WORKER["model"], task=task, persona=persona, seed=seed, variability=variability)


def tune_thresholds(
    *,
    model_path: Path | str,
    tasks: Sequence[str],
    personas: Sequence[Persona],
    seeds: Sequence[int],
    max_wrong_rate: float = 0.01,
    variability: str = DEFAULT_VARIABILITY,
    progress: bool = True,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
) -> tuple[ArbiterParams, list[SweepRow], SweepRow]:
    """Record the validation streams at ``variability``, sweep, and return the chosen ArbiterParams.

    ``model_path``: the intent model (.pt). One stream per task x persona x seed, recorded on
    ``backend`` (:data:`scaleout.BACKENDS`) with ``workers`` processes or Ray CPUs (``ray_address``:
    a cluster to join), the model sent to them by value; the sweep runs here on the streams in
    that job order, so the choice does not depend on the workers. Streams that fail to record
    are listed in :class:`scaleout.JobsFailedError`, and nothing is chosen.
    """
    variability_level(variability)  # an unknown level is named before anything runs
    names = tuple(IntentModel.load(model_path).label_map.names)  # a bad file fails here, once
    unknown = [task for task in tasks if task not in names]
    if unknown:
        raise ConfigurationError(f"tasks {unknown} are not among the model's classes {names}")
    jobs = [(task, persona, seed, variability) for task in tasks for persona in personas for seed in seeds]
    recorded: dict[int, ProbabilityStream] = {}

    def keep(index: int, stream: ProbabilityStream) -> None:
        recorded[index] = stream

    run_jobs(
        _record_job,
        jobs,
        keep,
        backend=Backend(backend, workers=workers, address=ray_address),
        setup=_init_worker,
        setup_args=(FileBundle.of(model_path),),
        desc="validation episodes",
        unit="episode",
        progress=progress,
        describe=lambda job: f"validation episode {job[0]} {job[1].name} seed {job[2]}",
    )
    streams = [recorded[index] for index in range(len(jobs))]
    rows = sweep(streams, task_names=names)
    best = choose(rows, max_wrong_rate=max_wrong_rate)
    params = ArbiterParams(
        on_threshold=best.on_threshold,
        margin=best.margin,
        consecutive=best.consecutive,
        off_threshold=_off_threshold(best.on_threshold),
    )
    return params, rows, best


def sweep_table(rows: Sequence[SweepRow], chosen: SweepRow) -> str:
    """The sweep as a Markdown table, the chosen row marked."""
    lines = ["| on | margin | k | wrong | engaged | mean latency s |", "|---|---|---|---|---|---|"]
    for row in rows:
        mark = " **chosen**" if row == chosen else ""
        latency = "nan" if math.isnan(row.mean_latency_s) else f"{row.mean_latency_s:.2f}"
        lines.append(
            f"| {row.on_threshold} | {row.margin} | {row.consecutive} | {row.wrong_rate:.3f} | "
            f"{row.engaged_rate:.3f} | {latency}{mark} |"
        )
    return "\n".join(lines)

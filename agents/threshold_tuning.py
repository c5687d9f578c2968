"""Choosing the arbiter's engage thresholds on validation operators.

Validation operators are personas sampled from the persona distribution with a fixed seed:
neither the training personas the intent model saw nor the held-out ones the study tests on.
Each does every task unassisted while the online recogniser runs; until the assist engages,
that probability stream is exactly what the arbiter sees, so the engage rule (on-threshold,
margin, k consecutive decisions) can be replayed on it for every candidate setting. The choice:
the setting with the shortest mean time to a correct engagement among those whose wrong
engagements stay at or below ``max_wrong_rate``; a stream with no engagement counts its whole
duration as latency (no help is the slowest help).
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

import glovebox_env  # noqa: F401
from agents.arbiter import ArbiterParams
from glovebox_env.env import GloveboxEnv
from glovebox_env.errors import ConfigurationError
from glovebox_env.operators import HumanOperator, sample_persona
from glovebox_env.operators.persona import Persona
from intent.model import IntentModel
from intent.online import OnlineRecognizer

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


def record_stream(*, model: IntentModel, task: str, persona: Persona, seed: int) -> ProbabilityStream:
    """Run ``persona`` through ``task`` unassisted, recording the recogniser's output."""
    names = tuple(model.label_map.names)
    if task not in names:
        raise ConfigurationError(f"task {task!r} is not one of the model's classes {names}")
    recognizer = OnlineRecognizer(model)
    env = gym.make("Glovebox-v0", task=task)
    core = env.unwrapped
    assert isinstance(core, GloveboxEnv)
    observation, _ = env.reset(seed=seed)
    operator = HumanOperator.for_env(core, persona=persona, rng=np.random.default_rng(seed))
    rows = []
    for _ in range(env.spec.max_episode_steps if env.spec and env.spec.max_episode_steps else 12000):
        observation, _, terminated, truncated, _ = env.step(operator.act(observation))
        rows.append(recognizer.update(observation["joint_state"]).probabilities)
        if terminated or truncated:
            break
    env.close()
    return ProbabilityStream(task, persona.name, names.index(task), np.asarray(rows), core.dt)


def first_engagement(
    probabilities: NDArray[np.floating], *, on_threshold: float, margin: float, consecutive: int
) -> tuple[int, int] | None:
    """(step, class) at which the engage rule first fires on a stream (T, K), else None."""
    ordered = np.sort(probabilities, axis=1)
    top, runner_up = ordered[:, -1], ordered[:, -2]
    best = probabilities.argmax(axis=1)
    passing = (top >= on_threshold) & (top - runner_up >= margin)
    streak, previous = 0, -1
    for step in range(len(best)):
        if passing[step]:
            streak = streak + 1 if best[step] == previous else 1
            previous = int(best[step])
            if streak >= consecutive:
                return step, previous
        else:
            streak, previous = 0, -1
    return None


@dataclass(frozen=True)
class SweepRow:
    """How one candidate setting does on the validation streams."""

    on_threshold: float
    margin: float
    consecutive: int
    wrong_rate: float
    engaged_rate: float
    mean_latency_s: float


def sweep(streams: Sequence[ProbabilityStream]) -> list[SweepRow]:
    """Replay every candidate setting on every stream."""
    if not streams:
        raise ConfigurationError("no validation streams to choose thresholds on")
    rows = []
    for on, margin, consecutive in itertools.product(ON_THRESHOLDS, MARGINS, CONSECUTIVE):
        wrong = engaged = 0
        latencies = []
        for stream in streams:
            hit = first_engagement(stream.probabilities, on_threshold=on, margin=margin, consecutive=consecutive)
            if hit is not None and hit[1] == stream.true_class:
                engaged += 1
                latencies.append((hit[0] + 1) * stream.dt_s)
            else:
                wrong += hit is not None
                latencies.append(len(stream.probabilities) * stream.dt_s)
        count = len(streams)
        rows.append(SweepRow(on, margin, consecutive, wrong / count, engaged / count, float(np.mean(latencies))))
    return rows


def choose(rows: Sequence[SweepRow], *, max_wrong_rate: float) -> SweepRow:
    """The fastest setting within the wrong-engagement budget (the safest if none is)."""
    allowed = [row for row in rows if row.wrong_rate <= max_wrong_rate]
    if not allowed:
        return min(rows, key=lambda row: (row.wrong_rate, row.mean_latency_s))
    return min(allowed, key=lambda row: (row.mean_latency_s, -row.consecutive))


def tune_thresholds(
    *,
    model: IntentModel,
    tasks: Sequence[str],
    personas: Sequence[Persona],
    seeds: Sequence[int],
    max_wrong_rate: float = 0.01,
    progress: bool = True,
) -> tuple[ArbiterParams, list[SweepRow], SweepRow]:
    """Record the validation streams, sweep, and return the chosen ArbiterParams."""
    jobs = [(task, persona, seed) for task in tasks for persona in personas for seed in seeds]
    streams = [
        record_stream(model=model, task=task, persona=persona, seed=seed)
        for task, persona, seed in tqdm(jobs, desc="validation episodes", disable=not progress)
    ]
    rows = sweep(streams)
    best = choose(rows, max_wrong_rate=max_wrong_rate)
    params = ArbiterParams(
        on_threshold=best.on_threshold,
        margin=best.margin,
        consecutive=best.consecutive,
        off_threshold=min(ArbiterParams().off_threshold, best.on_threshold - 0.1),
    )
    return params, rows, best


def save_arbiter_params(path: Path, params: ArbiterParams, *, provenance: dict[str, object]) -> None:
    """Write the chosen parameters with how they were chosen (JSON)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(path.suffix + ".tmp")
    temporary.write_text(json.dumps({"arbiter": asdict(params), "provenance": provenance}, indent=2) + "\n")
    temporary.replace(path)


def load_arbiter_params(path: Path) -> ArbiterParams:
    """Read parameters written by :func:`save_arbiter_params`; a bad file says what is wrong."""
    try:
        document = json.loads(Path(path).read_text())
        values = document["arbiter"]
        return ArbiterParams(**values)
    except FileNotFoundError:
        raise ConfigurationError(f"no arbiter parameters at {path}") from None
    except (json.JSONDecodeError, KeyError, TypeError) as error:
        raise ConfigurationError(f"{path} is not an arbiter-parameter file ({error})") from None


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

"""The paper's experiments E1-E8 and its data-1 experiment D1, under its protocol and a grouped one.

Each experiment picks classes from data 2 (one operator, tasks 1-6 in succession) and data 3
(grid survey by six operators), as the paper's Table II does; D1 classifies the six autonomous
plan executions of data 1 from their own channels. Protocols:

* ``paper 80/10/10``, ``paper 70/15/15``, ``paper 60/20/20`` — as published: trials split at
  random (stratified by class), the standardiser fitted on all trials of the experiment (test
  included), trials zero-padded to one length sized on all of them, the flatten-head CNN.
* ``grouped`` — the honest one: whole recording blocks (data 2's trial k: tasks 1-6 recorded in
  succession; data 1's trial number) and whole operators (data 3) to one side only, 60/20/20 of the groups within each
  data set, the standardiser fitted and the padding length sized on the training trials only
  (longer test trials are cropped). Same network.

Every protocol runs over several seeds; tables give the mean macro-F1 with a 95 % t-interval.
Beside the CNN, on the same splits: the duration-only control, and MiniRocket where aeon is
installed.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from intent.baselines import duration_only_predict, minirocket_available, minirocket_predict
from intent.metrics import ClassificationScores, mean_interval, score
from intent.model import LabelMap
from intent.network import IntentNetConfig
from intent.preprocessing import padded_length
from intent.recording import Recording
from intent.splits import PAPER_SPLITS, Split, grouped_split, random_split
from intent.standardizer import ChannelStandardizer
from intent.training import TrainingConfig, train_intent_model
from scaleout import Backend, in_worker, run_jobs

GROUPED = "grouped"
PROTOCOLS: tuple[str, ...] = (*(f"paper {name}" for name in PAPER_SPLITS), GROUPED)
GROUPED_FRACTIONS = (0.6, 0.2, 0.2)
METHODS = ("cnn", "duration_only", "minirocket")

_DATA2_TASKS = {
    1: "post_in",
    2: "place_floor",
    3: "grasp_sensor",
    4: "radiation_survey",
    5: "return_sensor",
    6: "post_out",
}


@dataclass(frozen=True)
class Experiment:
    """One of the paper's experiments.

    Attributes:
        name: E1 ... E8.
        description: the paper's Table II wording.
        classes: per class, its name and the (data set, task label) trials it takes.
        paper_f1: the macro-F1 the paper reports (Fig. 11).
    """

    name: str
    description: str
    classes: tuple[tuple[str, tuple[tuple[str, int], ...]], ...]
    paper_f1: float


def _task(label: int) -> tuple[str, tuple[tuple[str, int], ...]]:
    return _DATA2_TASKS[label], (("data2", label),)


_GRID = ("grid_survey", (("data3", 7),))
EXPERIMENTS: dict[str, Experiment] = {
    "D1": Experiment(
        "D1",
        "6 autonomous tasks (data 1: pose, wrench, torques, fingers)",
        tuple((_DATA2_TASKS[label], (("data1", label),)) for label in range(1, 7)),
        1.00,
    ),
    "E1": Experiment("E1", "Post object in glovebox & radiation survey (data 2)", (_task(1), _task(4)), 1.00),
    "E2": Experiment("E2", "Place object on glovebox floor & radiation survey (data 2)", (_task(2), _task(4)), 1.00),
    "E3": Experiment("E3", "Grasp radiation sensor & radiation survey (data 2)", (_task(3), _task(4)), 0.75),
    "E4": Experiment("E4", "Grasp object and post out & radiation survey (data 2)", (_task(6), _task(4)), 1.00),
    "E5": Experiment("E5", "6 task classes (data 2)", tuple(_task(label) for label in range(1, 7)), 0.67),
    "E6": Experiment(
        "E6", "Place object & radiation survey & grid survey (data 2 & 3)", (_task(2), _task(4), _GRID), 0.94
    ),
    "E7": Experiment(
        "E7",
        "Data 2 tasks except radiation survey as one class & grid survey (data 3)",
        (("data2_tasks", tuple(("data2", label) for label in (1, 2, 3, 5, 6))), _GRID),
        0.95,
    ),
    "E8": Experiment(
        "E8",
        "All data 2 tasks as one class & grid survey (data 3)",
        (("data2_tasks", tuple(("data2", label) for label in range(1, 7))), _GRID),
        1.00,
    ),
}


def experiment_recordings(experiment: Experiment, sources: Mapping[str, Sequence[Recording]]) -> list[Recording]:
    """The experiment's trials, relabelled 1..K by class; groups prefixed with their data set."""
    chosen = []
    for index, (name, members) in enumerate(experiment.classes, start=1):
        for source, label in members:
            if source not in sources:
                raise ValueError(f"{experiment.name} needs {source}; give its folder")
            matches = [r for r in sources[source] if r.label == label]
            if not matches:
                raise ValueError(f"{experiment.name}: {source} has no trials of task {label}")
            chosen += [Recording(r.data, index, f"{source}/{r.group}", r.name, name, r.channels) for r in matches]
    return chosen


@dataclass(frozen=True)
class RunResult:
    """One method on one split."""

    experiment: str
    protocol: str
    method: str
    seed: int
    scores: ClassificationScores


def _split(protocol: str, recordings: Sequence[Recording], seed: int) -> Split:
    labels = [r.label for r in recordings]
    if protocol == GROUPED:
        # Within each data set, so both keep test groups (data 3's operators are one class).
        parts = [Split((), (), ())]
        for source in sorted({r.group.split("/")[0] for r in recordings}):
            members = [i for i, r in enumerate(recordings) if r.group.startswith(source + "/")]
            part = grouped_split(
                [labels[i] for i in members], [recordings[i].group for i in members], GROUPED_FRACTIONS, seed=seed
            )
            parts.append(Split(*(tuple(members[i] for i in side) for side in (part.train, part.validation, part.test))))
        return Split(
            *(tuple(sorted(sum((getattr(p, side) for p in parts), ()))) for side in ("train", "validation", "test"))
        )
    return random_split(labels, PAPER_SPLITS[protocol.removeprefix("paper ")], seed=seed)


@dataclass(frozen=True)
class _Prepared:
    """What every split of one experiment shares: its trials and the paper's leaked preprocessing."""

    recordings: list[Recording]
    names: tuple[str, ...]
    label_map: LabelMap
    leaked: ChannelStandardizer
    leaked_length: int


#: One job: an experiment, a protocol and a seed; every method runs on its split.
_Job = tuple[Experiment, str, int]

#: A worker's inputs (set by :func:`_set_up_worker`) and, per experiment, its :class:`_Prepared`.
_WORKER: dict[str, Any] = {}


def _set_up_worker(
    sources: Mapping[str, Sequence[Recording]], training: TrainingConfig, methods: tuple[str, ...]
) -> None:
    """Once per worker process: keep the recordings, the training settings and the methods.

    A worker process of its own (spawned, or a Ray worker) trains on one torch thread, since its
    neighbours use the other cores; one local worker runs in the driver and leaves its threads as
    they are (``--threads``).
    """
    if in_worker():
        import torch

        torch.set_num_threads(1)
    _WORKER.clear()
    _WORKER.update(sources=sources, training=training, methods=methods, prepared={})


def _prepared(experiment: Experiment) -> _Prepared:
    """The experiment's trials, labels and leaked preprocessing, computed once per worker."""
    cache: dict[Experiment, _Prepared] = _WORKER["prepared"]
    if experiment not in cache:
        recordings = experiment_recordings(experiment, _WORKER["sources"])
        names = tuple(name for name, _ in experiment.classes)
        cache[experiment] = _Prepared(
            recordings,
            names,
            LabelMap(tuple(range(1, len(names) + 1)), names),
            ChannelStandardizer.fit(recordings),  # the paper's: statistics over all trials
            padded_length([r.data.shape[0] for r in recordings]),  # and padding sized on all
        )
    return cache[experiment]


def _run_split(job: _Job) -> list[RunResult]:
    """Every method on one (experiment, protocol, seed) split; runs in a worker."""
    experiment, protocol, seed = job
    prepared = _prepared(experiment)
    training: TrainingConfig = _WORKER["training"]
    recordings, names = prepared.recordings, prepared.names
    train, validation, test = _split(protocol, recordings, seed).take(recordings)
    grouped = protocol == GROUPED
    standardizer = ChannelStandardizer.fit(train) if grouped else prepared.leaked
    length = padded_length([r.data.shape[0] for r in train]) if grouped else prepared.leaked_length
    true = np.array([r.label - 1 for r in test])
    train_targets = np.array([r.label - 1 for r in train])
    results = []
    for method in _WORKER["methods"]:
        if method == "minirocket" and not minirocket_available():
            continue
        if method == "cnn":
            model, _ = train_intent_model(
                train,
                validation,
                net_config=IntentNetConfig(
                    num_classes=len(names),
                    in_channels=len(recordings[0].channels),
                    head="flatten",
                    length_frames=length,
                ),
                training=TrainingConfig(**{**training.__dict__, "seed": seed, "min_prefix_fraction": 1.0}),
                label_map=prepared.label_map,
                standardizer=standardizer,
                progress=False,
            )
            predicted = model.predict_proba(test).argmax(axis=1)
        elif method == "duration_only":
            predicted = duration_only_predict(train, train_targets, test)
        else:
            predicted = minirocket_predict(
                train, train_targets, test, length_frames=length, seed=seed, standardizer=standardizer
            )
        results.append(RunResult(experiment.name, protocol, method, seed, score(true, predicted, names)))
    return results


def _run(
    experiments: Sequence[Experiment],
    sources: Mapping[str, Sequence[Recording]],
    *,
    seeds: Sequence[int],
    protocols: Sequence[str],
    training: TrainingConfig | None,
    methods: Sequence[str],
    workers: int,
    backend: str,
    ray_address: str | None,
    show_progress: bool,
) -> list[RunResult]:
    """Each (experiment, protocol, seed) as one job; results in that order, then the methods'."""
    unknown = sorted(set(protocols) - set(PROTOCOLS)) + sorted(set(methods) - set(METHODS))
    if unknown:
        raise ValueError(
            f"unknown protocols or methods {unknown}; protocols: {list(PROTOCOLS)}, methods: {list(METHODS)}"
        )
    for experiment in experiments:
        experiment_recordings(experiment, sources)  # a missing data set or task fails here, before any job
    where = Backend(backend, workers=workers, address=ray_address)
    jobs: list[_Job] = [
        (experiment, protocol, seed) for experiment in experiments for protocol in protocols for seed in seeds
    ]
    done: dict[int, list[RunResult]] = {}
    try:
        run_jobs(
            _run_split,
            jobs,
            done.__setitem__,
            backend=where,
            setup=_set_up_worker,
            setup_args=(sources, training or TrainingConfig(), tuple(methods)),
            desc="E1-E8",
            unit="split",
            progress=show_progress,
            describe=lambda job: f"{job[0].name} {job[1]} seed {job[2]}",
        )
    finally:
        _WORKER.clear()  # one local worker kept its inputs in this process
    return [result for index in range(len(jobs)) for result in done[index]]


def run_experiment(
    experiment: Experiment,
    sources: Mapping[str, Sequence[Recording]],
    *,
    seeds: Sequence[int] = (0, 1, 2, 3, 4),
    protocols: Sequence[str] = PROTOCOLS,
    training: TrainingConfig | None = None,
    methods: Sequence[str] = METHODS,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    show_progress: bool = False,
) -> list[RunResult]:
    """Every protocol x seed x method of one experiment, as :func:`run_experiments` runs them."""
    return _run(
        [experiment],
        sources,
        seeds=seeds,
        protocols=protocols,
        training=training,
        methods=methods,
        workers=workers,
        backend=backend,
        ray_address=ray_address,
        show_progress=show_progress,
    )


def run_experiments(
    sources: Mapping[str, Sequence[Recording]],
    *,
    names: Sequence[str] = tuple(EXPERIMENTS),
    seeds: Sequence[int] = (0, 1, 2, 3, 4),
    protocols: Sequence[str] = PROTOCOLS,
    training: TrainingConfig | None = None,
    methods: Sequence[str] = METHODS,
    show_progress: bool = True,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
) -> list[RunResult]:
    """Several experiments; results by experiment, protocol, seed, then method, however they ran.

    Each (experiment, protocol, seed) is one job of :func:`scaleout.run_jobs` on ``backend``
    (:data:`scaleout.BACKENDS`) with ``workers`` processes or Ray CPUs (``ray_address``: a cluster
    to join). One local worker runs the jobs in this process, as the package always did; more,
    or Ray, get the recordings by value once per worker process, derive each experiment's trials
    and the paper's leaked standardiser there, and train on one torch thread each. The results
    come back to this process, which alone writes (:func:`write_results`); they are the same for
    any backend and worker count. Unknown names, protocols or methods, and a missing data set,
    fail before any job runs; jobs that raise are listed in :class:`scaleout.JobsFailedError`
    once the others have run (and nothing is returned).
    """
    unknown = [name for name in names if name not in EXPERIMENTS]
    if unknown:
        raise ValueError(f"unknown experiments {unknown}; valid: {list(EXPERIMENTS)}")
    return _run(
        [EXPERIMENTS[name] for name in names],
        sources,
        seeds=seeds,
        protocols=protocols,
        training=training,
        methods=methods,
        workers=workers,
        backend=backend,
        ray_address=ray_address,
        show_progress=show_progress,
    )


def summary_rows(results: Sequence[RunResult]) -> list[dict[str, object]]:
    """Per experiment x protocol x method: mean macro-F1, 95 % CI and seed count."""
    keys = sorted(
        {(r.experiment, r.protocol, r.method) for r in results}, key=lambda k: (k[0], PROTOCOLS.index(k[1]), k[2])
    )
    rows = []
    for experiment, protocol, method in keys:
        values = [
            r.scores.macro_f1 for r in results if (r.experiment, r.protocol, r.method) == (experiment, protocol, method)
        ]
        interval = mean_interval(values)
        rows.append(
            {
                "experiment": experiment,
                "protocol": protocol,
                "method": method,
                "macro_f1_mean": round(interval.mean, 4),
                "ci95_low": round(interval.low, 4),
                "ci95_high": round(interval.high, 4),
                "seeds": interval.n,
                "paper_f1": EXPERIMENTS[experiment].paper_f1,
            }
        )
    return rows


def markdown_table(results: Sequence[RunResult]) -> str:
    """E1-E8 as one table: the paper's F1, then mean ± 95 % CI per protocol and method."""
    columns = [(p, "cnn") for p in PROTOCOLS] + [
        (GROUPED, "duration_only"),
        ("paper 80/10/10", "duration_only"),
        (GROUPED, "minirocket"),
    ]
    present = {(r.protocol, r.method) for r in results}
    columns = [c for c in columns if c in present]
    header = ["E", "description", "paper"] + [f"{method.replace('_', '-')} {protocol}" for protocol, method in columns]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name in sorted({r.experiment for r in results}):
        cells = [name, EXPERIMENTS[name].description, f"{EXPERIMENTS[name].paper_f1:.2f}"]
        for protocol, method in columns:
            values = [
                r.scores.macro_f1 for r in results if (r.experiment, r.protocol, r.method) == (name, protocol, method)
            ]
            cells.append(str(mean_interval(values)) if values else "")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_results(results: Sequence[RunResult], out: Path) -> dict[str, Path]:
    """results.csv (every run), summary.csv, summary.md, results.json (with confusion matrices)."""
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "runs": out / "results.csv",
        "summary": out / "summary.csv",
        "table": out / "summary.md",
        "json": out / "results.json",
    }
    with paths["runs"].open("w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(["experiment", "protocol", "method", "seed", "macro_f1", "accuracy"])
        for r in results:
            writer.writerow(
                [r.experiment, r.protocol, r.method, r.seed, f"{r.scores.macro_f1:.4f}", f"{r.scores.accuracy:.4f}"]
            )
    rows = summary_rows(results)
    with paths["summary"].open("w", newline="") as stream:
        summary = csv.DictWriter(stream, fieldnames=list(rows[0]) if rows else ["experiment"])
        summary.writeheader()
        summary.writerows(rows)
    paths["table"].write_text(markdown_table(results))
    paths["json"].write_text(
        json.dumps(
            [
                {
                    "experiment": r.experiment,
                    "protocol": r.protocol,
                    "method": r.method,
                    "seed": r.seed,
                    **r.scores.to_dict(),
                }
                for r in results
            ],
            indent=1,
        )
    )
    return paths

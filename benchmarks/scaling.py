"""Scale-out: the same sweeps on ``local`` and ``ray``, with 1 and 2 workers, and Ray's cost per job.

Two sweeps, each run through the function its command calls:

- ``generate --preset operators`` (:func:`~glovebox_env.datasets.generation.generate`): every
  task by every named operator, ``--trials`` each, at ``--fidelity``;
- ``evaluate --seeds 2`` (:func:`~agents.study.effort_study.run_study`): the held-out operators
  on ``--tasks`` (all seven) under the study's four conditions, with the shipped model and
  thresholds, as the command runs it.

Each sweep runs on each backend with 1 and 2 workers, into a fresh folder each time, timed from
the call to its return as the command would be (a Ray run includes starting its local instance of that many
CPUs and its workers' first imports; a local run of 2 includes spawning its processes). The
in-process local run of 1 worker follows an untimed warm-up trial, as every worker pays for
loading the compiled loops once. With ``--rounds`` above 1 the runs of 1 and 2 workers alternate
and the fastest of each counts (as timeit's: a shared machine's load only ever slows a run, and
its speed drifts over minutes). Reported per backend: jobs per second with 1 and 2 workers and
the scaling efficiency, rate(2) / (2 x rate(1)).

The runner's cost per job, on one worker: the first 48 generation trials and 32 study episodes
through :func:`scaleout.run_jobs`, each job timing itself in its worker, on a one-CPU Ray instance
(its worker warmed by two jobs) and in this process (local, one worker). The cost is what the
driver's wall time adds to the jobs' own: (wall - sum of job times) / jobs, shipping the job out,
its result back and the driver's writes; measured within one run, so the machine's drift does
not enter it. Also the time to start the Ray instance, paid once per command.

The outputs of every run are compared byte for byte with the local run of 1 worker.

Usage: python benchmarks/scaling.py [--trials 3] [--fidelity fast] [--tasks post_in,...] [--seeds 2]
       [--rounds 1] [--sweeps generate,evaluate]
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from collections.abc import Callable
from datetime import date
from pathlib import Path
from typing import Any

import ray

from agents.autocomplete.shipped import SHIPPED_MODEL_PATH, arbiter_params
from agents.episode.effort_episode import STUDY_CONDITIONS
from agents.study import effort_study
from agents.study.effort_study import StudyPlan, run_study
from glovebox_env.datasets.generation import TrialSpec, generate, generate_trial, run_trial, trial_specs
from glovebox_env.operators import HELD_OUT_PERSONAS
from glovebox_env.tasks.registry import PAPER_TASKS
from scaleout import Backend, FileBundle, run_jobs


def timed_trial(spec: TrialSpec) -> tuple[float, object]:
    """A generation job that also gives its own time in the worker [s]."""
    start = time.perf_counter()
    files = generate_trial(spec)
    return time.perf_counter() - start, files


def timed_episode(job: tuple[str, str, str, int]) -> tuple[float, object]:
    """A study job (after the study's worker setup) that also gives its own time in the worker [s]."""
    start = time.perf_counter()
    metrics = effort_study._run_job(job)
    return time.perf_counter() - start, metrics


def _timed_sweeps(
    plan: StudyPlan, generation: dict[str, Any]
) -> dict[str, tuple[Any, list[Any], Any, tuple[Any, ...]]]:
    """Per sweep: the timed job function, its first jobs, the worker setup and its arguments."""
    model = FileBundle.of(plan.model_path) if plan.model_path is not None else None
    return {
        "generate": (timed_trial, trial_specs(**generation)[:48], None, ()),
        "evaluate": (
            timed_episode,
            plan.jobs()[:32],
            effort_study._init_worker,
            (model, plan.arbiter, None, plan.variability),
        ),
    }


def _files(folder: Path) -> dict[str, bytes]:
    return {path.name: path.read_bytes() for path in sorted(folder.iterdir()) if path.is_file()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=3, help="trials per operator and task (default 3, the preset's)")
    parser.add_argument("--fidelity", default="fast", help="the generation's fidelity (default fast)")
    parser.add_argument(
        "--tasks", default=",".join(PAPER_TASKS), help="the study's tasks, comma-separated (default: all seven)"
    )
    parser.add_argument("--seeds", type=int, default=2, help="the study's seeds (default 2)")
    parser.add_argument(
        "--rounds", type=int, default=1, help="runs of each configuration, the fastest counts (default 1)"
    )
    parser.add_argument("--sweeps", default="generate,evaluate", help="comma-separated sweeps (default both)")
    args = parser.parse_args()
    sweeps = args.sweeps.split(",")
    unknown = sorted(set(sweeps) - {"generate", "evaluate"})
    if unknown or args.rounds < 1:
        parser.error(f"unknown sweeps {unknown}" if unknown else "--rounds must be at least 1")
    root = Path(tempfile.mkdtemp(prefix="glovebox_scaling_"))
    plan = StudyPlan(
        tasks=tuple(args.tasks.split(",")),
        personas=HELD_OUT_PERSONAS,
        conditions=STUDY_CONDITIONS,
        seeds=tuple(range(args.seeds)),
        model_path=SHIPPED_MODEL_PATH,
        arbiter=arbiter_params(),
    )
    generation = {"preset": "operators", "trials": args.trials, "fidelity": args.fidelity, "seed": 0}
    counts = {"generate": len(trial_specs(**generation)), "evaluate": len(plan.jobs())}
    all_runs: dict[str, Callable[[str, int, Path], object]] = {
        "generate": lambda backend, workers, out: generate(
            out=out, workers=workers, backend=backend, progress=False, **generation
        ),
        "evaluate": lambda backend, workers, out: (out / "episodes.txt").write_text(
            "\n".join(
                repr(metrics.row()) for metrics in run_study(plan, workers=workers, backend=backend, progress=False)
            )
        ),
    }
    runs = {sweep: run for sweep, run in all_runs.items() if sweep in sweeps}
    run_trial(trial_specs("data3", trials=1, seed=99, fidelity=args.fidelity)[0])  # warm-up: compiled loops
    walls: dict[tuple[str, str, int], float] = {}
    outputs: dict[tuple[str, str, int], dict[str, bytes]] = {}
    for sweep, run in runs.items():
        for backend in ("local", "ray"):
            for round_ in range(args.rounds):
                for workers in (1, 2):
                    out = root / f"{sweep}_{backend}_{workers}_{round_}"
                    out.mkdir()
                    start = time.perf_counter()
                    run(backend, workers, out)
                    wall = time.perf_counter() - start
                    key = (sweep, backend, workers)
                    walls[key] = min(wall, walls.get(key, float("inf")))
                    files = _files(out)
                    if outputs.setdefault(key, files) != files:
                        raise SystemExit(f"{sweep} on {backend} x{workers}: round {round_ + 1} wrote other files")
                    print(
                        f"{sweep}: {backend} x{workers}, round {round_ + 1}: {counts[sweep]} jobs in {wall:.1f} s, "
                        f"{counts[sweep] / wall:.3f} jobs/s",
                        flush=True,
                    )
    # Ray's cost per job: each job times itself in its worker; what the driver's wall adds to the
    # jobs' own time is the runner's, measured in one run, unmoved by the machine's drift.
    print("cost per job: one worker, local in this process and a warm one-CPU Ray instance", flush=True)
    started = time.perf_counter()
    ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False)
    init_s = time.perf_counter() - started
    costs: dict[tuple[str, str], tuple[float, float, int]] = {}
    for backend in ("ray", "local"):  # Ray first: the local run's imports are long done
        for sweep, (fn, jobs, setup, setup_args) in _timed_sweeps(plan, generation).items():
            if sweep not in sweeps:
                continue
            runner = Backend(backend, workers=1)
            run_jobs(fn, jobs[:2], lambda *_: None, backend=runner, setup=setup, setup_args=setup_args, progress=False)
            own: list[float] = []
            start = time.perf_counter()
            run_jobs(
                fn,
                jobs,
                lambda _, result: own.append(result[0]),  # noqa: B023  (used within this iteration)
                backend=runner,
                setup=setup,
                setup_args=setup_args,
                progress=False,
            )
            costs[sweep, backend] = (time.perf_counter() - start, sum(own), len(jobs))
    ray.shutdown()

    identical = all(files == outputs[sweep, "local", 1] for (sweep, _, _), files in outputs.items())
    print(
        f"\n{date.today()}, {platform.processor() or platform.machine()}: generation at {args.fidelity}, "
        f"the study on {len(plan.tasks)} tasks, {args.seeds} seeds; the fastest of {args.rounds} rounds"
    )
    print("| sweep | backend | 1 worker, jobs/s | 2 workers, jobs/s | scaling efficiency |")
    print("|---|---|---|---|---|")
    for sweep in runs:
        for backend in ("local", "ray"):
            one, two = (counts[sweep] / walls[sweep, backend, workers] for workers in (1, 2))
            print(f"| {sweep} ({counts[sweep]} jobs) | {backend} | {one:.3f} | {two:.3f} | {two / (2 * one):.2f} |")
    print("\n| sweep | backend | jobs | mean job s | runner's cost per job ms | share of a job |")
    print("|---|---|---|---|---|---|")
    for (sweep, backend), (wall, own, count) in costs.items():
        per_job = (wall - own) / count
        print(
            f"| {sweep} | {backend} | {count} | {own / count:.2f} | {per_job * 1e3:.1f} | {100 * per_job / (own / count):.1f} % |"
        )
    print(f"starting a one-CPU Ray instance: {init_s:.1f} s")
    print(f"every run's files byte-identical to local x1: {identical}")


if __name__ == "__main__":
    main()

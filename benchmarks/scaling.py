"""Scale-out: the same sweeps on ``local`` and ``ray``, with 1 and 2 workers, and Ray's cost per job.

Two sweeps, each run through the function its command calls:

- ``generate --preset operators`` (:func:`~glovebox_env.datasets.generation.generate`): every
  task by every named operator, ``--trials`` each, at ``--fidelity``;
- ``evaluate --seeds 2`` (:func:`~agents.study.effort_study.run_study`): the held-out operators
  on ``--tasks`` under the study's conditions, with the shipped model and thresholds.

Each sweep runs on each backend with 1 and 2 workers, into a fresh folder, timed from the call to
its return as the command would be (a Ray run includes starting its local instance of that many
CPUs and its workers' first imports; a local run of 2 includes spawning its processes). The
in-process local run of 1 worker follows an untimed warm-up trial, as every worker pays for
loading the compiled loops once. Reported per backend: jobs per second with 1 and 2 workers and
the scaling efficiency, rate(2) / (2 x rate(1)).

Ray's overhead per job: the generation sweep once more on the warm one-CPU Ray instance (its
worker already started and imported), against the warm in-process local run:
(wall(ray, warm) - wall(local)) / jobs, as a share of the mean job time wall(local) / jobs.

The outputs of every run are compared byte for byte with the local run of 1 worker.

Usage: python benchmarks/scaling.py [--trials 2] [--fidelity fast] [--tasks post_in,place_floor]
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from collections.abc import Callable
from datetime import date
from pathlib import Path

import ray

from agents.autocomplete.shipped import SHIPPED_MODEL_PATH, arbiter_params
from agents.study.effort_study import StudyPlan, run_study
from glovebox_env.datasets.generation import generate, run_trial, trial_specs
from glovebox_env.operators import HELD_OUT_PERSONAS


def _files(folder: Path) -> dict[str, bytes]:
    return {path.name: path.read_bytes() for path in sorted(folder.iterdir()) if path.is_file()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=2, help="trials per operator and task (default 2)")
    parser.add_argument("--fidelity", default="fast", help="the generation's fidelity (default fast)")
    parser.add_argument(
        "--tasks", default="post_in,place_floor", help="the study's tasks (default post_in,place_floor)"
    )
    parser.add_argument("--seeds", type=int, default=2, help="the study's seeds (default 2)")
    args = parser.parse_args()
    root = Path(tempfile.mkdtemp(prefix="glovebox_scaling_"))
    plan = StudyPlan(
        tasks=tuple(args.tasks.split(",")),
        personas=HELD_OUT_PERSONAS,
        conditions=("unassisted", "intent", "oracle"),
        seeds=tuple(range(args.seeds)),
        model_path=SHIPPED_MODEL_PATH,
        arbiter=arbiter_params(),
    )
    generation = {"preset": "operators", "trials": args.trials, "fidelity": args.fidelity, "seed": 0}
    counts = {"generate": len(trial_specs(**generation)), "evaluate": len(plan.jobs())}
    runs: dict[str, Callable[[str, int, Path], object]] = {
        "generate": lambda backend, workers, out: generate(
            out=out, workers=workers, backend=backend, progress=False, **generation
        ),
        "evaluate": lambda backend, workers, out: (out / "episodes.txt").write_text(
            "\n".join(
                repr(metrics.row()) for metrics in run_study(plan, workers=workers, backend=backend, progress=False)
            )
        ),
    }
    run_trial(trial_specs("data3", trials=1, seed=99, fidelity=args.fidelity)[0])  # warm-up: compiled loops
    walls: dict[tuple[str, str, int], float] = {}
    outputs: dict[tuple[str, str, int], dict[str, bytes]] = {}
    for sweep, run in runs.items():
        for backend in ("local", "ray"):
            for workers in (1, 2):
                out = root / f"{sweep}_{backend}_{workers}"
                out.mkdir()
                start = time.perf_counter()
                run(backend, workers, out)
                walls[sweep, backend, workers] = time.perf_counter() - start
                outputs[sweep, backend, workers] = _files(out)
                rate = counts[sweep] / walls[sweep, backend, workers]
                print(
                    f"{sweep}: {backend} x{workers}: {counts[sweep]} jobs in {walls[sweep, backend, workers]:.1f} s, {rate:.3f} jobs/s",
                    flush=True,
                )
    # Ray's cost per job on warm workers: a one-CPU instance, started and imported by a first run.
    print("Ray overhead per job: a warm one-CPU instance", flush=True)
    started = time.perf_counter()
    ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False)
    init_s = time.perf_counter() - started
    runs["generate"]("ray", 1, root / "warm_up")
    (root / "warm").mkdir()
    start = time.perf_counter()
    runs["generate"]("ray", 1, root / "warm")
    warm_wall = time.perf_counter() - start
    ray.shutdown()
    outputs["warm", "ray", 1] = _files(root / "warm")

    reference = walls["generate", "local", 1]
    jobs = counts["generate"]
    overhead = (warm_wall - reference) / jobs
    identical = all(
        files == outputs["evaluate" if sweep == "evaluate" else "generate", "local", 1]
        for (sweep, _, _), files in outputs.items()
    )
    print(
        f"\n{date.today()}, {platform.processor() or platform.machine()}, {jobs} generation trials at {args.fidelity}"
    )
    print("| sweep | backend | 1 worker, jobs/s | 2 workers, jobs/s | scaling efficiency |")
    print("|---|---|---|---|---|")
    for sweep in runs:
        for backend in ("local", "ray"):
            one, two = (counts[sweep] / walls[sweep, backend, workers] for workers in (1, 2))
            print(f"| {sweep} ({counts[sweep]} jobs) | {backend} | {one:.3f} | {two:.3f} | {two / (2 * one):.2f} |")
    print(
        f"\nRay per job, warm: {overhead * 1e3:+.0f} ms on a mean job of {reference / jobs:.2f} s "
        f"({100 * overhead / (reference / jobs):+.1f} %); starting a one-CPU instance: {init_s:.1f} s"
    )
    print(f"every run's files byte-identical to local x1: {identical}")


if __name__ == "__main__":
    main()

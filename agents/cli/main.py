"""The ``glovebox`` command line.

``glovebox demo`` runs the main job: simulated operators with and without the intent-driven
autocompletion on a representative subset of the effort study, printing the table and writing
plots and, where OpenGL works, a GIF of an assisted episode. ``glovebox teleop-demo`` is the
plain teleoperation episode (a scripted master motion with clutching); ``glovebox teleop`` is a
person's own session at the master.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from agents.cli.assist_commands import add_assist_commands
from agents.cli.operator_commands import add_operator_commands
from agents.cli.teleop_commands import add_teleop_commands
from glovebox_env.fidelity import FIDELITIES
from glovebox_env.operators.variability import DEFAULT_VARIABILITY, MAX_VARIABILITY
from intent.arguments import add_run_options
from intent.cli import add_intent_commands
from intent.output_paths import writable_folder
from scaleout import JobsFailedError

#: The demo's subset of the study: a post-in (whose start looks like two other tasks'), a carry, a
#: probe insertion and the grid survey, by a held-out operator, under every condition.
DEMO_TASKS = ("post_in", "place_floor", "return_sensor", "grid_survey")
DEMO_PERSONAS = ("stretcher",)
#: The widest line the demo prints [characters]: its table fits a 100-column terminal.
DEMO_WIDTH = 100


def _demo(args: argparse.Namespace) -> int:
    writable_folder(args.out)
    from agents.autocomplete.arbiter import load_arbiter_params
    from agents.autocomplete.shipped import SHIPPED_ARBITER_PATH, SHIPPED_MODEL_PATH
    from agents.episode.effort_episode import STUDY_CONDITIONS
    from agents.study.effort_study import StudyPlan, compact_table, run_study, write_results
    from agents.study.plots import plot_effort

    plan = StudyPlan(
        tasks=DEMO_TASKS,
        personas=DEMO_PERSONAS,
        conditions=STUDY_CONDITIONS,
        seeds=(args.seed,),
        model_path=SHIPPED_MODEL_PATH,
        arbiter=load_arbiter_params(SHIPPED_ARBITER_PATH),
    )
    results = run_study(plan, workers=args.workers, progress=not args.quiet)
    out = Path(args.out)
    paths = write_results(results, out)
    plot = plot_effort(results, out / "effort.png")
    print("Glovebox shared-autonomy demo: held-out operator 'stretcher', shipped intent model")
    print(compact_table(results, width=DEMO_WIDTH))
    print(f"\nfull table (every metric): {paths['summary_md']}\nplot: {plot}")
    video = _child(
        [
            sys.executable,
            "-m",
            "agents.cli.video",
            str(out / "assisted_place_floor.gif"),
            "--seed",
            str(args.seed),
        ],
        out / "assisted_place_floor.gif",
    )
    print(f"assisted episode video {video}")
    return 0 if all(result.success for result in results if result.condition != "unassisted") else 1


def _teleop_demo(args: argparse.Namespace) -> int:
    writable_folder(args.out)
    from agents.cli.teleop_demo import run_teleop_demo
    from agents.cli.teleop_plots import plot_episode

    summary, record = run_teleop_demo(seed=args.seed, progress=not args.quiet)
    out = Path(args.out)
    plot = plot_episode(record, out / "teleop_episode.png", title="Scripted teleoperation: canister from tray to floor")
    print("Glovebox-v0 teleoperation demo")
    for line in summary.lines():
        print("  " + line)
    print(f"  plot                   {plot}")
    snapshot = _snapshot(out / "front_camera.png", seed=args.seed)
    print(f"  snapshot               {snapshot}")
    return 0 if summary.success else 1


def _snapshot(path: Path, *, seed: int) -> str:
    """Render the start state's front-camera frame in a child process; its path, or why not."""
    return _child([sys.executable, "-m", "agents.cli.snapshot", str(path), "--seed", str(seed)], path)


def _child(command: list[str], path: Path) -> str:
    """Run a rendering child process; the file it wrote, or why it could not."""
    result = subprocess.run(command, capture_output=True, text=True, timeout=300)
    if result.returncode == 0:
        return str(path)
    reason = (result.stderr.strip().splitlines() or [f"exit status {result.returncode}"])[-1]
    return f"skipped: no OpenGL rendering here ({reason}); on Linux install libosmesa6 and set MUJOCO_GL=osmesa"


def _where_run(args: argparse.Namespace) -> str:
    if args.backend != "ray":
        return f"{args.workers} worker(s)"
    address = args.ray_address or os.environ.get("RAY_ADDRESS")
    return f"the Ray cluster at {address}" if address else f"a local Ray instance of {args.workers} CPU(s)"


def _generate(args: argparse.Namespace) -> int:
    import time

    from glovebox_env.datasets.generation import generate

    start = time.perf_counter()
    rows = generate(
        preset=args.preset,
        out=Path(args.out),
        trials=args.trials,
        seed=args.seed,
        workers=args.workers,
        fidelity=args.fidelity,
        variability=args.variability,
        progress=not args.quiet,
        backend=args.backend,
        ray_address=args.ray_address,
    )
    wall = time.perf_counter() - start
    simulated = sum(float(row["duration_s"]) for row in rows)
    failed = [row["file"] for row in rows if row["success"] != "True"]
    print(f"{len(rows)} files in {args.out} ({args.out}/manifest.csv), {simulated:.0f} s simulated")
    print(f"this run: {wall:.1f} s wall on {_where_run(args)}")
    if failed:
        print(f"unsuccessful trials (kept, marked in the manifest): {', '.join(failed)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``glovebox`` argument parser."""
    parser = argparse.ArgumentParser(prog="glovebox", description="Robot-assisted nuclear glovebox teleoperation.")
    commands = parser.add_subparsers(dest="command", required=True)
    demo = commands.add_parser(
        "demo",
        help="the main job: operators with and without intent-driven autocompletion, effort table and plots",
        description="Run a held-out simulated operator on post_in, place_floor, return_sensor and grid_survey "
        "unassisted, with the shipped intent model driving the autocompleter (intent), the same with the motion "
        "the probable tasks share driven before it is sure (belief), and with the true task given (oracle); "
        "print the key figures (success, time, master path, clutches, takeover latency, wrong takeovers) and "
        "write the full table OUT/summary.md, OUT/summary.csv, OUT/episodes.csv, OUT/effort.png "
        "and, where OpenGL works, OUT/assisted_place_floor.gif. Exit status 1 if an assisted episode failed.",
    )
    add_run_options(demo, out_default="glovebox_demo", seed_help="episode seed", workers_default=2)
    demo.set_defaults(handler=_demo)

    teleop_demo = commands.add_parser(
        "teleop-demo",
        help="run a scripted teleoperated episode and write its plot",
        description="Drive Glovebox-v0 through the haptic master (with clutching) to move the canister from "
        "the port tray to the floor; print a summary, write OUT/teleop_episode.png and, where OpenGL "
        "works, OUT/front_camera.png. Exit status 1 if the episode failed.",
    )
    add_run_options(teleop_demo, out_default="glovebox_demo", seed_help="episode seed")
    teleop_demo.set_defaults(handler=_teleop_demo)

    generate = commands.add_parser(
        "generate",
        help="simulate a data set (one CSV per trial plus manifest.csv)",
        description="Simulate the paper's data sets with simulated operators: data1 (autonomous plans of "
        "tasks 1-6: end-effector pose, wrist wrench, joint torques, finger positions), data2 (one "
        "operator, tasks 1-6 in succession, a file per task), data3 (grid survey by the six named "
        "operators), operators (all seven tasks by each named operator, each from its own start state: for "
        "leave-one-operator-out and held-out-operator evaluation), sampled (TRIALS operators drawn from the persona "
        "distribution, sampled01, sampled02, ..., each doing every task once: operator variety for training). Writes OUT/task{label}_trial{NN}.csv "
        "(data3, operators, sampled: task{label}_{persona}_trial{NN}.csv) with a "
        "time_s column and the named channels, and OUT/manifest.csv. Files are written atomically; a "
        "rerun resumes without duplicates.",
    )
    generate.add_argument(
        "--preset", required=True, choices=["data1", "data2", "data3", "operators", "sampled"], help="which data set"
    )
    generate.add_argument(
        "--trials",
        type=int,
        default=None,
        help="trials per task (data3: per operator; operators: per operator and task; sampled: operators); "
        "default 20 (data1, data2), 4 (data3), 3 (operators), 12 (sampled)",
    )
    generate.add_argument(
        "--fidelity",
        choices=list(FIDELITIES),
        default="reference",
        help="simulation fidelity: reference (0.5 ms physics, the default) or fast (2 ms physics, resting "
        "objects asleep until touched; 2.5-4.3x as fast, validated against reference in "
        "docs/benchmarks.md); recorded per file in the manifest",
    )
    generate.add_argument(
        "--variability",
        default=DEFAULT_VARIABILITY,
        metavar="LEVEL",
        help="how much the simulated operators vary from trial to trial, as people do (docs/operators.md): "
        f"low (the regular operators, the regression data), realistic (the documented human ranges, the "
        f"default) or high (stress tests), or a number from 0 (low) to {MAX_VARIABILITY:g}; recorded per file in "
        "the manifest",
    )
    add_run_options(generate, out_default=None, seed_help="base seed", workers_default=1, backend=True)
    generate.set_defaults(handler=_generate)
    add_intent_commands(commands)
    add_assist_commands(commands)
    add_operator_commands(commands)
    add_teleop_commands(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``glovebox`` command.

    Bad input (unreadable recordings, a mismatched model file, invalid values) ends with a
    one-line message naming the problem and exit status 2, not a traceback.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except (ValueError, OSError) as error:  # RecordingError, ModelFileError, ConfigurationError are ValueErrors
        parser.exit(2, f"glovebox: error: {error}\n")
    except JobsFailedError as error:  # the resuming sweeps kept the other jobs' results
        parser.exit(1, f"glovebox: {error}\n")
    except KeyboardInterrupt:
        parser.exit(
            130,
            "glovebox: interrupted; what was written is complete (generate, evaluate and train-assist --seeds "
            "continue where they stopped when rerun)\n",
        )


if __name__ == "__main__":
    sys.exit(main())

"""``glovebox operators report``: how variable the simulated operators are, beside people."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from glovebox_env.fidelity import FIDELITIES
from glovebox_env.operators.variability import VARIABILITY_LEVELS, variability_level
from intent.arguments import add_run_options, at_least
from intent.output_paths import writable_folder
from scaleout import backend_from_args


def _levels(text: str) -> list[str]:
    """A comma-separated list of variability levels (names or numbers), each checked."""
    levels = [part.strip() for part in text.split(",") if part.strip()]
    if not levels:
        raise argparse.ArgumentTypeError("name at least one variability level")
    for level in levels:
        try:
            variability_level(level)
        except ValueError as error:  # ConfigurationError is a ValueError
            raise argparse.ArgumentTypeError(str(error)) from None
    return levels


def _report(args: argparse.Namespace) -> int:
    from glovebox_env.datasets.realism import markdown_table, measure_levels, summary_rows, write_report

    writable_folder(args.out)
    backend_from_args(args).check_available()
    start = time.perf_counter()
    measures = measure_levels(
        args.variability,
        trials=args.trials,
        seed=args.seed,
        fidelity=args.fidelity,
        workers=args.workers,
        backend=args.backend,
        ray_address=args.ray_address,
        progress=not args.quiet,
    )
    paths = write_report(measures, Path(args.out))
    print(markdown_table(summary_rows(measures)))
    print(
        f"{len(measures)} recorded tasks in {time.perf_counter() - start:.0f} s; " + ", ".join(map(str, paths.values()))
    )
    return 0


def add_operator_commands(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``operators report`` under a parent parser's subcommands."""
    operators = commands.add_parser(
        "operators", help="the simulated operators: how they vary", description="The simulated operators."
    )
    sub = operators.add_subparsers(dest="operators_command", required=True)
    report = sub.add_parser(
        "report",
        help="the operator realism report",
        description="Every task by every named operator at each variability level: trial duration (mean, CV "
        "within and between operators), clutches per trial and per metre of master travel, pause fraction, "
        "path ratio, peak TCP speed and recovery events, beside the human ranges with their sources. Writes "
        "OUT/report.md, OUT/summary.csv, OUT/trials.csv and OUT/durations.png.",
    )
    report.add_argument(
        "--variability",
        type=_levels,
        default=list(VARIABILITY_LEVELS),
        metavar="LEVELS",
        help="comma-separated levels (names or numbers; default: low,realistic,high)",
    )
    report.add_argument(
        "--trials", type=at_least(2), default=3, help="trials per operator and task (default: 3; CVs need 2)"
    )
    report.add_argument(
        "--fidelity", choices=list(FIDELITIES), default="fast", help="simulation fidelity (default: fast)"
    )
    add_run_options(report, out_default="report/operators", seed_help="base seed", workers_default=1, backend=True)
    report.set_defaults(handler=_report)

"""Argument types the ``glovebox`` commands share: counts and seeds checked when they are parsed."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from scaleout import add_backend_options


def at_least(minimum: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer no smaller than ``minimum`` (seeds: 0, counts: 1)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {value}")
        return value

    parse.__name__ = f"integer >= {minimum}"
    return parse


def unit_fraction(text: str) -> float:
    """An argparse ``type``: a number from 0 to 1 (rates, probability thresholds)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0.0 <= value <= 1.0:  # NaN fails this too
        raise argparse.ArgumentTypeError(f"must lie in [0, 1], got {text}")
    return value


def add_run_options(
    parser: argparse.ArgumentParser,
    *,
    out_default: str | None,
    out_help: str = "output folder",
    seed_help: str | None = None,
    workers_default: int | None = None,
    backend: bool = False,
) -> None:
    """The options the long-running commands share: ``--out``, ``--seed``, ``--workers``, ``--quiet``.

    ``out_default`` None makes ``--out`` required; ``seed_help`` None leaves out ``--seed`` (0 by
    default), ``workers_default`` None leaves out ``--workers`` (processes); ``backend`` adds
    ``--backend local|ray`` and ``--ray-address`` (:func:`scaleout.add_backend_options`).
    """
    if out_default is None:
        parser.add_argument("--out", required=True, help=out_help)
    else:
        parser.add_argument("--out", default=out_default, help=f"{out_help} (default: {out_default})")
    if seed_help is not None:
        parser.add_argument("--seed", type=at_least(0), default=0, help=f"{seed_help} (default: 0)")
    if workers_default is not None:
        parser.add_argument(
            "--workers",
            type=at_least(1),
            default=workers_default,
            help=f"processes, or with --backend ray the CPUs of the Ray instance it starts (default: {workers_default})",
        )
    if backend:
        add_backend_options(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress bar")

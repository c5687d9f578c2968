"""What the CNN relies on in an experiment: channel groups and time windows, under the grouped protocol.

Runs one of the paper's experiments (default E5, six tasks of data 2) with the paper's CNN under
the grouped protocol, over several seeds, on variants of the same trials:

* ``all``: every channel, the whole trial (the experiment as ``glovebox intent experiments`` runs it);
* ``positions``, ``velocities``, ``efforts``: one channel group only, the whole trial;
* ``first 5 s``, ``last 5 s``: every channel, a fixed-length window at the start or the end of
  each trial (a fixed length carries nothing of the trial's duration);
* the duration-only control on the whole trials, for scale.

A variant that scores as high as ``all`` holds what the network needs; one near chance does
not. Usage:

    python benchmarks/intent_ablation.py --data DIR [--experiment E5] [--seeds 5] [--threads 2]

``DIR`` holds ``data2/`` (and ``data3/`` for E6-E8), as for ``glovebox intent experiments``.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import torch

from intent.experiments import EXPERIMENTS, GROUPED, run_experiment
from intent.metrics import mean_interval
from intent.recording import SAMPLE_RATE_HZ, Recording
from intent.recordings import load_recordings

WINDOW_S = 5.0


def _channels(suffix: str) -> Callable[[Recording], Recording]:
    def keep(recording: Recording) -> Recording:
        columns = [i for i, name in enumerate(recording.channels) if name.endswith(suffix)]
        return dataclasses.replace(
            recording,
            data=np.ascontiguousarray(recording.data[:, columns]),
            channels=tuple(recording.channels[i] for i in columns),
        )

    return keep


def _window(at_start: bool) -> Callable[[Recording], Recording]:
    frames = round(WINDOW_S * SAMPLE_RATE_HZ)

    def crop(recording: Recording) -> Recording:
        data = recording.data[:frames] if at_start else recording.data[-frames:]
        return dataclasses.replace(recording, data=np.ascontiguousarray(data))

    return crop


VARIANTS: dict[str, Callable[[Recording], Recording]] = {
    "all": lambda recording: recording,
    "positions": _channels("_position"),
    "velocities": _channels("_velocity"),
    "efforts": _channels("_effort"),
    f"first {WINDOW_S:g} s": _window(at_start=True),
    f"last {WINDOW_S:g} s": _window(at_start=False),
}


def ablation(sources: dict[str, Sequence[Recording]], experiment: str, seeds: Sequence[int]) -> list[str]:
    """The table's rows: per variant, the mean macro-F1 with its 95 % interval over ``seeds``."""
    rows = []
    for name, transform in VARIANTS.items():
        varied = {source: [transform(r) for r in recordings] for source, recordings in sources.items()}
        results = run_experiment(EXPERIMENTS[experiment], varied, seeds=seeds, protocols=(GROUPED,), methods=("cnn",))
        interval = mean_interval([r.scores.macro_f1 for r in results])
        rows.append(f"| CNN, {name} | {interval.mean:.3f} ± {interval.half_width:.3f} |")
        print(rows[-1], flush=True)
    results = run_experiment(
        EXPERIMENTS[experiment], sources, seeds=seeds, protocols=(GROUPED,), methods=("duration_only",)
    )
    interval = mean_interval([r.scores.macro_f1 for r in results])
    rows.append(f"| duration-only, whole trials | {interval.mean:.3f} ± {interval.half_width:.3f} |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, help="folder holding data2/ (and data3/)")
    parser.add_argument("--experiment", default="E5", choices=sorted(EXPERIMENTS), help="default E5")
    parser.add_argument("--seeds", type=int, default=5, help="seeds (default 5)")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (default: torch's choice)")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    needed = {source for _, members in EXPERIMENTS[args.experiment].classes for source, _ in members}
    sources = {source: load_recordings(Path(args.data) / source, successful_only=True) for source in sorted(needed)}
    rows = ablation(sources, args.experiment, range(args.seeds))
    print(f"\n| {args.experiment}, grouped, {args.seeds} seeds | macro-F1 |\n|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()

"""Digests of a fixed set of generated trials: to show that a speed-up changed no recording.

Runs a spread of trials (every fifth trial of the ``operators`` preset at ``fast``, the first
three of ``data3``, one ``data2`` sequence and three ``data1`` runs at ``fast``, and every ninth
``operators`` trial at ``reference``) through ``glovebox_env.datasets.generation.run_trial`` and prints
one SHA-256 of each recorded file's rows (float64 bytes, before any rounding for CSV) and
manifest. Run it on two versions and compare the output: identical lines mean bit-identical
recordings, so every fidelity check measured on one version holds for the other.

The operators run at variability ``low`` unless ``--variability`` says otherwise: ``low`` is the
regression level, whose digests ``benchmarks/low_digests.txt`` keeps (``tests/test_variability.py``
checks a spread of them). The manifest digest covers the regression set's columns
(:data:`REGRESSION_COLUMNS`); the columns added since are printed as they are.

Usage: python benchmarks/recording_digests.py [--out FILE] [--variability LEVEL]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys

from glovebox_env.datasets.generation import RecordedFile, TrialSpec, run_trial, trial_specs

#: The manifest columns the regression digests were taken over.
REGRESSION_COLUMNS = ("label", "task", "persona", "seed", "duration_s", "success", "clutch_count", "fidelity")


def digest_specs(variability: str = "low") -> list[TrialSpec]:
    """The trials this script digests, in a fixed order."""
    specs = trial_specs("operators", trials=1, seed=0, fidelity="fast", variability=variability)[::5]
    specs += trial_specs("data3", trials=1, seed=0, fidelity="fast", variability=variability)[:3]
    specs += trial_specs("data2", trials=1, seed=0, fidelity="fast", variability=variability)
    specs += trial_specs("data1", trials=1, seed=0, fidelity="fast", variability=variability)[:3]
    specs += trial_specs("operators", trials=1, seed=0, fidelity="reference", variability=variability)[1::9]
    return specs


def digest_line(spec: TrialSpec, recorded: RecordedFile) -> str:
    """One file's line: where it comes from, the digests of its rows and of its manifest row."""
    rows = hashlib.sha256(recorded.rows.tobytes()).hexdigest()[:16]
    regression = {column: recorded.manifest[column] for column in REGRESSION_COLUMNS}
    manifest = hashlib.sha256(json.dumps(regression, sort_keys=True).encode()).hexdigest()[:16]
    return f"{spec.preset} {spec.fidelity} {spec.persona} {recorded.name} rows={rows} manifest={manifest}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", help="also write the lines to this file")
    parser.add_argument("--variability", default="low", help="the operators' variability level (default: low)")
    args = parser.parse_args()
    lines = []
    specs = digest_specs(args.variability)
    for index, spec in enumerate(specs, start=1):
        for recorded in run_trial(spec):
            line = digest_line(spec, recorded)
            lines.append(line)
            print(line, flush=True)
        print(f"[{index}/{len(specs)}]", file=sys.stderr, flush=True)
    if args.out:
        with open(args.out, "w") as stream:
            stream.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

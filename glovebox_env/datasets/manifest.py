"""The manifest of a generated folder: its schema, defined once, and its reading and writing.

``manifest.csv`` has one row per recorded file, with the columns of :data:`MANIFEST_COLUMNS`:
the file name, the task's label (1-7) and name, the operator (persona), the trial's seed, its
duration [s], whether the task succeeded, the clutch presses, the simulation's fidelity, the
operators' variability level (``person`` for a person's own trials, ``glovebox teleop``), the
errors the operator made and recovered from in the task, and whether the trial is partial (cut
off before its end: the teleop window closed, Ctrl-C, or the person's reset key).
:mod:`intent.recordings` reads the same files (it imports nothing of the simulation, so it reads
the columns it needs by name: ``file``, ``label``, ``task``, ``persona``, ``success``). Every
write goes to a temporary file renamed into place.
"""

from __future__ import annotations

import csv
import os
import tempfile
from pathlib import Path

from glovebox_env.errors import ConfigurationError

MANIFEST = "manifest.csv"
#: The manifest's columns, in file order.
MANIFEST_COLUMNS = (
    "file",
    "label",
    "task",
    "persona",
    "seed",
    "duration_s",
    "success",
    "clutch_count",
    "fidelity",
    "variability",
    "recoveries",
    "partial",
)
#: Manifests written before the variability columns (their operators were those of level
#: ``low``), and before the fidelity column too (their trials ran at the reference fidelity):
#: each with the values its rows read as.
#: Manifests before the partial column held only whole trials.
_LEGACY_MANIFESTS: dict[tuple[str, ...], dict[str, str]] = {
    MANIFEST_COLUMNS[:-1]: {"partial": "False"},
    MANIFEST_COLUMNS[:-3]: {"variability": "low", "recoveries": "0", "partial": "False"},
    MANIFEST_COLUMNS[:-4]: {"fidelity": "reference", "variability": "low", "recoveries": "0", "partial": "False"},
}


#: The process's file-creation mask (read once: os.umask can only be read by setting it).
_UMASK = os.umask(0)
os.umask(_UMASK)


def write_atomic(path: Path, write: object) -> None:
    """Write ``path`` through ``write(stream)`` into a temporary file renamed into place.

    An interrupted write leaves the earlier file (or none), never a partial one.
    """
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(temporary, 0o666 & ~_UMASK)  # mkstemp's file is private; the result is an ordinary file
        with os.fdopen(handle, "w", newline="") as stream:
            write(stream)  # type: ignore[operator]
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


#: Manifest columns that hold numbers, and how each must parse.
_NUMERIC_COLUMNS = {"label": int, "seed": int, "duration_s": float, "clutch_count": int, "recoveries": int}


def _check_manifest_row(row: dict, *, path: Path, line: int) -> None:
    """A manifest row as :func:`write_manifest` writes it, or a ConfigurationError naming its line."""
    if None in row:
        raise ConfigurationError(f"{path}, line {line}: more fields than the header's {len(row) - 1}")
    missing = [column for column, value in row.items() if value is None]
    if missing:
        raise ConfigurationError(f"{path}, line {line}: no value for {missing} (a cut-off row?)")
    for column, parse in _NUMERIC_COLUMNS.items():
        try:
            parse(row[column])
        except ValueError:
            raise ConfigurationError(f"{path}, line {line}: {column} {row[column]!r} is not a number") from None
    for column in ("success", "partial"):
        if row[column] not in ("True", "False"):
            raise ConfigurationError(f"{path}, line {line}: {column} {row[column]!r} is neither True nor False")


def read_manifest(directory: Path) -> list[dict[str, str]]:
    """Rows of the manifest (empty if there is none yet), with every column of :data:`MANIFEST_COLUMNS`.

    Legacy rows read as whole trials (partial "False"), without the variability columns as
    variability "low" with no recoveries, and without a fidelity column as fidelity "reference".

    A malformed manifest (not UTF-8, a row cut off or with extra fields, a number that does not
    parse) raises a ConfigurationError naming the file and the line.
    """
    path = directory / MANIFEST
    if not path.exists():
        return []
    rows = []
    try:
        with path.open(newline="", encoding="utf-8-sig") as stream:
            reader = csv.DictReader(stream)
            columns = None if reader.fieldnames is None else tuple(reader.fieldnames)
            if columns != MANIFEST_COLUMNS and columns not in _LEGACY_MANIFESTS:
                raise ConfigurationError(f"{path} is not a glovebox manifest (columns {reader.fieldnames})")
            legacy = _LEGACY_MANIFESTS.get(columns, {})
            for raw in reader:
                row = {**legacy, **raw} if None not in raw else raw
                _check_manifest_row(row, path=path, line=reader.line_num)
                rows.append({column: row[column] for column in MANIFEST_COLUMNS})
    except UnicodeDecodeError as error:
        raise ConfigurationError(f"{path} is not UTF-8 text: {error}") from None
    return rows


def write_manifest(directory: Path, rows: list[dict[str, object]]) -> None:
    """Write ``directory``'s manifest atomically, one row per file, sorted by file name."""

    def write(stream: object) -> None:
        writer = csv.DictWriter(stream, fieldnames=MANIFEST_COLUMNS)  # type: ignore[arg-type]
        writer.writeheader()
        writer.writerows(sorted(rows, key=lambda row: str(row["file"])))

    write_atomic(directory / MANIFEST, write)

"""Loading labelled joint-signal recordings: generated data sets, CSV folders and ROS bags.

Every source becomes :class:`Recording` objects holding the 24 joint channels (position,
velocity, effort of joint_1..joint_7 and the gripper) at 100 Hz, in the canonical order of
:data:`JOINT_CHANNELS`, with the task label and the recording's group (operator or recording
block, for grouped splits).

* **Generated layout**: a folder with ``manifest.csv`` (``glovebox generate``): labels,
  tasks and operators come from the manifest.
* **CSV folder**: ``*.csv`` files (the suffix in any case) with a ``time_s`` column and the
  channel columns (any order, extra columns ignored), labelled by file name: ``task<label>_...csv``.
  The channels are the Gen3's 24 unless a channel selection names others (:func:`select_channels`:
  names and glob patterns), so another arm or sensor set loads without a manifest.
* **ROS bags** (ROS 1 ``.bag`` files, ROS 2 bag folders), read with ``rosbags``: a
  ``sensor_msgs/JointState`` topic, resampled to 100 Hz; the label comes from the bag's name.

Outside the generated layout the group also comes from the name (:func:`group_from_name`):
what is left besides ``task<N>`` and ``trial<N>`` names the operator (``task7_shaky_trial01``:
``shaky``); with nothing left the trial number is the recording block (``task3_trial02``:
``trial02``, shared by the tasks recorded in succession in that trial).

Samples on the 100 Hz grid (each within 5 % of a period of its slot, timing jitter included)
are kept as they are; others (a recording at another rate, a few dropped samples) are
interpolated onto it. A gap longer than :data:`~intent.recording.MAX_SAMPLE_GAP_S` between two samples is refused
instead: a recording that stopped and went on, a rate of 4 Hz or less, or time not in seconds.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from intent.channels import select_channels
from intent.recording import (
    JOINT_CHANNELS,
    Recording,
    RecordingError,
    group_from_name,
    label_from_name,
    resample_to_grid,
)
from intent.ros_bags import is_bag, read_bag_selection


def read_csv_recording(
    path: Path,
    *,
    label: int | None = None,
    group: str | None = None,
    task: str | None = None,
    channels: Sequence[str] = JOINT_CHANNELS,
) -> Recording:
    """One CSV trial: ``time_s`` and the given channels (label from the name unless given).

    The file is UTF-8 (with or without a byte-order mark); blank lines may end it. Samples off
    the 100 Hz grid are resampled onto it; a gap of more than :data:`~intent.recording.MAX_SAMPLE_GAP_S` is an error.
    """
    try:
        return _read_csv_recording(path, label=label, group=group, task=task, channels=channels)
    except UnicodeDecodeError as error:
        raise RecordingError(f"{path}: not UTF-8 text ({error})") from None


def _read_csv_recording(
    path: Path, *, label: int | None, group: str | None, task: str | None, channels: Sequence[str]
) -> Recording:
    with path.open(newline="", encoding="utf-8-sig") as stream:
        reader = csv.reader(stream)
        try:
            header = next(reader)
        except StopIteration:
            raise RecordingError(f"{path}: empty file") from None
        names = [name.strip() for name in header]
        repeated = sorted({name for name in names if names.count(name) > 1} & {"time_s", *channels})
        if repeated:
            raise RecordingError(f"{path}: columns {repeated} appear more than once")
        columns = {name: index for index, name in enumerate(names)}
        missing = [name for name in ("time_s", *channels) if name not in columns]
        if missing:
            raise RecordingError(f"{path}: missing channels {missing[:6]}{' ...' if len(missing) > 6 else ''}")
        wanted = [columns["time_s"], *(columns[name] for name in channels)]
        rows = []
        blank_line = None
        for line, row in enumerate(reader, start=2):
            if not row:
                blank_line = line if blank_line is None else blank_line
                continue
            if blank_line is not None:
                raise RecordingError(f"{path}:{blank_line}: a blank line before more samples")
            if len(row) != len(header):
                raise RecordingError(f"{path}:{line}: {len(row)} values for {len(header)} columns")
            try:
                rows.append([float(row[index]) for index in wanted])
            except ValueError as error:
                raise RecordingError(f"{path}:{line}: not a number ({error})") from None
    table = np.asarray(rows, dtype=np.float64)
    if table.size == 0:
        raise RecordingError(f"{path}: no samples")
    if not np.all(np.isfinite(table)):
        raise RecordingError(f"{path}: NaN or inf values")
    return Recording(
        data=resample_to_grid(table[:, 0], table[:, 1:], str(path)),
        label=label_from_name(path.name) if label is None else label,
        group=group if group is not None else group_from_name(path.name),
        name=path.name,
        task=task,
        channels=tuple(channels),
    )


def _header(path: Path) -> list[str]:
    try:
        with path.open(newline="", encoding="utf-8-sig") as stream:
            return [name.strip() for name in next(csv.reader(stream), [])]
    except UnicodeDecodeError as error:
        raise RecordingError(f"{path}: not UTF-8 text ({error})") from None


def _manifest_rows(manifest: Path) -> list[dict[str, str]]:
    """The rows of a generated folder's manifest, each with a file and an integer label."""
    try:
        with manifest.open(newline="", encoding="utf-8-sig") as stream:
            reader = csv.DictReader(stream)
            if reader.fieldnames is None or not {"file", "label"} <= set(reader.fieldnames):
                raise RecordingError(f"{manifest}: not a glovebox manifest")
            rows = []
            for row in reader:
                if None in row or None in row.values():
                    fields = len(row) - 1 + len(row[None]) if None in row else sum(v is not None for v in row.values())
                    raise RecordingError(
                        f"{manifest}, line {reader.line_num}: {fields} fields for {len(reader.fieldnames)} columns"
                    )
                if not re.fullmatch(r"-?\d+", row["label"].strip()):
                    raise RecordingError(
                        f"{manifest}, line {reader.line_num}: label {row['label']!r} is not an integer"
                    )
                rows.append(row)
    except UnicodeDecodeError as error:
        raise RecordingError(f"{manifest} is not UTF-8 text: {error}") from None
    if not rows:
        raise RecordingError(f"{manifest}: not a glovebox manifest")
    return rows


def load_recordings(
    path: str | Path,
    *,
    topic: str = "/joint_states",
    successful_only: bool = False,
    channels: Sequence[str] | None = None,
) -> list[Recording]:
    """Every recording under ``path``: a generated folder, a CSV folder, a bag, or a folder of bags.

    ``successful_only``: of a generated folder, only the trials its manifest marks successful
    (a failed trial's operator may have wandered off the task it is labelled with).

    ``channels``: the channels to load, names and glob patterns (:func:`select_channels`),
    resolved against each file's columns; every file must yield the same channels (read in the
    first file's order). None: the 24 joint channels of :data:`JOINT_CHANNELS` (a generated
    folder without them: every column its files have). ROS bags offer the 24 joint channels.
    """
    root = Path(path)
    if not root.exists():
        raise RecordingError(f"{root}: no such file or folder")
    selection = None if channels is None else tuple(channels)
    if selection is not None and not selection:
        raise RecordingError("the channel selection is empty")
    if is_bag(root):
        return [read_bag_selection(root, topic=topic, selection=selection)]
    if root.is_file():
        return [read_csv_recording(root, channels=_file_channels([root], selection))]
    manifest = root / "manifest.csv"
    if manifest.exists():
        rows = _manifest_rows(manifest)
        if successful_only:
            rows = [row for row in rows if row.get("success", "True") == "True"]
            if not rows:
                raise RecordingError(f"{manifest}: no successful trials")
        if selection is None:
            # Joint recordings use the 24 channels; others (data 1) every column the files have.
            header = _header(root / rows[0]["file"])
            picked = JOINT_CHANNELS if set(JOINT_CHANNELS) <= set(header) else tuple(h for h in header if h != "time_s")
        else:
            picked = _file_channels([root / row["file"] for row in rows], selection)
        recordings = []
        for row in rows:
            # One operator (data 1, data 2): the trial is the recording block; several: the operator.
            trial = re.search(r"trial(\d+)", row["file"])
            block = f"trial{trial.group(1)}" if trial else row["file"]
            group = block if _single_operator(rows) else row.get("persona", "")
            recordings.append(
                read_csv_recording(
                    root / row["file"], label=int(row["label"]), group=group, task=row.get("task"), channels=picked
                )
            )
        return recordings
    bags = sorted(child for child in root.iterdir() if is_bag(child))
    csvs = sorted(child for child in root.iterdir() if child.is_file() and child.suffix.lower() == ".csv")
    if not bags and not csvs:
        raise RecordingError(f"{root}: no CSV files, ROS bags or manifest.csv")
    recordings = []
    if csvs:
        picked = _file_channels(csvs, selection)
        recordings += [read_csv_recording(file, channels=picked) for file in csvs]
    recordings += [read_bag_selection(bag, topic=topic, selection=selection) for bag in bags]
    return recordings


def _file_channels(files: Sequence[Path], selection: tuple[str, ...] | None) -> tuple[str, ...]:
    """The channels to read from every one of ``files`` (CSV): the selection's, the same for each.

    None: the 24 joint channels, which every file must have.
    """
    if selection is None:
        for file in files:
            missing = [name for name in JOINT_CHANNELS if name not in _header(file)]
            if missing:
                raise RecordingError(
                    f"{file}: missing channels {missing[:6]}{' ...' if len(missing) > 6 else ''} of the Gen3's 24 "
                    f"joint channels; to load other channels, select them (channels=..., `--channels` on the command "
                    f"line)"
                )
        return JOINT_CHANNELS
    first = select_channels(selection, _header(files[0]), source=str(files[0]))
    for file in files[1:]:
        picked = select_channels(selection, _header(file), source=str(file))
        if set(picked) != set(first):
            extra, lacking = sorted(set(picked) - set(first)), sorted(set(first) - set(picked))
            raise RecordingError(
                f"{file}: the channel selection picks other channels than in {files[0].name} "
                f"(here also {extra[:6]}, here not {lacking[:6]})"
            )
    return first


def _single_operator(rows: Sequence[dict[str, str]]) -> bool:
    return len({row.get("persona", "") for row in rows}) == 1

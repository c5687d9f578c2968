"""Loading labelled joint-signal recordings: generated data sets, CSV folders and ROS bags.

Every source becomes :class:`Recording` objects holding the 24 joint channels (position,
velocity, effort of joint_1..joint_7 and the gripper) at 100 Hz, in the canonical order of
:data:`JOINT_CHANNELS`, with the task label and the recording's group (operator or recording
block, for grouped splits).

* **Generated layout**: a folder with ``manifest.csv`` (``glovebox generate``): labels,
  tasks and operators come from the manifest.
* **CSV folder**: ``*.csv`` files (the suffix in any case) with a ``time_s`` column and the
  channel columns (any order, extra columns ignored), labelled by file name: ``task<label>_...csv``.
* **ROS bags** (ROS 1 ``.bag`` files, ROS 2 bag folders), read with ``rosbags``: a
  ``sensor_msgs/JointState`` topic, resampled to 100 Hz; the label comes from the bag's name.

Outside the generated layout the group also comes from the name (:func:`group_from_name`):
what is left besides ``task<N>`` and ``trial<N>`` names the operator (``task7_shaky_trial01``:
``shaky``); with nothing left the trial number is the recording block (``task3_trial02``:
``trial02``, shared by the tasks recorded in succession in that trial).

Samples on the 100 Hz grid (each within 5 % of a period of its slot, timing jitter included)
are kept as they are; others (a recording at another rate, a few dropped samples) are
interpolated onto it. A gap longer than :data:`MAX_SAMPLE_GAP_S` between two samples is refused
instead: a recording that stopped and went on, a rate of 4 Hz or less, or time not in seconds.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from intent.errors import IntentError

RECORDED_JOINTS: tuple[str, ...] = (*(f"joint_{index}" for index in range(1, 8)), "gripper")
#: The 24 channels, in model input order: 8 positions, 8 velocities, 8 efforts.
JOINT_CHANNELS: tuple[str, ...] = tuple(
    f"{joint}_{quantity}" for quantity in ("position", "velocity", "effort") for joint in RECORDED_JOINTS
)
SAMPLE_RATE_HZ = 100.0
#: Joint names a JointState message may use for the gripper's driving joint.
GRIPPER_JOINT_ALIASES: tuple[str, ...] = ("gripper", "finger_joint", "finger_left", "robotiq_85_left_knuckle_joint")
_LABEL = re.compile(r"task(\d+)", re.IGNORECASE)
_TRIAL = re.compile(r"trial(\d+)", re.IGNORECASE)


class RecordingError(IntentError):
    """A recording cannot be read: missing topic or channels, bad values, no label."""


@dataclass(frozen=True)
class Recording:
    """One labelled trial.

    Attributes:
        data: the channels over time, (T, C) float32, 100 Hz (C = 24 for joint recordings).
        label: the task label (1 to 7).
        group: the operator, or the recording block where there is one operator.
        name: the file or bag it came from.
        task: the task's name where known.
        channels: the channel names, in column order.
    """

    data: NDArray[np.float32]
    label: int
    group: str
    name: str
    task: str | None = None
    channels: tuple[str, ...] = JOINT_CHANNELS

    @property
    def duration_s(self) -> float:
        """Length of the recording [s]."""
        return self.data.shape[0] / SAMPLE_RATE_HZ


def prefix_recording(recording: Recording, fraction: float, minimum_frames: int = 1) -> Recording:
    """The first ``fraction`` of a recording (at least ``minimum_frames``): what was seen so far."""
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    keep = max(minimum_frames, math.ceil(fraction * recording.data.shape[0]))
    return dataclasses.replace(recording, data=recording.data[:keep])


def prefix_recording_s(recording: Recording, seconds: float, minimum_frames: int = 1) -> Recording:
    """The first ``seconds`` of a recording (whole if shorter; at least ``minimum_frames``)."""
    if not seconds > 0.0:
        raise ValueError(f"seconds must be > 0, got {seconds}")
    frames = recording.data.shape[0] if math.isinf(seconds) else math.ceil(seconds * SAMPLE_RATE_HZ)
    return dataclasses.replace(recording, data=recording.data[: max(minimum_frames, frames)])


def group_from_name(name: str) -> str:
    """The operator or recording block a file or bag name implies (see the module docstring)."""
    stem = Path(name).name.split(".")[0]
    trial = _TRIAL.search(stem)
    rest = _TRIAL.sub("", _LABEL.sub("", stem)).strip("_- ")
    if rest:
        return re.sub(r"[_\- ]+", "_", rest)
    return f"trial{int(trial.group(1)):02d}" if trial else stem


def label_from_name(name: str) -> int:
    """The task label in a file or bag name (``task3_trial02.csv`` -> 3)."""
    match = _LABEL.search(name)
    if match is None:
        raise RecordingError(f"cannot tell the task label from the name {name!r}: expected 'task<N>' in it")
    return int(match.group(1))


#: The longest gap between two samples that resampling may bridge [s]; longer ones are a
#: recording that stopped and went on (or time stamps not in seconds).
MAX_SAMPLE_GAP_S = 0.25


def _resample(time_s: NDArray[np.float64], values: NDArray[np.float64], source: str) -> NDArray[np.float32]:
    """``values`` (T, C) at ``time_s`` (T,) [s] on the 100 Hz grid: as they are when already on it."""
    if time_s.size < 2:
        raise RecordingError(f"{source}: fewer than two samples")
    steps = np.diff(time_s)
    if not np.all(steps > 0.0):
        raise RecordingError(f"{source}: time stamps do not increase")
    widest = int(np.argmax(steps))
    if steps[widest] > MAX_SAMPLE_GAP_S:
        # Seconds into the recording: a bag's stamps are since the epoch.
        after = time_s[widest] - time_s[0]
        raise RecordingError(
            f"{source}: {steps[widest]:.6g} s between the samples {after:.6g} s and {after + steps[widest]:.6g} s "
            f"into the recording (more than {MAX_SAMPLE_GAP_S} s: a gap in the recording, a rate of "
            f"{1.0 / MAX_SAMPLE_GAP_S:g} Hz or less, or time stamps not in seconds)"
        )
    period = 1.0 / SAMPLE_RATE_HZ
    # On the grid, jitter and all (every sample within 5 % of a period of its slot): as it is.
    # A dropped sample moves every later one a whole period off its slot.
    slots = time_s[0] + period * np.arange(time_s.size)
    if np.max(np.abs(time_s - slots)) < 0.05 * period:
        return values.astype(np.float32)
    grid = np.arange(time_s[0], time_s[-1] + 1e-9, period)
    return np.column_stack([np.interp(grid, time_s, column) for column in values.T]).astype(np.float32)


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
    the 100 Hz grid are resampled onto it; a gap of more than :data:`MAX_SAMPLE_GAP_S` is an error.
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
        data=_resample(table[:, 0], table[:, 1:], str(path)),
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


def read_bag_recording(path: Path, *, topic: str = "/joint_states", group: str | None = None) -> Recording:
    """One ROS 1 or ROS 2 bag's JointState topic, resampled to 100 Hz (label from the name)."""
    from rosbags.highlevel import AnyReader

    try:
        reader_context = AnyReader([path])
        reader = reader_context.__enter__()
    except Exception as error:
        raise RecordingError(f"{path}: not a readable ROS bag ({type(error).__name__}: {error})") from None
    try:
        connections = [c for c in reader.connections if c.topic == topic]
        if not connections:
            topics = sorted({c.topic for c in reader.connections})
            raise RecordingError(f"{path}: no topic {topic!r}; topics in the bag: {topics}")
        if any(c.msgtype != "sensor_msgs/msg/JointState" for c in connections):
            raise RecordingError(f"{path}: topic {topic!r} is {connections[0].msgtype}, not sensor_msgs/JointState")
        times, rows = [], []
        for connection, timestamp, raw in reader.messages(connections=connections):
            message: Any = reader.deserialize(raw, connection.msgtype)
            rows.append(_joint_state_row(message, path))
            stamp = message.header.stamp
            stamp_s = stamp.sec + 1e-9 * stamp.nanosec
            times.append(stamp_s if stamp_s > 0.0 else timestamp * 1e-9)
    finally:
        reader_context.__exit__(None, None, None)
    if not rows:
        raise RecordingError(f"{path}: topic {topic!r} has no messages")
    return Recording(
        data=_resample(np.asarray(times), np.asarray(rows), str(path)),
        label=label_from_name(path.name),
        group=group if group is not None else group_from_name(path.name),
        name=path.name,
    )


def _joint_state_row(message: object, path: Path) -> list[float]:
    names = list(message.name)  # type: ignore[attr-defined]
    index = {}
    for joint in RECORDED_JOINTS:
        candidates = GRIPPER_JOINT_ALIASES if joint == "gripper" else (joint,)
        found = next((names.index(name) for name in candidates if name in names), None)
        if found is None:
            raise RecordingError(f"{path}: JointState has no joint {joint!r} (joints: {names})")
        index[joint] = found
    row: list[float] = []
    for field in ("position", "velocity", "effort"):
        values = list(getattr(message, field))
        if len(values) != len(names):
            raise RecordingError(f"{path}: JointState {field} has {len(values)} values for {len(names)} joints")
        row.extend(float(values[index[joint]]) for joint in RECORDED_JOINTS)
    return row


def _is_bag(path: Path) -> bool:
    return (path.is_file() and path.suffix == ".bag") or (path.is_dir() and (path / "metadata.yaml").exists())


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
    path: str | Path, *, topic: str = "/joint_states", successful_only: bool = False
) -> list[Recording]:
    """Every recording under ``path``: a generated folder, a CSV folder, a bag, or a folder of bags.

    ``successful_only``: of a generated folder, only the trials its manifest marks successful
    (a failed trial's operator may have wandered off the task it is labelled with).
    """
    root = Path(path)
    if not root.exists():
        raise RecordingError(f"{root}: no such file or folder")
    if _is_bag(root):
        return [read_bag_recording(root, topic=topic)]
    if root.is_file():
        return [read_csv_recording(root)]
    manifest = root / "manifest.csv"
    if manifest.exists():
        rows = _manifest_rows(manifest)
        if successful_only:
            rows = [row for row in rows if row.get("success", "True") == "True"]
            if not rows:
                raise RecordingError(f"{manifest}: no successful trials")
        # Joint recordings use the 24 channels; others (data 1) every column the files have.
        header = _header(root / rows[0]["file"])
        channels = JOINT_CHANNELS if set(JOINT_CHANNELS) <= set(header) else tuple(h for h in header if h != "time_s")
        recordings = []
        for row in rows:
            # One operator (data 1, data 2): the trial is the recording block; several: the operator.
            trial = re.search(r"trial(\d+)", row["file"])
            block = f"trial{trial.group(1)}" if trial else row["file"]
            group = block if _single_operator(rows) else row.get("persona", "")
            recordings.append(
                read_csv_recording(
                    root / row["file"], label=int(row["label"]), group=group, task=row.get("task"), channels=channels
                )
            )
        return recordings
    bags = sorted(child for child in root.iterdir() if _is_bag(child))
    csvs = sorted(child for child in root.iterdir() if child.is_file() and child.suffix.lower() == ".csv")
    if not bags and not csvs:
        raise RecordingError(f"{root}: no CSV files, ROS bags or manifest.csv")
    recordings = [read_csv_recording(file) for file in csvs]
    recordings += [read_bag_recording(bag, topic=topic) for bag in bags]
    return recordings


def _single_operator(rows: Sequence[dict[str, str]]) -> bool:
    return len({row.get("persona", "") for row in rows}) == 1


def stack_channels(recordings: Sequence[Recording]) -> NDArray[np.float32]:
    """All samples of the recordings stacked, (sum T, 24): for fitting standardisers."""
    if not recordings:
        raise RecordingError("no recordings")
    stacked = np.concatenate([recording.data for recording in recordings])
    if not math.isfinite(float(stacked.sum())):
        raise RecordingError("recordings contain NaN or inf")
    return stacked

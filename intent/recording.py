"""One labelled recording of joint signals, and what every source shares about it.

A :class:`Recording` holds its channels at 100 Hz (the 24 joint channels of
:data:`JOINT_CHANNELS`, position, velocity and effort of joint_1..joint_7 and the gripper, unless
a channel selection names others), the task label and the recording's group (operator or
recording block, for grouped splits). Names carry the label and the group
(:func:`label_from_name`, :func:`group_from_name`); :func:`resample_to_grid` puts samples on the
100 Hz grid. The sources that make recordings are in :mod:`intent.recordings` (generated folders,
CSV folders) and :mod:`intent.ros_bags`.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from intent.errors import IntentError

RECORDED_JOINTS: tuple[str, ...] = (*(f"joint_{index}" for index in range(1, 8)), "gripper")
#: The 24 channels, in model input order: 8 positions, 8 velocities, 8 efforts.
JOINT_CHANNELS: tuple[str, ...] = tuple(
    f"{joint}_{quantity}" for quantity in ("position", "velocity", "effort") for joint in RECORDED_JOINTS
)
SAMPLE_RATE_HZ = 100.0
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


def resample_to_grid(time_s: NDArray[np.float64], values: NDArray[np.float64], source: str) -> NDArray[np.float32]:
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


def stack_channels(recordings: Sequence[Recording]) -> NDArray[np.float32]:
    """All samples of the recordings stacked, (sum T, 24): for fitting standardisers."""
    if not recordings:
        raise RecordingError("no recordings")
    stacked = np.concatenate([recording.data for recording in recordings])
    if not math.isfinite(float(stacked.sum())):
        raise RecordingError("recordings contain NaN or inf")
    return stacked

"""Fixed-length inputs as the paper builds them, and padded batches of unequal trials.

The paper zero-pads every trial to one length in blocks of 1000 frames (10 s at 100 Hz). Here
frames are standardised first, so a padded zero is the training mean of its channel; trials
longer than the length are cropped at the end.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

#: The paper's padding block [frames] (10 s at 100 Hz).
PAD_BLOCK_FRAMES = 1000


def padded_length(lengths_frames: Sequence[int], *, block_frames: int = PAD_BLOCK_FRAMES) -> int:
    """The smallest multiple of ``block_frames`` that holds the longest trial [frames]."""
    if not lengths_frames:
        raise ValueError("no trials to size the padding from")
    return block_frames * max(1, math.ceil(max(lengths_frames) / block_frames))


def pad_or_crop(frames: NDArray[np.float32], length_frames: int) -> NDArray[np.float32]:
    """(T, C) standardised frames zero-padded or cropped at the end to (length_frames, C)."""
    if length_frames < 1:
        raise ValueError(f"length_frames must be >= 1, got {length_frames}")
    out = np.zeros((length_frames, frames.shape[1]), dtype=np.float32)
    keep = min(length_frames, frames.shape[0])
    out[:keep] = frames[:keep]
    return out


def batch_channels_first(
    trials: Sequence[NDArray[np.float32]], *, length_frames: int | None = None
) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    """Stack (T_i, C) trials into a (B, C, L) batch and their valid lengths (B,) [frames].

    ``length_frames`` None pads to the longest trial (for length-agnostic heads); otherwise
    every trial is padded or cropped to it.
    """
    if not trials:
        raise ValueError("empty batch")
    length = max(trial.shape[0] for trial in trials) if length_frames is None else length_frames
    batch = np.stack([pad_or_crop(trial, length).T for trial in trials])
    valid = np.array([min(trial.shape[0], length) for trial in trials], dtype=np.int64)
    return batch, valid

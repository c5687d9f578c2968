"""Per-channel z-score standardisation, fitted on training recordings only."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from intent.recording import Recording, stack_channels

#: Below this standard deviation a channel is treated as constant (divided by 1, not by ~0).
MIN_STD = 1e-6


@dataclass(frozen=True)
class ChannelStandardizer:
    """``(x - mean) / std`` per channel.

    Attributes:
        mean: per-channel mean, (C,) float32, in the channel's own unit.
        std: per-channel standard deviation, (C,) float32 (constant channels get 1).
    """

    mean: NDArray[np.float32]
    std: NDArray[np.float32]

    @classmethod
    def fit(cls, recordings: Sequence[Recording]) -> ChannelStandardizer:
        """Statistics over every frame of the given (training) recordings."""
        frames = stack_channels(recordings).astype(np.float64)
        std = frames.std(axis=0)
        std[std < MIN_STD] = 1.0
        return cls(mean=frames.mean(axis=0).astype(np.float32), std=std.astype(np.float32))

    @property
    def channel_count(self) -> int:
        return int(self.mean.shape[0])

    def transform(self, data: NDArray[np.floating]) -> NDArray[np.float32]:
        """Standardise (T, C) frames; returns (T, C) float32."""
        if data.ndim != 2 or data.shape[1] != self.channel_count:
            raise ValueError(f"expected (T, {self.channel_count}) frames, got shape {data.shape}")
        return ((data - self.mean) / self.std).astype(np.float32)

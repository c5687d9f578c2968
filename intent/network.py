"""The paper's intent CNN: 4 x (Conv1D + MaxPool(2, stride 2)), one batch norm, two dense layers.

Convolutions are causal (padded on the left only), so a feature at time t depends on frames up
to t and never on later ones; a prefix's features are therefore the same whether or not the
rest of the trial follows. Two heads:

* ``"flatten"`` — the paper's: the last feature map, batch-normalised per channel, flattened
  into the first dense layer; needs a fixed input length (:attr:`IntentNetConfig.length_frames`).
* ``"average"`` — length-agnostic for online use: the mean of the last feature map over the
  valid (non-padded) positions, batch-normalised, into the dense layers. Any prefix length works:
  a trial shorter than one feature (16 frames) is padded causally, on the left, with zeros (the
  training mean of each standardised channel, as the flatten head pads), so its one feature
  sees the whole trial; whatever follows its valid frames in the batch is masked out.

The network returns logits; the softmax lives in the loss (cross-entropy) and in prediction.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Literal

import torch
from torch import nn
from torch.nn import functional

Head = Literal["flatten", "average"]
#: Every pooling halves time: a last-layer feature covers this many input frames.
POOL = 2


@dataclass(frozen=True)
class IntentNetConfig:
    """Architecture of :class:`IntentNet`.

    Attributes:
        num_classes: output classes.
        in_channels: input channels (24: position, velocity, effort of 8 joints).
        length_frames: input length [frames] for the ``"flatten"`` head (ignored by ``"average"``);
            0 before training means "size it by the paper's rule" (the smallest multiple of
            1000 frames that holds the longest training trial).
        kernel_sizes: the four convolutions' kernel sizes [frames at their layer's rate].
        widths: the four convolutions' output channels.
        dense_units: units of the first dense layer.
        dropout: dropout before each dense layer (training only).
        head: ``"flatten"`` (the paper's) or ``"average"`` (any length, for online recognition).
    """

    num_classes: int
    in_channels: int = 24
    length_frames: int = 1000
    kernel_sizes: tuple[int, ...] = (7, 5, 5, 3)
    widths: tuple[int, ...] = (16, 32, 32, 64)
    dense_units: int = 64
    dropout: float = 0.3
    head: Head = "average"

    def __post_init__(self) -> None:
        if self.num_classes < 2:
            raise ValueError(f"num_classes must be >= 2, got {self.num_classes}")
        if len(self.kernel_sizes) != 4 or len(self.widths) != 4:
            raise ValueError("the paper's network has exactly 4 convolutions: give 4 kernel_sizes and 4 widths")
        if min(self.kernel_sizes) < 1 or min(self.widths) < 1 or self.in_channels < 1 or self.dense_units < 1:
            raise ValueError("kernel sizes, widths, in_channels and dense_units must be >= 1")
        if self.head not in ("flatten", "average"):
            raise ValueError(f"head must be 'flatten' or 'average', got {self.head!r}")
        if (self.head == "flatten" and 0 < self.length_frames < POOL**4) or self.length_frames < 0:
            raise ValueError(f"length_frames must be >= {POOL**4} for the flatten head, got {self.length_frames}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {self.dropout}")

    @property
    def frames_per_feature(self) -> int:
        """Input frames per last-layer feature (the total pooling stride)."""
        return int(POOL ** len(self.widths))

    def to_dict(self) -> dict[str, object]:
        data = asdict(self)
        data["kernel_sizes"] = list(self.kernel_sizes)
        data["widths"] = list(self.widths)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> IntentNetConfig:
        values = dict(data)
        values["kernel_sizes"] = tuple(values["kernel_sizes"])  # type: ignore[arg-type]
        values["widths"] = tuple(values["widths"])  # type: ignore[arg-type]
        return cls(**values)  # type: ignore[arg-type]


class CausalConv1d(nn.Conv1d):
    """A Conv1d padded on the left only: output t sees inputs t - k + 1 .. t."""

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        return super().forward(functional.pad(frames, (self.kernel_size[0] - 1, 0)))


class PairMaxPool1d(nn.MaxPool1d):
    """MaxPool1d(2, stride 2) written as a reshape, so ``torch.export`` keeps the length dynamic."""

    def __init__(self) -> None:
        super().__init__(POOL, stride=POOL)

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        batch, channels, length = frames.shape
        pairs = length // POOL
        return frames[:, :, : POOL * pairs].reshape(batch, channels, pairs, POOL).amax(dim=3)


class IntentNet(nn.Module):
    """(B, C, L) standardised frames (+ valid lengths) -> (B, num_classes) logits."""

    def __init__(self, config: IntentNetConfig) -> None:
        super().__init__()
        self.config = config
        layers: list[nn.Module] = []
        channels = config.in_channels
        for kernel, width in zip(config.kernel_sizes, config.widths, strict=True):
            layers += [CausalConv1d(channels, width, kernel), nn.ReLU(), PairMaxPool1d()]
            channels = width
        self.features = nn.Sequential(*layers)
        self.norm = nn.BatchNorm1d(channels)
        if config.head == "flatten":
            if config.length_frames == 0:
                raise ValueError("the flatten head needs length_frames; train_intent_model sizes it from the data")
            # The flatten size follows from the layers: run a dummy input through them.
            with torch.no_grad():
                flat = self.features(torch.zeros(1, config.in_channels, config.length_frames)).numel()
        else:
            flat = channels
        self.dense = nn.Sequential(
            nn.Dropout(config.dropout),
            nn.Linear(flat, config.dense_units),
            nn.ReLU(),
            nn.Dropout(config.dropout),
            nn.Linear(config.dense_units, config.num_classes),
        )

    def forward(self, frames: torch.Tensor, valid_frames: torch.Tensor | None = None) -> torch.Tensor:
        """Logits for a batch.

        Args:
            frames: (B, C, L) standardised frames, a trial's valid frames first (what follows
                them is padding and ignored by the ``"average"`` head).
            valid_frames: (B,) real frames per trial, each >= 1 (``"average"`` head: the mean
                covers only the features these frames complete; a trial of fewer than
                :attr:`IntentNetConfig.frames_per_feature` frames is left-padded with zeros to
                one feature); None means all L.

        Returns:
            (B, num_classes) logits.
        """
        if frames.ndim != 3 or frames.shape[1] != self.config.in_channels:
            raise ValueError(f"expected (B, {self.config.in_channels}, L) frames, got {tuple(frames.shape)}")
        if self.config.head == "flatten":
            if frames.shape[2] != self.config.length_frames:
                raise ValueError(f"the flatten head takes L = {self.config.length_frames}, got {frames.shape[2]}")
            return self.dense(torch.flatten(self.norm(self.features(frames)), 1))
        per_feature = self.config.frames_per_feature
        if valid_frames is None:
            if frames.shape[2] < 1:
                raise ValueError("need at least 1 frame, got 0")
            if frames.shape[2] < per_feature:
                frames = functional.pad(frames, (per_feature - frames.shape[2], 0))
            return self.dense(self.norm(self.features(frames).mean(dim=2)))
        valid = valid_frames.to(device=frames.device, dtype=torch.long)
        if valid.shape != (frames.shape[0],):
            raise ValueError(f"valid_frames must be ({frames.shape[0]},), got {tuple(valid.shape)}")
        if bool((valid < 1).any()) or bool((valid > frames.shape[2]).any()):
            raise ValueError(f"every trial needs 1 to {frames.shape[2]} valid frames (L), got {valid.tolist()}")
        short = valid < per_feature
        if bool(short.any()):
            frames = self._pad_short(frames, valid)
            valid = torch.clamp(valid, min=per_feature)
        features = self.features(frames)  # (B, W, L // 16)
        count = valid // per_feature
        mask = torch.arange(features.shape[2], device=frames.device)[None, :] < count[:, None]
        pooled = (features * mask[:, None, :]).sum(dim=2) / count[:, None]
        return self.dense(self.norm(pooled))

    def _pad_short(self, frames: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """(B, C, max(L, 16)) frames with each trial shorter than 16 frames moved to end at frame 16.

        Zeros fill the frames before it (causal padding) and every frame after its valid ones,
        so nothing but its own frames reaches its feature. Longer trials are kept as they are.
        """
        per_feature = self.config.frames_per_feature
        length = max(frames.shape[2], per_feature)
        shift = torch.clamp(per_feature - valid, min=0)  # (B,) zeros in front of each trial
        source = torch.arange(length, device=frames.device)[None, :] - shift[:, None]  # (B, L')
        keep = (source >= 0) & (source < valid[:, None])
        source = torch.clamp(source, 0, frames.shape[2] - 1)
        gathered = torch.gather(frames, 2, source[:, None, :].expand(-1, frames.shape[1], -1))
        return gathered * keep[:, None, :].to(frames.dtype)

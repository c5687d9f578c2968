"""Online intent recognition: one 24-channel frame at a time, probabilities for the prefix so far.

:class:`OnlineRecognizer` runs a trained ``"average"``-head network incrementally in numpy:
each causal convolution keeps the last k inputs of its layer, each pooling the pending half of
its pair, and the head keeps the running sum of the last layer's features. A frame costs one
small matrix-vector product at layer 1 and, every 2, 4, 8 frames, one at layers 2-4: from the
first complete feature (16 frames) on, the result equals the batch network on the same prefix
(to float32 rounding), with no future frame and no padding to a full length. Before it the
recogniser reports uniform probabilities, where the batch network would pad the short prefix
(:class:`intent.network.IntentNet`); so it does before the shortest prefix the network was
trained on (:attr:`IntentModel.min_prefix_frames`), where its output is an extrapolation from
inputs it never saw. Probabilities are temperature-scaled; below the confidence
threshold the recogniser reports "not sure" (``label`` None).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray

from intent.model import IntentModel
from intent.network import CausalConv1d

#: Default top probability at or above which the recogniser commits to a task.
DEFAULT_CONFIDENCE = 0.8


@dataclass(frozen=True)
class OnlineEstimate:
    """What the recogniser believes after a frame.

    Attributes:
        probabilities: calibrated class probabilities, (K,); uniform before the first feature
            and before the model's shortest trained prefix.
        label: the task label when sure, else None ("not sure").
        name: that task's name, else None.
        frames_seen: frames received since reset.
    """

    probabilities: NDArray[np.float32]
    label: int | None
    name: str | None
    frames_seen: int

    @property
    def sure(self) -> bool:
        return self.label is not None


class _StreamingConv:
    """One causal Conv1d + ReLU + MaxPool(2) fed one input column at a time."""

    def __init__(self, conv: CausalConv1d) -> None:
        weight = conv.weight.detach().numpy().astype(np.float32)  # (out, in, k)
        self.kernel = weight.shape[2]
        # Column j of the window multiplies x[t - k + 1 + j]: window rows oldest first.
        self.matrix = np.ascontiguousarray(weight.transpose(0, 2, 1).reshape(weight.shape[0], -1))
        self.bias = conv.bias.detach().numpy().astype(np.float32) if conv.bias is not None else 0.0
        self.window = np.zeros((self.kernel, weight.shape[1]), dtype=np.float32)
        self.pending: NDArray[np.float32] | None = None

    def reset(self) -> None:
        self.window[:] = 0.0
        self.pending = None

    def push(self, column: NDArray[np.float32]) -> NDArray[np.float32] | None:
        """Feed one input column; the pooled output when a pair completes, else None."""
        if self.kernel > 1:
            self.window[:-1] = self.window[1:]
        self.window[-1] = column
        out = np.maximum(self.matrix @ self.window.reshape(-1) + self.bias, 0.0)
        if self.pending is None:
            self.pending = out
            return None
        pooled = np.maximum(self.pending, out)
        self.pending = None
        return pooled


class OnlineRecognizer:
    """Causal, frame-by-frame class probabilities from a trained intent model.

    Args:
        model: an :class:`IntentModel` whose network has the ``"average"`` head.
        confidence: top probability needed to report a task (else "not sure").
    """

    def __init__(self, model: IntentModel, *, confidence: float = DEFAULT_CONFIDENCE) -> None:
        if model.config.head != "average":
            raise ValueError("online recognition needs the length-agnostic 'average' head; this model has 'flatten'")
        if not 0.0 < confidence <= 1.0:
            raise ValueError(f"confidence must be in (0, 1], got {confidence}")
        self.model = model
        self.confidence = confidence
        net = model.net.eval()
        self._mean = model.standardizer.mean.astype(np.float32)
        self._inverse_std = (1.0 / model.standardizer.std).astype(np.float32)
        self._layers = [_StreamingConv(layer) for layer in net.features if isinstance(layer, CausalConv1d)]
        norm = net.norm
        assert norm.running_mean is not None and norm.running_var is not None
        scale = norm.weight.detach() / torch.sqrt(norm.running_var + norm.eps)
        self._norm_scale = scale.numpy().astype(np.float32)
        self._norm_shift = (norm.bias.detach() - norm.running_mean * scale).numpy().astype(np.float32)
        linears = [layer for layer in net.dense if isinstance(layer, torch.nn.Linear)]
        self._dense = [
            (lin.weight.detach().numpy().astype(np.float32), lin.bias.detach().numpy().astype(np.float32))
            for lin in linears
        ]
        self._uniform = np.full(model.config.num_classes, 1.0 / model.config.num_classes, dtype=np.float32)
        self.reset()

    @property
    def channel_count(self) -> int:
        return len(self.model.channels)

    def reset(self) -> None:
        """Forget the trajectory (a new task begins)."""
        for layer in self._layers:
            layer.reset()
        self._feature_sum = np.zeros(self._layers[-1].matrix.shape[0], dtype=np.float64)
        self._feature_count = 0
        self._frames = 0
        self._probabilities = self._uniform.copy()

    def update(self, frame: NDArray[np.floating]) -> OnlineEstimate:
        """Take one raw frame, (C,) in the model's channel order and units; the estimate so far."""
        values = np.asarray(frame, dtype=np.float32)
        if values.shape != (self.channel_count,):
            raise ValueError(
                f"a frame has {self.channel_count} channels {self.model.channels[:2]}...; got shape {values.shape}"
            )
        if not np.all(np.isfinite(values)):
            bad = [self.model.channels[i] for i in np.flatnonzero(~np.isfinite(values))]
            raise ValueError(f"frame {self._frames} has NaN or inf in {bad}")
        self._frames += 1
        column: NDArray[np.float32] | None = (values - self._mean) * self._inverse_std
        for layer in self._layers:
            assert column is not None
            column = layer.push(column)
            if column is None:
                break
        if column is not None:
            self._feature_sum += column
            self._feature_count += 1
        # The head refreshes with each new feature, and once at the shortest trained prefix.
        if self._informed and (column is not None or self._frames == self.model.min_prefix_frames):
            self._probabilities = self._head()
        return self._estimate()

    @property
    def _informed(self) -> bool:
        """Whether the prefix so far is one the network can speak to (a feature, and the trained length)."""
        return self._feature_count > 0 and self._frames >= self.model.min_prefix_frames

    def _head(self) -> NDArray[np.float32]:
        hidden = (self._feature_sum / self._feature_count).astype(np.float32) * self._norm_scale + self._norm_shift
        for index, (weight, bias) in enumerate(self._dense):
            hidden = weight @ hidden + bias
            if index < len(self._dense) - 1:
                hidden = np.maximum(hidden, 0.0)
        logits = hidden / self.model.temperature
        exp = np.exp(logits - logits.max())
        return (exp / exp.sum()).astype(np.float32)

    def _estimate(self) -> OnlineEstimate:
        best = int(self._probabilities.argmax())
        sure = self._informed and float(self._probabilities[best]) >= self.confidence
        return OnlineEstimate(
            probabilities=self._probabilities.copy(),
            label=self.model.label_map.labels[best] if sure else None,
            name=self.model.label_map.names[best] if sure else None,
            frames_seen=self._frames,
        )

"""A trained intent model as one artifact: network, standardiser, label map, channels, rate.

Saved with ``torch.save`` as plain tensors, numbers and strings, and loaded with
``torch.load(weights_only=True)``, which refuses to unpickle arbitrary objects.
"""

from __future__ import annotations

import json
import logging
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from intent.errors import IntentError
from intent.network import IntentNet, IntentNetConfig
from intent.preprocessing import batch_channels_first
from intent.recording import SAMPLE_RATE_HZ, Recording
from intent.standardizer import ChannelStandardizer

ARTIFACT_FORMAT = "glovebox-intent/1"


class ModelFileError(IntentError):
    """A model file is missing, corrupt, of another format, or does not match the data."""


@dataclass(frozen=True)
class LabelMap:
    """Class index <-> task label and name.

    Attributes:
        labels: the task label of each class index (e.g. (1, 4) for post_in vs survey).
        names: a readable name per class.
    """

    labels: tuple[int, ...]
    names: tuple[str, ...]

    def __post_init__(self) -> None:
        if len(self.labels) != len(self.names) or len(set(self.labels)) != len(self.labels):
            raise ValueError(f"labels must be unique and one per name: {self.labels} / {self.names}")

    def index_of(self, label: int) -> int:
        try:
            return self.labels.index(label)
        except ValueError:
            raise ValueError(f"label {label} is not one of the model's classes {self.labels}") from None


@dataclass
class IntentModel:
    """Everything needed to turn recordings into class probabilities.

    Attributes:
        net: the CNN (kept in eval mode outside training).
        standardizer: the per-channel statistics of the training frames.
        label_map: class indices to task labels and names.
        channels: channel names in input order, (C,).
        sample_rate_hz: the frame rate the model was trained at [Hz].
        temperature: softmax temperature (1 until calibrated on validation data).
        min_prefix_frames: the shortest causal prefix the network was trained on [frames]; an
            online recogniser reports nothing before it (0: no limit, e.g. a file that predates
            the field).
    """

    net: IntentNet
    standardizer: ChannelStandardizer
    label_map: LabelMap
    channels: tuple[str, ...]
    sample_rate_hz: float = SAMPLE_RATE_HZ
    temperature: float = 1.0
    min_prefix_frames: int = 0

    @property
    def config(self) -> IntentNetConfig:
        return self.net.config

    def check_channels(self, channels: Sequence[str], *, source: str = "data") -> None:
        """Raise :class:`ModelFileError` unless the channels are the model's, in its order."""
        if tuple(channels) != self.channels:
            missing = [name for name in self.channels if name not in channels]
            extra = [name for name in channels if name not in self.channels]
            detail = f"missing {missing[:4]}, unexpected {extra[:4]}" if missing or extra else "same names, other order"
            raise ModelFileError(
                f"{source} has a channel layout the model was not trained on ({len(channels)} channels vs "
                f"{len(self.channels)}: {detail})"
            )

    def inputs(self, recordings: Sequence[Recording]) -> tuple[torch.Tensor, torch.Tensor]:
        """Standardised, padded (B, C, L) inputs and valid lengths (B,) for the network."""
        for recording in recordings:
            self.check_channels(recording.channels, source=recording.name)
        trials = [self.standardizer.transform(recording.data) for recording in recordings]
        length = self.config.length_frames if self.config.head == "flatten" else None
        batch, valid = batch_channels_first(trials, length_frames=length)
        return torch.from_numpy(batch), torch.from_numpy(valid)

    @torch.no_grad()
    def logits(self, recordings: Sequence[Recording], *, batch_size: int = 32) -> NDArray[np.float32]:
        """(N, K) logits (before temperature) for recordings."""
        self.net.eval()
        out = []
        for start in range(0, len(recordings), batch_size):
            frames, valid = self.inputs(recordings[start : start + batch_size])
            out.append(self.net(frames, valid).numpy())
        return np.concatenate(out).astype(np.float32)

    def predict_proba(self, recordings: Sequence[Recording]) -> NDArray[np.float32]:
        """(N, K) calibrated class probabilities."""
        return softmax(self.logits(recordings) / self.temperature)

    # --- the artifact -------------------------------------------------------------------------

    def save(self, path: str | Path) -> Path:
        """Write the artifact (atomically: a failed save leaves an existing file untouched)."""
        target = Path(path)
        if target.is_dir():
            raise ModelFileError(f"{target} is a folder; give a file name")
        target.parent.mkdir(parents=True, exist_ok=True)
        payload = {
            "format": ARTIFACT_FORMAT,
            "metadata": json.dumps(
                {
                    "config": self.config.to_dict(),
                    "labels": list(self.label_map.labels),
                    "names": list(self.label_map.names),
                    "channels": list(self.channels),
                    "sample_rate_hz": self.sample_rate_hz,
                    "temperature": self.temperature,
                    "min_prefix_frames": self.min_prefix_frames,
                }
            ),
            "state_dict": {key: value.detach().cpu() for key, value in self.net.state_dict().items()},
            "standardizer_mean": torch.from_numpy(self.standardizer.mean.copy()),
            "standardizer_std": torch.from_numpy(self.standardizer.std.copy()),
        }
        temporary = target.with_name(target.name + ".partial")
        torch.save(payload, temporary)
        temporary.replace(target)
        return target

    @classmethod
    def load(cls, path: str | Path) -> IntentModel:
        """Read an artifact written by :meth:`save`; clear errors for anything else."""
        source = Path(path)
        if source.is_dir():
            raise ModelFileError(f"{source} is a folder, not a model file")
        if not source.is_file():
            raise ModelFileError(f"{source}: no such model file")
        try:
            payload = torch.load(source, map_location="cpu", weights_only=True)
        except Exception as error:
            raise ModelFileError(f"{source}: not a glovebox intent model ({type(error).__name__}: {error})") from None
        if not isinstance(payload, dict) or payload.get("format") != ARTIFACT_FORMAT:
            found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
            raise ModelFileError(f"{source}: format {found!r}, expected {ARTIFACT_FORMAT!r}")
        try:
            meta = json.loads(payload["metadata"])
            net = IntentNet(IntentNetConfig.from_dict(meta["config"]))
            net.load_state_dict(payload["state_dict"])
            standardizer = ChannelStandardizer(
                mean=payload["standardizer_mean"].numpy().astype(np.float32),
                std=payload["standardizer_std"].numpy().astype(np.float32),
            )
            model = cls(
                net=net.eval(),
                standardizer=standardizer,
                label_map=LabelMap(tuple(meta["labels"]), tuple(meta["names"])),
                channels=tuple(meta["channels"]),
                sample_rate_hz=float(meta["sample_rate_hz"]),
                temperature=float(meta["temperature"]),
                min_prefix_frames=int(meta.get("min_prefix_frames", 0)),
            )
        except (KeyError, TypeError, ValueError, RuntimeError) as error:
            raise ModelFileError(f"{source}: damaged model file ({type(error).__name__}: {error})") from None
        if standardizer.channel_count != len(model.channels) or net.config.in_channels != len(model.channels):
            raise ModelFileError(f"{source}: channel count disagrees between network, standardiser and names")
        if not (math.isfinite(model.temperature) and model.temperature > 0.0):
            raise ModelFileError(f"{source}: calibration temperature {model.temperature} is not positive")
        if model.min_prefix_frames < 0:
            raise ModelFileError(f"{source}: shortest trained prefix {model.min_prefix_frames} frames is negative")
        if model.sample_rate_hz != SAMPLE_RATE_HZ:
            raise ModelFileError(
                f"{source}: trained on {model.sample_rate_hz:g} Hz signals; recordings load at {SAMPLE_RATE_HZ:g} Hz"
            )
        return model

    def _export_inputs(self) -> tuple[torch.nn.Module, torch.Tensor, dict[str, dict[int, Any]]]:
        """The deployable module, an example input and its dynamic dimensions."""
        average = self.config.head == "average"
        length = 4 * self.config.frames_per_feature if average else self.config.length_frames
        dims: dict[int, Any] = {0: torch.export.Dim("batch", min=1, max=4096)}
        if average:
            # Multiples of the total pooling stride keep every pooled length exact.
            dims[2] = self.config.frames_per_feature * torch.export.Dim("features", min=1, max=100_000)
        return _Deployable(self).eval(), torch.zeros(2, len(self.channels), length), {"frames": dims}

    def export(self, path: str | Path) -> Path:
        """A ``torch.export`` program (``.pt2``) taking raw (B, C, L) frames to calibrated probabilities.

        Standardisation and temperature are folded in, so deployment needs no package code:
        ``torch.export.load(path).module()(frames)``. The batch size is dynamic, and so is L
        for the ``"average"`` head (any multiple of 16 frames); the ``"flatten"`` head fixes L.
        """
        module, example, dynamic = self._export_inputs()
        with torch.no_grad():
            program = torch.export.export(module, (example,), dynamic_shapes=dynamic)
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        torch.export.save(program, str(target))
        return target

    def export_onnx(self, path: str | Path) -> Path:
        """The same deployable module as an ONNX model (``pip install -e ".[onnx]"``).

        Input ``frames`` (B, C, L) raw float32, output (B, K) calibrated probabilities; dynamic
        dimensions as :meth:`export`. Runs in onnxruntime without torch.
        """
        try:
            import onnxscript  # noqa: F401  (the exporter needs it)
        except ImportError:
            raise ImportError('ONNX export needs the optional extra: pip install -e ".[onnx]"') from None
        module, example, dynamic = self._export_inputs()
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        exporter_log = logging.getLogger("torch.onnx")
        level = exporter_log.level
        exporter_log.setLevel(logging.ERROR)  # it lists every optional op library it lacks
        try:
            with warnings.catch_warnings(), torch.no_grad():
                warnings.simplefilter("ignore", FutureWarning)
                program = torch.onnx.export(module, (example,), dynamo=True, dynamic_shapes=dynamic, verbose=False)
        finally:
            exporter_log.setLevel(level)
        if program is None:
            raise RuntimeError("the ONNX exporter returned no program")
        program.save(str(target))
        return target


class _Deployable(torch.nn.Module):
    mean: torch.Tensor
    std: torch.Tensor

    def __init__(self, model: IntentModel) -> None:
        super().__init__()
        self.net = model.net
        self.register_buffer("mean", torch.from_numpy(model.standardizer.mean.copy())[None, :, None])
        self.register_buffer("std", torch.from_numpy(model.standardizer.std.copy())[None, :, None])
        self.temperature = model.temperature

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        return torch.softmax(self.net((frames - self.mean) / self.std) / self.temperature, dim=1)


def softmax(logits: NDArray[np.floating]) -> NDArray[np.float32]:
    """Row-wise softmax of (N, K) logits."""
    shifted = logits - logits.max(axis=-1, keepdims=True)
    exp = np.exp(shifted)
    return (exp / exp.sum(axis=-1, keepdims=True)).astype(np.float32)

"""Training the intent CNN: class-balanced cross-entropy, Adam, early stopping on validation.

Deterministic for a seed on the CPU: the seed fixes the weight initialisation, the batch order
and the sampled prefixes. ``torch.set_num_threads`` is honoured (never changed here).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import torch
from numpy.typing import NDArray
from torch.nn import functional
from tqdm import tqdm

from intent.model import IntentModel, LabelMap
from intent.network import IntentNet, IntentNetConfig
from intent.preprocessing import batch_channels_first, padded_length
from intent.recording import SAMPLE_RATE_HZ, Recording, prefix_recording, prefix_recording_s
from intent.standardizer import ChannelStandardizer

#: Prefix fractions the validation loss is averaged over when training on prefixes.
VALIDATION_FRACTIONS = (0.25, 0.5, 0.75, 1.0)
#: Prefix lengths [s] the validation loss is averaged over when training on timed prefixes
#: (a trial shorter than a length counts whole).
VALIDATION_TIMES_S = (1.0, 2.0, 4.0, 8.0, 16.0, math.inf)


@dataclass(frozen=True)
class TrainingConfig:
    """How to train.

    Attributes:
        epochs: the most passes over the training set.
        batch_size: trials per gradient step.
        learning_rate: Adam's step size.
        weight_decay: Adam's L2 penalty.
        patience: stop after this many epochs without a lower validation loss (the best
            epoch's weights are kept).
        seed: fixes initialisation, batch order and prefixes.
        min_prefix_fraction: ``"average"`` head only: each training trial is cut to a random
            causal prefix of at least this fraction of it, so the model learns partial
            trajectories (1.0: full trials only). Validation then averages over prefixes of
            :data:`VALIDATION_FRACTIONS`.
        min_prefix_s: ``"average"`` head only; when set, replaces ``min_prefix_fraction``: each
            training trial is cut to the first L seconds, L drawn uniformly from this to the
            longest training trial (a shorter trial counts whole), and validation averages over
            :data:`VALIDATION_TIMES_S`. This is what an online recogniser sees after L seconds
            whatever the task; fractions would give short tasks all the short prefixes, and the
            model would learn that anything seen briefly is a short task.
    """

    epochs: int = 80
    batch_size: int = 16
    learning_rate: float = 2e-3
    weight_decay: float = 1e-4
    patience: int = 12
    seed: int = 0
    min_prefix_fraction: float = 0.2
    min_prefix_s: float | None = None

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.batch_size < 1 or self.patience < 1:
            raise ValueError("epochs, batch_size and patience must be >= 1")
        if not 0.0 < self.min_prefix_fraction <= 1.0:
            raise ValueError(f"min_prefix_fraction must be in (0, 1], got {self.min_prefix_fraction}")
        if self.min_prefix_s is not None and not self.min_prefix_s > 0.0:
            raise ValueError(f"min_prefix_s must be > 0, got {self.min_prefix_s}")


@dataclass
class TrainingHistory:
    """Per-epoch losses, and which epoch's weights were kept."""

    train_loss: list[float] = field(default_factory=list)
    validation_loss: list[float] = field(default_factory=list)
    best_epoch: int = 0


def label_map_for(recordings: Sequence[Recording], names: dict[int, str] | None = None) -> LabelMap:
    """Classes in label order; names from ``names``, else the recordings' task names."""
    labels = sorted({recording.label for recording in recordings})
    known = {recording.label: recording.task for recording in recordings if recording.task}
    chosen = {**known, **(names or {})}
    return LabelMap(tuple(labels), tuple(str(chosen.get(label, f"task{label}")) for label in labels))


def train_intent_model(
    train: Sequence[Recording],
    validation: Sequence[Recording],
    *,
    net_config: IntentNetConfig | None = None,
    training: TrainingConfig | None = None,
    label_map: LabelMap | None = None,
    standardizer: ChannelStandardizer | None = None,
    progress: bool = True,
) -> tuple[IntentModel, TrainingHistory]:
    """Fit standardiser (on ``train`` only) and network; the best-validation model and history.

    ``standardizer`` given: used as it is instead (the paper's protocol fits it on all data,
    which leaks test statistics; :mod:`intent.experiments` reproduces that on purpose only).

    ``net_config`` None: the default architecture with the ``"average"`` head for the classes
    present; a ``"flatten"`` config whose length is 0 is sized by the paper's padding rule.
    """
    training = training or TrainingConfig()
    if not train or not validation:
        raise ValueError(f"need training and validation recordings, got {len(train)} and {len(validation)}")
    channels = train[0].channels
    for recording in (*train, *validation):
        if recording.channels != channels:
            raise ValueError(f"{recording.name}: channels differ from {train[0].name}'s")
    label_map = label_map or label_map_for(train)
    missing = sorted({r.label for r in validation} - set(label_map.labels))
    if missing:
        raise ValueError(f"validation has labels {missing} that training lacks")
    net_config = _sized_net_config(net_config, train, classes=len(label_map.labels), channels=len(channels))
    per_feature = net_config.frames_per_feature

    torch.manual_seed(training.seed)
    rng = np.random.default_rng(training.seed)
    standardizer = standardizer or ChannelStandardizer.fit(train)
    net = IntentNet(net_config)
    model = IntentModel(net, standardizer, label_map, tuple(channels), SAMPLE_RATE_HZ)
    train_frames = [standardizer.transform(r.data) for r in train]
    train_targets = np.array([label_map.index_of(r.label) for r in train])
    timed = net_config.head == "average" and training.min_prefix_s is not None
    prefixes = net_config.head == "average" and (timed or training.min_prefix_fraction < 1.0)
    validation_set = _validation_batches(model, validation, prefixes=prefixes, timed=timed)
    longest_frames = max(len(t) for t in train_frames)
    model.min_prefix_frames = _shortest_prefix_frames(
        train_frames, training, timed=timed, prefixes=prefixes, min_frames=per_feature
    )
    counts = np.bincount(train_targets, minlength=len(label_map.labels)).astype(np.float64)
    # Inverse-frequency class weights: E7 / E8 pit 120 trials against 24.
    weights = torch.tensor(counts.sum() / np.maximum(counts, 1.0) / len(counts), dtype=torch.float32)
    optimiser = torch.optim.Adam(net.parameters(), lr=training.learning_rate, weight_decay=training.weight_decay)
    length: int | None = net_config.length_frames if net_config.head == "flatten" else None

    history = TrainingHistory()
    best_loss, best_state, stale = math.inf, copy.deepcopy(net.state_dict()), 0
    bar = tqdm(range(training.epochs), desc="train intent CNN", unit="epoch", disable=not progress, leave=False)
    for epoch in bar:
        net.train()
        order = rng.permutation(len(train_frames))
        total, seen = 0.0, 0
        for start in range(0, len(order), training.batch_size):
            picked = order[start : start + training.batch_size]
            if len(picked) < 2 and len(order) > 1:
                continue  # batch norm needs two samples
            trials = [train_frames[i] for i in picked]
            if prefixes:
                trials = _sample_prefixes(
                    trials, rng, training, timed=timed, longest_frames=longest_frames, min_frames=per_feature
                )
            frames, valid = batch_channels_first(trials, length_frames=length)
            logits = net(torch.from_numpy(frames), torch.from_numpy(valid))
            loss = functional.cross_entropy(logits, torch.from_numpy(train_targets[picked]), weight=weights)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            total += float(loss.detach()) * len(picked)
            seen += len(picked)
        validation_loss = _validation_loss(net, validation_set, weights)
        history.train_loss.append(total / max(seen, 1))
        history.validation_loss.append(validation_loss)
        bar.set_postfix(train=f"{history.train_loss[-1]:.3f}", val=f"{validation_loss:.3f}")
        if validation_loss < best_loss - 1e-4:
            best_loss, best_state, stale, history.best_epoch = (
                validation_loss,
                copy.deepcopy(net.state_dict()),
                0,
                epoch,
            )
        else:
            stale += 1
            if stale >= training.patience:
                break
    net.load_state_dict(best_state)
    net.eval()
    return model, history


def _sized_net_config(
    net_config: IntentNetConfig | None, train: Sequence[Recording], *, classes: int, channels: int
) -> IntentNetConfig:
    """The network for ``classes`` and ``channels``: the default, or ``net_config`` checked (and sized)."""
    if net_config is None:
        net_config = IntentNetConfig(num_classes=classes, in_channels=channels)
    if net_config.head == "flatten" and net_config.length_frames == 0:
        net_config = dataclasses.replace(net_config, length_frames=padded_length([r.data.shape[0] for r in train]))
    if net_config.num_classes != classes or net_config.in_channels != channels:
        raise ValueError("net_config's classes or channels do not match the data")
    return net_config


def _timed_floor_frames(training: TrainingConfig, min_frames: int) -> int:
    """The shortest timed prefix training draws: ``min_prefix_s``, and at least ``min_frames`` [frames]."""
    assert training.min_prefix_s is not None
    return max(min_frames, math.ceil(training.min_prefix_s * SAMPLE_RATE_HZ))


def _shortest_prefix_frames(
    trials: Sequence[np.ndarray], training: TrainingConfig, *, timed: bool, prefixes: bool, min_frames: int
) -> int:
    """The shortest input :func:`_sample_prefixes` can give from ``trials`` [frames] (a prefix never outlasts its trial)."""
    if timed:
        return min(_timed_floor_frames(training, min_frames), *(len(t) for t in trials))
    if prefixes:
        return min(min(len(t), max(min_frames, math.ceil(training.min_prefix_fraction * len(t)))) for t in trials)
    return min(len(t) for t in trials)


def _sample_prefixes(
    trials: list[np.ndarray],
    rng: np.random.Generator,
    training: TrainingConfig,
    *,
    timed: bool,
    longest_frames: int,
    min_frames: int,
) -> list[np.ndarray]:
    """The causal prefixes one batch trains on, each at least ``min_frames`` long (T, C) arrays.

    ``timed``: the first L seconds, L uniform from ``min_prefix_s`` to the longest trial (what an
    online recogniser sees after L s, whatever the task); else a uniform fraction of each trial
    from ``min_prefix_fraction`` to 1.
    """
    if timed:
        shortest = _timed_floor_frames(training, min_frames)
        lengths = rng.integers(shortest, max(shortest, longest_frames) + 1, size=len(trials))
        return [t[:keep] for t, keep in zip(trials, lengths, strict=True)]
    fractions = rng.uniform(training.min_prefix_fraction, 1.0, size=len(trials))
    return [t[: max(min_frames, math.ceil(f * len(t)))] for t, f in zip(trials, fractions, strict=True)]


def _validation_batches(
    model: IntentModel, validation: Sequence[Recording], *, prefixes: bool, timed: bool = False
) -> list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
    targets = torch.tensor([model.label_map.index_of(r.label) for r in validation])
    minimum = model.config.frames_per_feature
    if timed:
        cuts = [[prefix_recording_s(r, seconds, minimum) for r in validation] for seconds in VALIDATION_TIMES_S]
    else:
        fractions = VALIDATION_FRACTIONS if prefixes else (1.0,)
        cuts = [[prefix_recording(r, fraction, minimum) for r in validation] for fraction in fractions]
    batches = []
    for cut in cuts:
        frames, valid = model.inputs(cut)
        batches.append((frames, valid, targets))
    return batches


@torch.no_grad()
def _validation_loss(
    net: IntentNet, batches: list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]], weights: torch.Tensor
) -> float:
    net.eval()
    losses = [
        float(functional.cross_entropy(net(frames, valid), targets, weight=weights))
        for frames, valid, targets in batches
    ]
    return float(np.mean(losses))


def targets_of(model: IntentModel, recordings: Sequence[Recording]) -> NDArray[np.int64]:
    """(N,) class indices of recordings under the model's label map."""
    return np.array([model.label_map.index_of(r.label) for r in recordings], dtype=np.int64)

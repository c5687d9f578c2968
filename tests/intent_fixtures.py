"""Untrained but fully specified intent models, for tests that need weights, not skill."""

import numpy as np
import torch

from intent.model import IntentModel, LabelMap
from intent.network import IntentNet, IntentNetConfig
from intent.recording import JOINT_CHANNELS, Recording
from intent.standardizer import ChannelStandardizer


def random_model(*, head="average", classes=3, seed=0, length_frames=1000):
    """A model with random weights and batch-norm statistics, and a standardiser of random scale."""
    torch.manual_seed(seed)
    net = IntentNet(IntentNetConfig(num_classes=classes, head=head, length_frames=length_frames))
    with torch.no_grad():
        net.norm.running_mean.uniform_(-0.5, 0.5)
        net.norm.running_var.uniform_(0.5, 2.0)
        net.norm.weight.uniform_(0.5, 1.5)
        net.norm.bias.uniform_(-0.2, 0.2)
    rng = np.random.default_rng(seed)
    standardizer = ChannelStandardizer(
        mean=rng.normal(size=24).astype(np.float32), std=rng.uniform(0.5, 3.0, size=24).astype(np.float32)
    )
    labels = tuple(range(1, classes + 1))
    return IntentModel(
        net.eval(), standardizer, LabelMap(labels, tuple(f"task{i}" for i in labels)), JOINT_CHANNELS, 100.0, 1.7
    )


def random_recording(frames, *, label=1, seed=0, group="g"):
    rng = np.random.default_rng(seed)
    data = np.cumsum(rng.normal(0.0, 0.3, size=(frames, 24)), axis=0).astype(np.float32)
    return Recording(data, label, group, f"task{label}_{group}_{seed}.csv")

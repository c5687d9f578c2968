"""Baselines beside the CNN: the duration-only control and MiniRocket (optional, from aeon).

The duration-only classifier sees nothing but each trial's length. Whatever F1 it reaches is
information the paper's zero padding hands the CNN for free: padded to a fixed length, a
trial's duration is written in where its zeros begin.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from sklearn.neighbors import KNeighborsClassifier

from intent.preprocessing import batch_channels_first
from intent.recording import Recording
from intent.standardizer import ChannelStandardizer

#: Neighbours of the duration-only classifier.
DURATION_NEIGHBOURS = 3
#: MiniRocket's kernel count (aeon's default is 10,000; fewer keep the E1-E8 run short).
MINIROCKET_KERNELS = 2000


def durations_s(recordings: Sequence[Recording]) -> NDArray[np.float64]:
    """(N, 1) trial durations [s]."""
    return np.array([[recording.duration_s] for recording in recordings])


def duration_only_predict(
    train: Sequence[Recording], train_targets: NDArray[np.int64], test: Sequence[Recording]
) -> NDArray[np.int64]:
    """Class indices predicted from trial duration alone (k-nearest neighbours on [s])."""
    neighbours = min(DURATION_NEIGHBOURS, len(train))
    classifier = KNeighborsClassifier(n_neighbors=neighbours).fit(durations_s(train), train_targets)
    return np.asarray(classifier.predict(durations_s(test)), dtype=np.int64)


def minirocket_available() -> bool:
    """Whether aeon (``pip install glovebox[minirocket]``) is installed."""
    try:
        import aeon.classification.convolution_based  # noqa: F401
    except ImportError:
        return False
    return True


def minirocket_predict(
    train: Sequence[Recording],
    train_targets: NDArray[np.int64],
    test: Sequence[Recording],
    *,
    length_frames: int,
    seed: int,
    standardizer: ChannelStandardizer | None = None,
) -> NDArray[np.int64]:
    """Class indices from aeon's MiniRocket on standardised inputs padded to ``length_frames``.

    ``standardizer`` None fits one on ``train``; the experiments pass the CNN's, so both see
    the same inputs under every protocol.
    """
    from aeon.classification.convolution_based import MiniRocketClassifier

    standardizer = standardizer or ChannelStandardizer.fit(train)
    train_x, _ = batch_channels_first([standardizer.transform(r.data) for r in train], length_frames=length_frames)
    test_x, _ = batch_channels_first([standardizer.transform(r.data) for r in test], length_frames=length_frames)
    classifier = MiniRocketClassifier(n_kernels=MINIROCKET_KERNELS, random_state=seed)
    classifier.fit(train_x.astype(np.float64), train_targets)
    return np.asarray(classifier.predict(test_x.astype(np.float64)), dtype=np.int64)

"""Temperature scaling: one scalar T dividing the logits, fitted on validation data by likelihood."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize_scalar

from intent.metrics import ClassIndices
from intent.model import IntentModel
from intent.recordings import Recording, prefix_recording

#: Search range for log T: T from 0.5 to about 20. With a validation set classified perfectly the
#: likelihood keeps rising as T falls, so an unbounded fit would sharpen without limit; no more
#: than 2x sharpening is trusted.
LOG_TEMPERATURE_BOUNDS = (-0.6931471805599453, 3.0)
#: Prefix fractions an online model is calibrated on: down to the first seconds of a trial, where
#: an online recogniser is used as much as anywhere.
PREFIX_FRACTIONS = (0.02, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)


def negative_log_likelihood(logits: NDArray[np.floating], true: ClassIndices, temperature: float) -> float:
    """Mean cross-entropy of (N, K) logits at a temperature."""
    scaled = np.asarray(logits, dtype=float) / temperature
    scaled -= scaled.max(axis=1, keepdims=True)
    log_probabilities = scaled - np.log(np.exp(scaled).sum(axis=1, keepdims=True))
    return float(-np.mean(log_probabilities[np.arange(len(true)), np.asarray(true)]))


def fit_temperature(logits: NDArray[np.floating], true: ClassIndices) -> float:
    """The temperature minimising validation NLL (1.0 if there is nothing to fit on)."""
    if len(true) == 0:
        return 1.0
    result = minimize_scalar(
        lambda log_t: negative_log_likelihood(logits, true, float(np.exp(log_t))),
        bounds=LOG_TEMPERATURE_BOUNDS,
        method="bounded",
    )
    return float(np.exp(result.x))


def calibrate(
    model: IntentModel, validation: Sequence[Recording], *, fractions: Sequence[float] = PREFIX_FRACTIONS
) -> float:
    """Fit and set ``model.temperature`` on validation trials; returns it.

    An ``"average"``-head model is used online on prefixes, so it is calibrated on causal
    prefixes of every validation trial (the fractions given), not only on whole trials: whole
    trials alone are easy, and would teach it a confidence it does not have early on.
    """
    cut = fractions if model.config.head == "average" else (1.0,)
    trials = [prefix_recording(r, f, model.config.frames_per_feature) for f in cut for r in validation]
    true = np.array([model.label_map.index_of(r.label) for r in trials])
    model.temperature = fit_temperature(model.logits(trials), true)
    return model.temperature

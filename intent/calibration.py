"""Temperature scaling: one scalar T dividing the logits, fitted on validation data by likelihood."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize_scalar

from intent.metrics import ClassIndices
from intent.model import IntentModel
from intent.recording import Recording, prefix_recording, prefix_recording_s

#: Search range for log T: T from 0.5 to about 20. With a validation set classified perfectly the
#: likelihood keeps rising as T falls, so an unbounded fit would sharpen without limit; no more
#: than 2x sharpening is trusted.
LOG_TEMPERATURE_BOUNDS = (-0.6931471805599453, 3.0)
#: Prefix fractions an online model is calibrated on: down to the first seconds of a trial, where
#: an online recogniser is used as much as anywhere.
PREFIX_FRACTIONS = (0.02, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
#: Prefix lengths [s] for calibrating a model trained on timed prefixes (shorter trials whole).
PREFIX_TIMES_S = (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0)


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
    model: IntentModel,
    validation: Sequence[Recording],
    *,
    fractions: Sequence[float] = PREFIX_FRACTIONS,
    times_s: Sequence[float] | None = None,
) -> float:
    """Fit and set ``model.temperature`` on validation trials; returns it.

    An ``"average"``-head model is used online on prefixes, so it is calibrated on causal
    prefixes of every validation trial (the fractions given), not only on whole trials: whole
    trials alone are easy, and would teach it a confidence it does not have early on.
    ``times_s``: calibrate on the first so many seconds instead (for timed-prefix training).
    """
    minimum = model.config.frames_per_feature
    if model.config.head == "average" and times_s is not None:
        trials = [prefix_recording_s(r, seconds, minimum) for seconds in times_s for r in validation]
    else:
        cut = fractions if model.config.head == "average" else (1.0,)
        trials = [prefix_recording(r, f, minimum) for f in cut for r in validation]
    true = np.array([model.label_map.index_of(r.label) for r in trials])
    model.temperature = fit_temperature(model.logits(trials), true)
    return model.temperature

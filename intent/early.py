"""Early classification on held-out operators: how soon, and how right, the online recogniser is.

* accuracy and macro-F1 against the fraction of each trial observed (causal prefixes);
* expected calibration error at each fraction;
* earliness: the mean fraction of a trial seen when the recogniser first becomes sure (top
  probability >= its confidence); a trial it never becomes sure of counts as decided at its
  end, with its final prediction;
* the harmonic mean of decision accuracy and (1 - earliness), the usual single figure.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from intent.metrics import expected_calibration_error, score
from intent.model import IntentModel
from intent.online import OnlineRecognizer
from intent.recording import Recording

DEFAULT_FRACTIONS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)


@dataclass(frozen=True)
class EarlyReport:
    """Early-classification figures of one test set.

    Attributes:
        fractions: observed fractions, (F,).
        accuracy: accuracy at each fraction, (F,).
        macro_f1: macro-F1 at each fraction, (F,).
        ece: expected calibration error at each fraction, (F,).
        earliness: mean fraction observed at the decision.
        decision_accuracy: accuracy of the decisions.
        harmonic_mean: 2 a (1 - e) / (a + 1 - e).
        unsure_fraction: trials the recogniser never became sure of.
        confidence: the recogniser's confidence threshold.
    """

    fractions: tuple[float, ...]
    accuracy: tuple[float, ...]
    macro_f1: tuple[float, ...]
    ece: tuple[float, ...]
    earliness: float
    decision_accuracy: float
    harmonic_mean: float
    unsure_fraction: float
    confidence: float

    def to_dict(self) -> dict[str, object]:
        return dict(self.__dict__)


def evaluate_early(
    model: IntentModel,
    test: Sequence[Recording],
    *,
    fractions: Sequence[float] = DEFAULT_FRACTIONS,
    confidence: float = 0.8,
) -> EarlyReport:
    """Stream every test trial through an :class:`OnlineRecognizer` and score its prefixes."""
    if not test:
        raise ValueError("no test recordings")
    recogniser = OnlineRecognizer(model, confidence=confidence)
    true = np.array([model.label_map.index_of(r.label) for r in test])
    at_fraction = np.zeros((len(fractions), len(test), model.config.num_classes))
    decided_at, decided_class, unsure = np.ones(len(test)), np.zeros(len(test), dtype=int), 0
    for trial, recording in enumerate(test):
        recogniser.reset()
        frames = recording.data.shape[0]
        checkpoints: dict[int, list[int]] = {}
        for index, fraction in enumerate(fractions):
            checkpoints.setdefault(max(1, int(np.ceil(fraction * frames))), []).append(index)
        decision = None
        for frame_index, frame in enumerate(recording.data, start=1):
            estimate = recogniser.update(frame)
            if decision is None and estimate.sure:
                decision = (frame_index / frames, int(estimate.probabilities.argmax()))
            for index in checkpoints.get(frame_index, ()):
                at_fraction[index, trial] = estimate.probabilities
        if decision is None:
            unsure += 1
            decision = (1.0, int(estimate.probabilities.argmax()))
        decided_at[trial], decided_class[trial] = decision
    names = model.label_map.names
    scores = [score(true, at_fraction[i].argmax(axis=1), names) for i in range(len(fractions))]
    earliness = float(decided_at.mean())
    accuracy = float(np.mean(decided_class == true))
    harmonic = 0.0 if accuracy + 1.0 - earliness == 0 else 2 * accuracy * (1 - earliness) / (accuracy + 1 - earliness)
    return EarlyReport(
        fractions=tuple(float(f) for f in fractions),
        accuracy=tuple(s.accuracy for s in scores),
        macro_f1=tuple(s.macro_f1 for s in scores),
        ece=tuple(expected_calibration_error(at_fraction[i], true) for i in range(len(fractions))),
        earliness=earliness,
        decision_accuracy=accuracy,
        harmonic_mean=float(harmonic),
        unsure_fraction=unsure / len(test),
        confidence=confidence,
    )

"""Classification scores (scikit-learn), confidence intervals and calibration error."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np
from numpy.typing import NDArray
from scipy import stats
from sklearn.metrics import confusion_matrix, f1_score

#: Class indices, as a list or an integer array, (N,).
ClassIndices: TypeAlias = Sequence[int] | NDArray[np.integer]


@dataclass(frozen=True)
class ClassificationScores:
    """Scores of one test set.

    Attributes:
        macro_f1: unweighted mean of the per-class F1 over the classes that occur in the truth or
            the predictions (a class absent from both has no F1 to count).
        accuracy: fraction correct.
        per_class_f1: F1 of each class, (K,).
        confusion: counts, rows true class, columns predicted, (K, K).
        class_names: the K classes.
    """

    macro_f1: float
    accuracy: float
    per_class_f1: tuple[float, ...]
    confusion: tuple[tuple[int, ...], ...]
    class_names: tuple[str, ...]

    def to_dict(self) -> dict[str, object]:
        return {
            "macro_f1": self.macro_f1,
            "accuracy": self.accuracy,
            "per_class_f1": dict(zip(self.class_names, self.per_class_f1, strict=True)),
            "confusion": [list(row) for row in self.confusion],
            "class_names": list(self.class_names),
        }


def score(true: ClassIndices, predicted: ClassIndices, class_names: Sequence[str]) -> ClassificationScores:
    """Scores of class indices against the truth (per-class F1 and confusion over all K classes)."""
    classes = list(range(len(class_names)))
    true_array, predicted_array = np.asarray(true), np.asarray(predicted)
    occurring = sorted(set(true_array.tolist()) | set(predicted_array.tolist()))
    per_class = f1_score(true_array, predicted_array, labels=classes, average=None, zero_division=0.0)
    return ClassificationScores(
        macro_f1=float(f1_score(true_array, predicted_array, labels=occurring, average="macro", zero_division=0.0)),
        accuracy=float(np.mean(true_array == predicted_array)),
        per_class_f1=tuple(float(value) for value in per_class),
        confusion=tuple(
            tuple(int(c) for c in row) for row in confusion_matrix(true_array, predicted_array, labels=classes)
        ),
        class_names=tuple(class_names),
    )


@dataclass(frozen=True)
class Interval:
    """A mean with its 95 % confidence interval (Student t over seeds)."""

    mean: float
    low: float
    high: float
    n: int

    @property
    def half_width(self) -> float:
        return (self.high - self.low) / 2.0

    def __str__(self) -> str:
        if self.n < 2:
            return f"{self.mean:.3f}"
        return f"{self.mean:.3f} ± {self.half_width:.3f}"


def mean_interval(values: Sequence[float], *, confidence: float = 0.95) -> Interval:
    """Mean and t-interval of repeated measurements (e.g. one F1 per seed)."""
    data = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    if data.size == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    mean = float(data.mean())
    if data.size < 2:
        return Interval(mean, mean, mean, 1)
    half = float(stats.t.ppf(0.5 + confidence / 2.0, data.size - 1) * data.std(ddof=1) / math.sqrt(data.size))
    return Interval(mean, mean - half, mean + half, int(data.size))


def expected_calibration_error(probabilities: NDArray[np.floating], true: ClassIndices, *, bins: int = 10) -> float:
    """ECE: the bin-weighted gap between confidence (top probability) and accuracy."""
    probabilities = np.asarray(probabilities, dtype=float)
    confidence = probabilities.max(axis=1)
    correct = probabilities.argmax(axis=1) == np.asarray(true)
    edges = np.linspace(0.0, 1.0, bins + 1)
    error = 0.0
    for low, high in itertools.pairwise(edges):
        inside = (confidence > low) & (confidence <= high)
        if inside.any():
            error += inside.mean() * abs(confidence[inside].mean() - correct[inside].mean())
    return float(error)

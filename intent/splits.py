"""Train / validation / test splits: the paper's random ones and grouped ones that do not leak.

The paper splits trials at random. With 20 trials per class from one operator, recorded in
blocks (tasks 1-6 of trial k in succession), a random split puts trials of the same block, or of
the same operator, on both sides. A grouped split assigns whole groups (an operator, or a
recording block where there is one operator) to one side only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from intent.recording import Recording

#: The paper's three random protocols (train, validation, test).
PAPER_SPLITS: dict[str, tuple[float, float, float]] = {
    "80/10/10": (0.8, 0.1, 0.1),
    "70/15/15": (0.7, 0.15, 0.15),
    "60/20/20": (0.6, 0.2, 0.2),
}


@dataclass(frozen=True)
class Split:
    """Indices into a recording list, (n,) each."""

    train: tuple[int, ...]
    validation: tuple[int, ...]
    test: tuple[int, ...]

    def take(self, recordings: Sequence[Recording]) -> tuple[list[Recording], list[Recording], list[Recording]]:
        return (
            [recordings[i] for i in self.train],
            [recordings[i] for i in self.validation],
            [recordings[i] for i in self.test],
        )


def _check_fractions(fractions: tuple[float, float, float]) -> None:
    # A test fraction of 0 makes a train / validation split (training a model to ship).
    if len(fractions) != 3 or min(fractions[:2]) <= 0.0 or fractions[2] < 0.0 or abs(sum(fractions) - 1.0) > 1e-9:
        raise ValueError(f"fractions must be (train > 0, validation > 0, test >= 0) summing to 1, got {fractions}")


def random_split(labels: Sequence[int], fractions: tuple[float, float, float], *, seed: int) -> Split:
    """The paper's protocol: trials shuffled and cut by the fractions, stratified by label."""
    _check_fractions(fractions)
    rng = np.random.default_rng(seed)
    parts: list[list[int]] = [[], [], []]
    for label in sorted(set(labels)):
        members = rng.permutation([i for i, value in enumerate(labels) if value == label])
        n_val = max(1, round(fractions[1] * len(members)))
        n_test = max(1, round(fractions[2] * len(members))) if fractions[2] > 0 else 0
        if len(members) < n_val + n_test + 1:
            raise ValueError(
                f"label {label} has {len(members)} trials; these fractions need at least {n_val + n_test + 1}"
            )
        parts[1] += members[:n_val].tolist()
        parts[2] += members[n_val : n_val + n_test].tolist()
        parts[0] += members[n_val + n_test :].tolist()
    return Split(*(tuple(sorted(part)) for part in parts))


def grouped_split(
    labels: Sequence[int], groups: Sequence[str], fractions: tuple[float, float, float], *, seed: int
) -> Split:
    """Whole groups to each side, about the fractions of groups; every class keeps training data.

    Groups are shuffled; at least one group goes to validation and one to test, so with 6
    operators and 60/20/20 each seed leaves one operator out for testing and one for validation.
    """
    _check_fractions(fractions)
    if len(labels) != len(groups):
        raise ValueError("labels and groups differ in length")
    names = sorted(set(groups))
    if len(names) < 3:
        raise ValueError(f"a grouped split needs at least 3 groups, got {names}")
    rng = np.random.default_rng(seed)
    for _ in range(100):
        order = [names[i] for i in rng.permutation(len(names))]
        n_val = max(1, round(fractions[1] * len(names)))
        n_test = max(1, round(fractions[2] * len(names))) if fractions[2] > 0 else 0
        chosen = {"validation": set(order[:n_val]), "test": set(order[n_val : n_val + n_test])}
        train = [i for i, g in enumerate(groups) if g not in chosen["validation"] | chosen["test"]]
        validation = [i for i, g in enumerate(groups) if g in chosen["validation"]]
        test = [i for i, g in enumerate(groups) if g in chosen["test"]]
        # Some groups hold one class only (data 3's operators): make sure training has every class.
        if {labels[i] for i in train} == set(labels):
            return Split(tuple(train), tuple(validation), tuple(test))
    raise ValueError("no grouped split gives every class training data; add groups")


def leave_groups_out(groups: Sequence[str], test_groups: Sequence[str], validation_groups: Sequence[str]) -> Split:
    """Named groups held out: e.g. the held-out operators for test, one training operator for validation."""
    unknown = sorted((set(test_groups) | set(validation_groups)) - set(groups))
    if unknown:
        raise ValueError(f"groups {unknown} are not in the data; groups present: {sorted(set(groups))}")
    if set(test_groups) & set(validation_groups):
        raise ValueError("a group cannot be both validation and test")
    test = tuple(i for i, g in enumerate(groups) if g in test_groups)
    validation = tuple(i for i, g in enumerate(groups) if g in validation_groups)
    train = tuple(i for i, g in enumerate(groups) if g not in test_groups and g not in validation_groups)
    if not train:
        raise ValueError("no training groups left")
    return Split(train, validation, test)

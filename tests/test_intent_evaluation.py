"""Splits, scores, intervals, calibration and the duration-only control."""

import numpy as np
import pytest
from intent_fixtures import random_recording

from intent.baselines import duration_only_predict
from intent.calibration import fit_temperature
from intent.metrics import expected_calibration_error, mean_interval, score
from intent.recording import Recording
from intent.splits import PAPER_SPLITS, grouped_split, leave_groups_out, random_split


def test_random_splits_are_stratified_and_disjoint():
    labels = [label for label in range(1, 7) for _ in range(20)]
    for fractions in PAPER_SPLITS.values():
        split = random_split(labels, fractions, seed=3)
        sides = [set(split.train), set(split.validation), set(split.test)]
        assert sum(map(len, sides)) == len(labels) and not (
            sides[0] & sides[1] or sides[0] & sides[2] or sides[1] & sides[2]
        )
        for label in range(1, 7):
            assert sum(labels[i] == label for i in split.test) == round(fractions[2] * 20)


def test_grouped_splits_never_share_a_group_and_keep_every_class_in_training():
    groups = [f"op{i % 6}" for i in range(60)]
    labels = [1 + (i // 6) % 3 for i in range(60)]
    for seed in range(10):
        split = grouped_split(labels, groups, (0.6, 0.2, 0.2), seed=seed)
        train, validation, test = ({groups[i] for i in side} for side in (split.train, split.validation, split.test))
        assert not (train & test or train & validation or validation & test)
        assert len(test) == 1 and len(validation) == 1
        assert {labels[i] for i in split.train} == {1, 2, 3}


def test_grouped_splits_give_training_every_class_when_groups_hold_one_class():
    # Data 3's case: each operator only did the grid survey (label 7); blocks hold tasks 1-2.
    groups = [f"trial{i}" for i in range(6) for _ in range(2)] + [f"op{i}" for i in range(3)]
    labels = [1, 2] * 6 + [7, 7, 7]
    for seed in range(20):
        split = grouped_split(labels, groups, (0.6, 0.2, 0.2), seed=seed)
        assert {labels[i] for i in split.train} == {1, 2, 7}


def test_split_errors_name_the_problem():
    with pytest.raises(ValueError, match="summing to 1"):
        random_split([1, 1, 1], (0.5, 0.2, 0.2), seed=0)
    with pytest.raises(ValueError, match="at least 3 groups"):
        grouped_split([1, 2], ["a", "b"], (0.6, 0.2, 0.2), seed=0)
    with pytest.raises(ValueError, match="these fractions need at least 3"):
        random_split([1, 1], (0.6, 0.2, 0.2), seed=0)
    assert len(random_split([1, 1], (0.8, 0.2, 0.0), seed=0).validation) == 1
    with pytest.raises(ValueError, match=r"groups \['zed'\] are not in the data"):
        leave_groups_out(["a", "b"], ["zed"], [])


def test_macro_f1_counts_classes_predicted_but_absent_from_the_truth():
    scores = score([0, 0, 1, 1], [0, 2, 1, 1], ["a", "b", "c"])
    assert scores.macro_f1 == pytest.approx(np.mean(scores.per_class_f1))
    assert score([0, 1], [0, 1], ["a", "b", "c"]).macro_f1 == 1.0  # a class in neither has no F1


def test_scores_count_every_class():
    scores = score([0, 0, 1, 1, 2], [0, 1, 1, 1, 1], ["a", "b", "c"])
    assert scores.confusion == ((1, 1, 0), (0, 2, 0), (0, 1, 0))
    assert scores.per_class_f1[2] == 0.0 and scores.accuracy == pytest.approx(0.6)
    assert scores.macro_f1 == pytest.approx((2 / 3 + 2 * (2 / 4 * 1) / (2 / 4 + 1) + 0) / 3)


def test_the_interval_is_a_student_t_interval():
    interval = mean_interval([0.8, 0.9, 1.0])
    assert interval.mean == pytest.approx(0.9)
    assert interval.half_width == pytest.approx(4.302652729911275 * 0.1 / np.sqrt(3))
    assert mean_interval([0.7]).n == 1 and str(mean_interval([0.7])) == "0.700"


def test_calibration_error_and_temperature_recover_known_answers():
    rng = np.random.default_rng(0)
    logits = rng.normal(0, 3, size=(4000, 4))
    true_temperature = 2.5
    scaled = np.exp(logits / true_temperature)
    probabilities = scaled / scaled.sum(axis=1, keepdims=True)
    labels = np.array([rng.choice(4, p=p) for p in probabilities])
    assert fit_temperature(logits, labels) == pytest.approx(true_temperature, rel=0.1)
    assert expected_calibration_error(probabilities, labels) < 0.03
    assert expected_calibration_error(np.eye(4)[(labels + 1) % 4], labels) == pytest.approx(1.0)


def test_the_duration_only_control_reads_lengths_alone():
    train = [random_recording(300 + 10 * i, label=1, seed=i) for i in range(4)]
    train += [random_recording(900 + 10 * i, label=2, seed=10 + i) for i in range(4)]
    test = [random_recording(320, label=1, seed=99), random_recording(910, label=2, seed=98)]
    predicted = duration_only_predict(train, np.array([r.label - 1 for r in train]), test)
    assert predicted.tolist() == [0, 1]


def test_minirocket_separates_two_obviously_different_signals():
    pytest.importorskip("aeon", reason="MiniRocket needs the optional extra: pip install -e '.[minirocket]'")
    from intent.baselines import minirocket_predict

    rng = np.random.default_rng(1)
    time_s = np.arange(200) / 100.0

    def trial(label, seed):
        frequency = 1.0 if label == 1 else 6.0
        data = np.sin(2 * np.pi * frequency * time_s)[:, None] + 0.1 * rng.normal(size=(200, 24))
        return Recording(data.astype(np.float32), label, "g", f"task{label}_{seed}.csv")

    train = [trial(1 + i % 2, i) for i in range(12)]
    test = [trial(1, 100), trial(2, 101)]
    targets = np.array([r.label - 1 for r in train])
    assert minirocket_predict(train, targets, test, length_frames=200, seed=0).tolist() == [0, 1]

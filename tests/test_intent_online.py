"""The online recogniser: frame by frame, it equals the batch network on the prefix seen so far."""

import numpy as np
import pytest
from intent_fixtures import random_model, random_recording

from intent.model import softmax
from intent.online import OnlineRecognizer
from intent.recording import prefix_recording


def test_streaming_equals_the_batch_network_on_every_prefix():
    model = random_model(classes=4, seed=3)
    recording = random_recording(400, seed=5)
    recogniser = OnlineRecognizer(model, confidence=0.99)
    streamed = np.array([recogniser.update(frame).probabilities for frame in recording.data])
    for seen in (16, 17, 48, 160, 250, 399, 400):
        batch = model.predict_proba([prefix_recording(recording, seen / 400)])[0]
        np.testing.assert_allclose(streamed[seen - 1], batch, atol=2e-5)


def test_it_is_not_sure_before_its_first_feature_and_uses_the_temperature():
    model = random_model(classes=3, seed=1)
    recogniser = OnlineRecognizer(model, confidence=0.34)
    recording = random_recording(64, seed=2)
    estimates = [recogniser.update(frame) for frame in recording.data]
    assert all(not e.sure and np.allclose(e.probabilities, 1 / 3) for e in estimates[:15])
    assert estimates[15].sure and estimates[15].frames_seen == 16
    logits = model.logits([recording])[0]
    np.testing.assert_allclose(estimates[-1].probabilities, softmax(logits / model.temperature), atol=2e-5)
    recogniser.reset()
    assert recogniser.update(recording.data[0]).frames_seen == 1


def test_it_reports_nothing_before_the_shortest_prefix_it_was_trained_on():
    model = random_model(classes=3, seed=1)
    model.min_prefix_frames = 40  # between two features (every 16 frames): the head refreshes at 40 itself
    recording = random_recording(120, seed=2)
    recogniser = OnlineRecognizer(model, confidence=0.34)
    estimates = [recogniser.update(frame) for frame in recording.data]
    assert all(not e.sure and np.allclose(e.probabilities, 1 / 3) for e in estimates[:39])
    for seen in (40, 47, 48, 120):
        batch = model.predict_proba([prefix_recording(recording, seen / 120)])[0]
        np.testing.assert_allclose(estimates[seen - 1].probabilities, batch, atol=2e-5)
    # At 40 frames the head holds two features (32 frames); the next refresh is at 48.
    np.testing.assert_allclose(estimates[39].probabilities, estimates[46].probabilities)
    assert estimates[39].sure


def test_a_high_threshold_reports_not_sure():
    model = random_model(classes=3, seed=4)
    model.temperature = 100.0  # nearly uniform probabilities
    recogniser = OnlineRecognizer(model, confidence=0.9)
    for frame in random_recording(100, seed=1).data:
        estimate = recogniser.update(frame)
    assert estimate.label is None and estimate.name is None and estimate.probabilities.max() < 0.9


def test_bad_frames_and_models_are_refused():
    recogniser = OnlineRecognizer(random_model())
    with pytest.raises(ValueError, match="24 channels"):
        recogniser.update(np.zeros(23))
    frame = np.zeros(24)
    frame[17] = np.nan
    with pytest.raises(ValueError, match=r"NaN or inf in \['joint_2_effort'\]"):
        recogniser.update(frame)
    with pytest.raises(ValueError, match="'average' head"):
        OnlineRecognizer(random_model(head="flatten"))
    with pytest.raises(ValueError, match="confidence"):
        OnlineRecognizer(random_model(), confidence=0.0)

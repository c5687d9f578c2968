"""Training on a small generated data set: it learns, it is deterministic, statistics stay on train."""

import dataclasses

import numpy as np
import pytest
import torch

from intent.calibration import (
    LOG_TEMPERATURE_BOUNDS,
    PREFIX_FRACTIONS,
    PREFIX_TIMES_S,
    calibrate,
    fit_temperature,
    negative_log_likelihood,
)
from intent.metrics import score
from intent.network import IntentNetConfig
from intent.recording import prefix_recording, prefix_recording_s, stack_channels
from intent.standardizer import ChannelStandardizer
from intent.training import TrainingConfig, targets_of, train_intent_model

FAST = TrainingConfig(epochs=40, patience=8, seed=0)


def _by_trial(recordings, trials):
    return [r for r in recordings if r.group in trials]


@pytest.fixture(scope="module")
def trained(small_data2):
    _, recordings = small_data2
    train = _by_trial(recordings, {"trial01", "trial02"})
    validation = _by_trial(recordings, {"trial03"})
    test = _by_trial(recordings, {"trial04"})
    model, history = train_intent_model(train, validation, training=FAST, progress=False)
    return model, history, train, validation, test


@pytest.mark.integration
def test_the_network_learns_a_small_generated_set(trained):
    model, history, _, _, test = trained
    assert len({r.label for r in test}) == 6
    scores = score(targets_of(model, test), model.predict_proba(test).argmax(axis=1), model.label_map.names)
    assert scores.macro_f1 >= 0.8, scores
    assert history.validation_loss[history.best_epoch] == min(history.validation_loss)
    assert history.train_loss[-1] < history.train_loss[0]


@pytest.mark.integration
def test_the_standardiser_sees_training_trials_only(trained):
    model, _, train, validation, test = trained
    frames = stack_channels(train).astype(np.float64)
    np.testing.assert_allclose(model.standardizer.mean, frames.mean(axis=0), rtol=1e-5, atol=1e-5)
    everything = ChannelStandardizer.fit([*train, *validation, *test])
    assert not np.allclose(model.standardizer.mean, everything.mean, atol=1e-4)


@pytest.mark.integration
def test_the_same_seed_gives_the_same_weights(small_data2):
    _, recordings = small_data2
    train, validation = _by_trial(recordings, {"trial01", "trial02"}), _by_trial(recordings, {"trial03"})
    config = dataclasses.replace(FAST, epochs=3)
    first, _ = train_intent_model(train, validation, training=config, progress=False)
    second, _ = train_intent_model(train, validation, training=config, progress=False)
    third, _ = train_intent_model(train, validation, training=dataclasses.replace(config, seed=1), progress=False)
    for (name, a), b in zip(first.net.state_dict().items(), second.net.state_dict().values(), strict=True):
        assert torch.equal(a, b), name
    assert any(not torch.equal(a, c) for a, c in zip(first.net.parameters(), third.net.parameters(), strict=True))


@pytest.mark.integration
def test_the_flatten_head_is_sized_by_the_paper_padding_rule(small_data2):
    _, recordings = small_data2
    train, validation = _by_trial(recordings, {"trial01", "trial02"}), _by_trial(recordings, {"trial03"})
    config = IntentNetConfig(num_classes=6, head="flatten", length_frames=0)
    model, _ = train_intent_model(
        train, validation, net_config=config, training=dataclasses.replace(FAST, epochs=2), progress=False
    )
    longest = max(r.data.shape[0] for r in train)
    assert model.config.length_frames % 1000 == 0 and longest <= model.config.length_frames < longest + 1000


@pytest.mark.integration
def test_an_online_model_is_calibrated_on_prefixes_not_only_on_whole_trials(trained):
    model, _, _, validation, _ = trained
    prefixes = [prefix_recording(r, f, 16) for f in PREFIX_FRACTIONS for r in validation]
    logits, true = model.logits(prefixes), targets_of(model, prefixes)
    temperature = calibrate(model, validation)
    assert model.temperature == temperature
    assert np.exp(LOG_TEMPERATURE_BOUNDS[0]) - 1e-6 <= temperature <= np.exp(LOG_TEMPERATURE_BOUNDS[1]) + 1e-6
    assert temperature == pytest.approx(fit_temperature(logits, true))
    assert negative_log_likelihood(logits, true, temperature) <= negative_log_likelihood(logits, true, 1.0) + 1e-9


@pytest.mark.integration
def test_bad_training_inputs_name_the_problem(small_data2):
    _, recordings = small_data2
    with pytest.raises(ValueError, match="need training and validation"):
        train_intent_model(recordings, [], progress=False)
    only_1 = [r for r in recordings if r.label == 1]
    with pytest.raises(ValueError, match="validation has labels"):
        train_intent_model(only_1 + [r for r in recordings if r.label == 2][:1], recordings, progress=False)
    with pytest.raises(ValueError, match="min_prefix_fraction"):
        TrainingConfig(min_prefix_fraction=0.0)


@pytest.mark.integration
def test_timed_prefixes_cut_by_seconds_whatever_the_trial_length(small_data2):
    _, recordings = small_data2
    recording = recordings[0]
    assert prefix_recording_s(recording, 1.0).data.shape[0] == 100
    assert prefix_recording_s(recording, 0.005, 16).data.shape[0] == 16
    assert prefix_recording_s(recording, 1e6).data.shape[0] == recording.data.shape[0]
    assert prefix_recording_s(recording, float("inf")).data.shape[0] == recording.data.shape[0]
    np.testing.assert_array_equal(prefix_recording_s(recording, 2.0).data, recording.data[:200])
    with pytest.raises(ValueError, match="seconds"):
        prefix_recording_s(recording, 0.0)
    with pytest.raises(ValueError, match="min_prefix_s"):
        TrainingConfig(min_prefix_s=-1.0)


@pytest.mark.integration
def test_a_model_trained_on_timed_prefixes_learns_and_is_calibrated_on_them(small_data2):
    _, recordings = small_data2
    train = _by_trial(recordings, {"trial01", "trial02"})
    validation = _by_trial(recordings, {"trial03"})
    test = _by_trial(recordings, {"trial04"})
    model, _ = train_intent_model(
        train, validation, training=dataclasses.replace(FAST, min_prefix_s=0.5), progress=False
    )
    scores = score(targets_of(model, test), model.predict_proba(test).argmax(axis=1), model.label_map.names)
    assert scores.macro_f1 >= 0.8
    assert model.min_prefix_frames == 50  # 0.5 s at 100 Hz: the online recogniser's first trusted frame
    prefixes = [prefix_recording_s(r, seconds, 16) for seconds in PREFIX_TIMES_S for r in validation]
    logits, true = model.logits(prefixes), targets_of(model, prefixes)
    assert calibrate(model, validation, times_s=PREFIX_TIMES_S) == pytest.approx(fit_temperature(logits, true))


def _short_trials(count, *, seed, channels=24):
    """Trials of 3 to 12 frames: task 1 drifts up, task 2 down (a whole trial is under one 16-frame feature)."""
    from intent.recording import Recording

    rng = np.random.default_rng(seed)
    trials = []
    for index in range(count):
        label = 1 + index % 2
        frames = int(rng.integers(3, 13))
        slope = 0.5 if label == 1 else -0.5
        data = slope * np.arange(frames)[:, None] + rng.normal(0.0, 0.3, size=(frames, channels))
        trials.append(Recording(data.astype(np.float32), label, f"g{index % 4}", f"task{label}_{seed}_{index}.csv"))
    return trials


@pytest.mark.integration
def test_the_average_head_trains_and_predicts_on_trials_shorter_than_one_feature():
    train, validation, test = _short_trials(40, seed=0), _short_trials(10, seed=1), _short_trials(20, seed=2)
    assert max(r.data.shape[0] for r in (*train, *validation, *test)) < 16
    model, history = train_intent_model(
        train, validation, training=TrainingConfig(epochs=30, patience=30, seed=0), progress=False
    )
    assert history.train_loss[-1] < history.train_loss[0]
    assert model.min_prefix_frames == min(r.data.shape[0] for r in train)  # a prefix never outlasts its trial
    probabilities = model.predict_proba(test)
    assert probabilities.shape == (20, 2) and np.allclose(probabilities.sum(axis=1), 1.0, atol=1e-5)
    assert (probabilities.argmax(axis=1) == targets_of(model, test)).mean() >= 0.9
    # A 5-frame trial's prediction is its own: batched beside a long trial (and its padding) or alone.
    five = dataclasses.replace(test[0], data=test[0].data[:5])
    long = dataclasses.replace(test[1], data=np.tile(test[1].data, (30, 1)))
    np.testing.assert_allclose(model.predict_proba([five, long])[0], model.predict_proba([five])[0], atol=1e-6)
    np.testing.assert_allclose(model.predict_proba([five, long])[1], model.predict_proba([long])[0], atol=1e-6)

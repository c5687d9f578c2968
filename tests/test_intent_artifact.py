"""The saved intent model: one file, round trip, refused when mismatched, corrupt or unsafe."""

import dataclasses
import json

import numpy as np
import pytest
import torch
from intent_fixtures import random_model, random_recording

from intent.model import IntentModel, ModelFileError
from intent.recording import JOINT_CHANNELS


@pytest.mark.parametrize("head", ["average", "flatten"])
def test_the_artifact_round_trips_to_identical_probabilities(tmp_path, head):
    model = random_model(head=head, classes=4, seed=2)
    model.min_prefix_frames = 50
    recordings = [random_recording(300 + 40 * i, seed=i) for i in range(3)]
    path = model.save(tmp_path / "model.pt")
    loaded = IntentModel.load(path)
    assert loaded.label_map == model.label_map and loaded.channels == model.channels
    assert loaded.temperature == model.temperature and loaded.sample_rate_hz == 100.0
    assert loaded.config == model.config and loaded.min_prefix_frames == 50
    np.testing.assert_array_equal(loaded.predict_proba(recordings), model.predict_proba(recordings))


def test_a_mismatched_channel_layout_is_rejected(tmp_path):
    model = IntentModel.load(random_model().save(tmp_path / "model.pt"))
    recording = random_recording(200)
    swapped = (JOINT_CHANNELS[1], JOINT_CHANNELS[0], *JOINT_CHANNELS[2:])
    with pytest.raises(ModelFileError, match="same names, other order"):
        model.predict_proba([dataclasses.replace(recording, channels=swapped)])
    renamed = ("joint_1_pos", *JOINT_CHANNELS[1:])
    with pytest.raises(ModelFileError, match=r"missing \['joint_1_position'\]"):
        model.predict_proba([dataclasses.replace(recording, channels=renamed)])


class _Payload:
    def __reduce__(self):
        return (print, ("arbitrary code ran",))


def test_corrupt_foreign_and_unsafe_files_are_refused(tmp_path, capsys):
    with pytest.raises(ModelFileError, match="no such model file"):
        IntentModel.load(tmp_path / "missing.pt")
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a model at all")
    with pytest.raises(ModelFileError, match="not a glovebox intent model"):
        IntentModel.load(garbage)
    unsafe = tmp_path / "unsafe.pt"
    torch.save({"format": "glovebox-intent/1", "metadata": _Payload()}, unsafe)
    with pytest.raises(ModelFileError, match="not a glovebox intent model"):
        IntentModel.load(unsafe)
    assert "arbitrary code ran" not in capsys.readouterr().out
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    with pytest.raises(ModelFileError, match="format None"):
        IntentModel.load(foreign)
    good = random_model().save(tmp_path / "good.pt")
    payload = torch.load(good, weights_only=True)
    del payload["state_dict"]["dense.4.bias"]
    torch.save(payload, tmp_path / "damaged.pt")
    with pytest.raises(ModelFileError, match="damaged model file"):
        IntentModel.load(tmp_path / "damaged.pt")
    with pytest.raises(ModelFileError, match="is a folder, not a model file"):
        IntentModel.load(tmp_path)
    with pytest.raises(ModelFileError, match="is a folder; give a file name"):
        random_model().save(tmp_path)
    for field, value, message in (
        ("temperature", -1.0, "calibration temperature -1.0 is not positive"),
        ("sample_rate_hz", 50.0, "trained on 50 Hz signals; recordings load at 100 Hz"),
        ("min_prefix_frames", -1, "shortest trained prefix -1 frames is negative"),
    ):
        odd = random_model()
        setattr(odd, field, value)
        odd.save(tmp_path / "odd.pt")
        with pytest.raises(ModelFileError, match=message):
            IntentModel.load(tmp_path / "odd.pt")


def test_a_failed_save_leaves_the_previous_file_intact(tmp_path, monkeypatch):
    path = random_model(seed=1).save(tmp_path / "model.pt")
    before = path.read_bytes()

    def broken_save(payload, destination, *args, **kwargs):
        with open(destination, "wb") as stream:  # a write that dies half way
            stream.write(b"\x80\x02partial")
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", broken_save)
    with pytest.raises(OSError, match="disk full"):
        random_model(seed=2).save(path)
    assert path.read_bytes() == before


@pytest.mark.integration
@pytest.mark.parametrize("head", ["average", "flatten"])
def test_the_exported_program_matches_the_model_on_raw_frames(tmp_path, head):
    model = random_model(head=head, classes=3, seed=6)
    deployed = torch.export.load(str(model.export(tmp_path / "model.pt2"))).module()
    lengths = [1000, 1000] if head == "flatten" else [480, 160]  # any multiple of 16 for "average"
    for index, length in enumerate(lengths):
        recording = random_recording(length, seed=index)
        raw = torch.from_numpy(recording.data.T[None].copy())
        with torch.no_grad():
            probabilities = deployed(raw).numpy()
        np.testing.assert_allclose(probabilities, model.predict_proba([recording]), atol=1e-5)


@pytest.mark.integration
@pytest.mark.parametrize("head", ["average", "flatten"])
def test_the_onnx_export_runs_in_onnxruntime_like_the_model(tmp_path, head):
    runtime = pytest.importorskip(
        "onnxruntime", reason="ONNX export needs the optional extra: pip install -e '.[onnx]'"
    )
    model = random_model(head=head, classes=3, seed=7)
    session = runtime.InferenceSession(str(model.export_onnx(tmp_path / "model.onnx")))
    lengths = [1000] if head == "flatten" else [480, 160]
    for index, length in enumerate(lengths):
        recording = random_recording(length, seed=index)
        (probabilities,) = session.run(None, {"frames": recording.data.T[None].copy()})
        np.testing.assert_allclose(probabilities, model.predict_proba([recording]), atol=1e-5)


def test_a_file_without_the_shortest_trained_prefix_loads_with_no_limit(tmp_path):
    path = random_model().save(tmp_path / "model.pt")
    payload = torch.load(path, weights_only=True)
    metadata = json.loads(payload["metadata"])
    del metadata["min_prefix_frames"]
    payload["metadata"] = json.dumps(metadata)
    torch.save(payload, tmp_path / "older.pt")
    assert IntentModel.load(tmp_path / "older.pt").min_prefix_frames == 0

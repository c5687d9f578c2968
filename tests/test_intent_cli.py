"""``glovebox intent train | evaluate | experiments`` end to end, from CSV folders and ROS bags."""

import json
import shutil

import numpy as np
import pytest
from recording_files import write_bag

from agents.cli.main import main
from intent.model import IntentModel


def _csv_folder(small_data2, tmp_path, labels):
    """The generated files without their manifest: a plain CSV folder labelled by file name."""
    folder, _ = small_data2
    out = tmp_path / "csv"
    out.mkdir()
    for path in sorted(folder.glob("task*_trial*.csv")):
        if int(path.name[4]) in labels:
            shutil.copy(path, out / path.name)
    return out


def test_a_csv_folder_trains_and_evaluates_end_to_end(small_data2, tmp_path, capsys):
    data = _csv_folder(small_data2, tmp_path, labels={1, 4, 6})
    model_path = tmp_path / "model.pt"
    assert main(["intent", "train", "--data", str(data), "--out", str(model_path), "--epochs", "6", "--quiet"]) == 0
    model = IntentModel.load(model_path)
    assert model.label_map.labels == (1, 4, 6) and model.config.head == "average"
    out = tmp_path / "evaluation"
    assert (
        main(["intent", "evaluate", "--model", str(model_path), "--data", str(data), "--out", str(out), "--quiet"]) == 0
    )
    report = json.loads((out / "scores.json").read_text())
    assert report["trials"] == len(list(data.glob("*.csv")))
    assert len(report["early"]["accuracy"]) == 10 and 0.0 <= report["early"]["earliness"] <= 1.0
    assert (out / "confusion.png").stat().st_size > 0 and (out / "early.png").stat().st_size > 0
    assert "macro-F1" in capsys.readouterr().out


@pytest.mark.parametrize("ros1", [True, False])
def test_ros_bags_train_end_to_end(small_data2, tmp_path, ros1):
    _, recordings = small_data2
    bags = tmp_path / "bags"
    bags.mkdir()
    for recording in recordings:
        if recording.label in (2, 4):
            stem = recording.name.removesuffix(".csv")
            write_bag(bags / (f"{stem}.bag" if ros1 else stem), recording.data[::4].astype(np.float64), ros1=ros1)
    model_path = tmp_path / "model.pt"
    exported = tmp_path / "model.pt2"
    arguments = ["intent", "train", "--data", str(bags), "--out", str(model_path), "--epochs", "3"]
    assert main([*arguments, "--export", str(exported), "--quiet"]) == 0
    assert IntentModel.load(model_path).label_map.labels == (2, 4) and exported.stat().st_size > 0


def test_evaluate_refuses_labels_the_model_does_not_know(small_data2, tmp_path, capsys):
    train = _csv_folder(small_data2, tmp_path, labels={1, 4})
    model_path = tmp_path / "model.pt"
    assert main(["intent", "train", "--data", str(train), "--out", str(model_path), "--epochs", "2", "--quiet"]) == 0
    folder, _ = small_data2
    with pytest.raises(SystemExit) as stop:
        main(["intent", "evaluate", "--model", str(model_path), "--data", str(folder), "--out", str(tmp_path / "e")])
    assert stop.value.code == 2
    assert "glovebox: error: " in (error := capsys.readouterr().err)
    assert "labels [2, 3, 5, 6] the model does not know" in error


def test_experiments_write_the_table_beside_the_paper(small_data2, tmp_path, capsys):
    folder, _ = small_data2
    root = tmp_path / "data"
    root.mkdir()
    (root / "data2").symlink_to(folder)
    out = tmp_path / "experiments"
    arguments = ["intent", "experiments", "--data", str(root), "--out", str(out), "--experiments", "E1"]
    assert main([*arguments, "--seeds", "2", "--epochs", "3", "--no-minirocket", "--quiet"]) == 0
    table = (out / "summary.md").read_text()
    assert "| E1 |" in table and "1.00" in table and "cnn grouped" in table and "duration-only grouped" in table
    runs = (out / "results.csv").read_text().splitlines()
    assert len(runs) == 1 + 4 * 2 * 2  # 4 protocols x 2 seeds x (CNN, duration-only)
    assert (out / "f1_by_experiment.png").exists() and (out / "confusion_E1_grouped.png").exists()
    capsys.readouterr()
    with pytest.raises(SystemExit) as stop:
        main(["intent", "experiments", "--data", str(root), "--out", str(out), "--experiments", "E6", "--quiet"])
    assert stop.value.code == 2
    assert "data3: missing" in capsys.readouterr().err


def test_bad_input_ends_with_one_line_naming_the_problem(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["intent", "evaluate", "--model", str(tmp_path / "none.pt"), "--data", str(tmp_path)])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.strip() == f"glovebox: error: {tmp_path / 'none.pt'}: no such model file"

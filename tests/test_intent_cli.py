"""``glovebox intent train | evaluate | experiments`` end to end, from CSV folders and ROS bags."""

import json
import shutil

import numpy as np
import pytest
from recording_files import write_bag, write_csv

from agents.cli.main import main
from intent.model import IntentModel
from intent.recording import JOINT_CHANNELS


def _csv_folder(small_data2, tmp_path, labels):
    """The generated files without their manifest: a plain CSV folder labelled by file name."""
    folder, _ = small_data2
    out = tmp_path / "csv"
    out.mkdir()
    for path in sorted(folder.glob("task*_trial*.csv")):
        if int(path.name[4]) in labels:
            shutil.copy(path, out / path.name)
    return out


@pytest.mark.integration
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


@pytest.mark.integration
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


@pytest.mark.integration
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


@pytest.mark.integration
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


@pytest.mark.integration
def test_experiments_give_the_same_results_on_one_worker_and_on_two(small_data2, tmp_path):
    from intent.experiments import PROTOCOLS, run_experiments, write_results
    from intent.training import TrainingConfig

    _, recordings = small_data2
    methods = ("cnn", "duration_only")

    def run(workers, protocols=PROTOCOLS):
        return run_experiments(
            {"data2": recordings},
            names=("E1",),
            seeds=(3,),
            protocols=protocols,
            training=TrainingConfig(epochs=2),
            methods=methods,
            show_progress=False,
            workers=workers,
        )

    with pytest.raises(ValueError, match="unknown protocols or methods"):  # refused before any job runs
        run(2, protocols=("paper 50/50",))
    serial, parallel = run(1), run(2)
    assert parallel == serial
    assert [(r.protocol, r.method) for r in serial] == [(p, m) for p in PROTOCOLS for m in methods]
    written = [
        write_results(results, tmp_path / name) for name, results in (("serial", serial), ("parallel", parallel))
    ]
    assert all(written[0][kind].read_bytes() == written[1][kind].read_bytes() for kind in written[0])


def test_bad_input_ends_with_one_line_naming_the_problem(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["intent", "evaluate", "--model", str(tmp_path / "none.pt"), "--data", str(tmp_path)])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.strip() == f"glovebox: error: {tmp_path / 'none.pt'}: no such model file"


UR5_JOINTS = tuple(f"ur5_j{index}" for index in range(1, 7))
UR5_COLUMNS = (
    *(f"{joint}_position" for joint in UR5_JOINTS),
    *(f"{joint}_velocity" for joint in UR5_JOINTS),
    "cabinet_temperature_c",
)


def _other_arm_folder(tmp_path, *, columns=UR5_COLUMNS, frames=(6, 40, 64), name="ur5"):
    """Recordings of a 6-joint arm (positions, velocities and a sensor column), no manifest.

    Task 1 drifts up, task 2 down; every group has a trial of each length in ``frames``.
    """
    folder = tmp_path / name
    folder.mkdir()
    rng = np.random.default_rng(0)
    for label in (1, 2):
        for group in ("ann", "bob", "cat"):
            for trial, length in enumerate(frames, start=1):
                slope = 0.05 if label == 1 else -0.05
                data = slope * np.arange(length)[:, None] + rng.normal(0.0, 0.02, size=(length, len(columns)))
                write_csv(folder / f"task{label}_{group}_trial{trial:02d}.csv", data, channels=columns)
    return folder


def _fails(arguments, capsys):
    capsys.readouterr()
    with pytest.raises(SystemExit) as stop:
        main(arguments)
    assert stop.value.code == 2
    error = capsys.readouterr().err
    assert error.startswith("glovebox: error: ") and error.count("\n") == 1
    return error


@pytest.mark.integration
def test_channels_selects_another_arm_for_training_and_the_model_keeps_them(tmp_path, capsys):
    data = _other_arm_folder(tmp_path)
    model_path = tmp_path / "ur5.pt"
    train = ["intent", "train", "--data", str(data), "--out", str(model_path), "--epochs", "3", "--quiet"]
    assert main([*train, "--channels", "ur5_*_position, ur5_*_velocity"]) == 0
    model = IntentModel.load(model_path)
    assert model.channels == UR5_COLUMNS[:12] and model.config.in_channels == 12
    assert model.label_map.labels == (1, 2)
    # Evaluation reads the model's channels from the model file, without --channels ...
    out = tmp_path / "evaluation"
    evaluate = ["intent", "evaluate", "--model", str(model_path), "--data", str(data), "--quiet"]
    assert main([*evaluate, "--out", str(out)]) == 0
    assert json.loads((out / "scores.json").read_text())["trials"] == 18
    # ... or with them named one by one, when they are the model's in its order.
    assert main([*evaluate, "--out", str(tmp_path / "again"), "--channels", ",".join(UR5_COLUMNS[:12])]) == 0


def test_channels_errors_name_the_missing_channels_and_patterns(tmp_path, capsys):
    data = _other_arm_folder(tmp_path)
    train = ["intent", "train", "--data", str(data), "--out", str(tmp_path / "m.pt"), "--epochs", "1", "--quiet"]
    error = _fails(train, capsys)
    assert "missing channels ['joint_1_position'" in error and "--channels" in error
    error = _fails([*train, "--channels", "ur5_j1_position,ur5_j9_position,ur5_j9_effort"], capsys)
    assert "missing channels ['ur5_j9_position', 'ur5_j9_effort']" in error and "ur5_j1_position" in error
    error = _fails([*train, "--channels", "ur5_*_position,kuka_*"], capsys)
    assert "patterns ['kuka_*'] match no column" in error
    error = _fails([*train, "--channels", "ur5_*_position,ur5_j1_position"], capsys)
    assert "picks ['ur5_j1_position'] more than once" in error
    error = _fails([*train, "--channels", "ur5_j1_position,,ur5_j2_position"], capsys)
    assert "empty item" in error
    assert not (tmp_path / "m.pt").exists()


def test_every_file_must_give_the_same_channels(tmp_path, capsys):
    data = _other_arm_folder(tmp_path)
    write_csv(data / "task1_dan_trial01.csv", np.zeros((30, 13)), channels=(*UR5_COLUMNS[:12], "ur5_j7_position"))
    train = ["intent", "train", "--data", str(data), "--out", str(tmp_path / "m.pt"), "--epochs", "1", "--quiet"]
    error = _fails([*train, "--channels", "ur5_*_position"], capsys)
    assert "task1_dan_trial01.csv: the channel selection picks other channels" in error
    assert "ur5_j7_position" in error


@pytest.mark.integration
def test_evaluation_checks_the_channels_against_the_model(tmp_path, capsys):
    data = _other_arm_folder(tmp_path, frames=(40, 64))
    model_path = tmp_path / "ur5.pt"
    train = ["intent", "train", "--data", str(data), "--out", str(model_path), "--epochs", "2", "--quiet"]
    assert main([*train, "--channels", "ur5_*_position"]) == 0
    evaluate = ["intent", "evaluate", "--model", str(model_path), "--out", str(tmp_path / "e"), "--quiet"]
    # Other channels than the model's, or the model's in another order: refused, naming the difference.
    error = _fails([*evaluate, "--data", str(data), "--channels", "ur5_*_velocity"], capsys)
    assert "channel layout the model was not trained on" in error and "missing ['ur5_j1_position'" in error
    reversed_order = ",".join(reversed(UR5_COLUMNS[:6]))
    error = _fails([*evaluate, "--data", str(data), "--channels", reversed_order], capsys)
    assert "same names, other order" in error
    # Recordings without the model's channels: the model's missing channels are named.
    gen3 = _other_arm_folder(tmp_path, columns=JOINT_CHANNELS, frames=(40,), name="gen3")
    error = _fails([*evaluate, "--data", str(gen3)], capsys)
    assert "missing channels ['ur5_j1_position'" in error

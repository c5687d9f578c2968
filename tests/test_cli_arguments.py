"""Command-line input checked before any work: counts, seeds and output paths."""

import time

import pytest

from agents.autocomplete.shipped import SHIPPED_MODEL_PATH
from agents.cli.main import main
from intent.output_paths import OutputPathError, writable_file, writable_folder


@pytest.mark.parametrize(
    ("command", "message"),
    [
        (
            ["generate", "--preset", "data1", "--seed", "-3", "--out", "OUT"],
            "argument --seed: must be at least 0, got -3",
        ),
        (["demo", "--workers", "0", "--out", "OUT"], "argument --workers: must be at least 1, got 0"),
        (["evaluate", "--workers", "-2", "--out", "OUT"], "argument --workers: must be at least 1, got -2"),
        (["teleop-demo", "--seed", "x", "--out", "OUT"], "argument --seed: expected an integer, got 'x'"),
        (["intent", "train", "--data", "D", "--out", "m.pt", "--threads", "-1"], "--threads: must be at least 0"),
    ],
)
def test_bad_counts_and_seeds_are_argument_errors(tmp_path, capsys, command, message):
    with pytest.raises(SystemExit) as stop:
        main([str(tmp_path / part) if part in ("OUT", "D") else part for part in command])
    assert stop.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "OUT").exists()


def test_output_paths_are_checked_before_the_work(tmp_path, capsys):
    a_file = tmp_path / "a_file"
    a_file.write_text("kept")
    started = time.perf_counter()
    for command in (
        ["evaluate", "--out", str(a_file)],
        ["demo", "--out", str(a_file)],
        ["intent", "evaluate", "--model", str(SHIPPED_MODEL_PATH), "--data", str(tmp_path), "--out", str(a_file)],
    ):
        with pytest.raises(SystemExit) as stop:
            main(command)
        assert stop.value.code == 2
        assert f"{a_file} is a file, not a folder" in capsys.readouterr().err
    for command in (
        ["tune-arbiter", "--model", str(SHIPPED_MODEL_PATH), "--out", str(tmp_path)],
        ["intent", "train", "--data", str(tmp_path), "--out", str(tmp_path)],
    ):
        with pytest.raises(SystemExit) as stop:
            main(command)
        assert stop.value.code == 2
        assert f"{tmp_path} is a folder; give a file name" in capsys.readouterr().err
    # Refused at once: a study or a training run takes minutes.
    assert time.perf_counter() - started < 30.0
    assert a_file.read_text() == "kept" and sorted(path.name for path in tmp_path.iterdir()) == ["a_file"]


def test_the_output_path_helpers(tmp_path):
    nested = writable_folder(tmp_path / "new" / "folder")
    assert nested.is_dir() and list(nested.iterdir()) == []  # the write probe leaves nothing
    assert writable_file(tmp_path / "more" / "model.pt") == tmp_path / "more" / "model.pt"
    assert (tmp_path / "more").is_dir()
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        writable_folder(tmp_path / "f")
    with pytest.raises(OutputPathError, match="cannot write into"):
        writable_folder(tmp_path / "f" / "below")


@pytest.mark.integration
def test_evaluate_leaves_no_goal_file_of_an_earlier_run(tmp_path, capsys):
    names = ("goal.json", "goal_belief.json", "goal_learned.json")
    for name in names:
        (tmp_path / name).write_text('{"met": true}')
    command = ["evaluate", "--tasks", "place_floor", "--personas", "stretcher", "--conditions", "unassisted"]
    assert main([*command, "--seeds", "1", "--out", str(tmp_path), "--quiet"]) == 0
    assert (tmp_path / "summary.md").exists()
    # Unassisted alone has nothing to compare against: no goal check, and none left from before.
    assert not any((tmp_path / name).exists() for name in names)

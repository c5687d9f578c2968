"""The main job: the scripted teleoperation demo and the ``glovebox demo`` command."""

import numpy as np
import pytest

from agents.cli.main import main
from agents.cli.teleop_demo import run_teleop_demo
from agents.cli.teleop_plots import plot_episode


def test_scripted_operator_moves_the_canister_to_the_floor_through_the_master():
    summary, record = run_teleop_demo(seed=0, progress=False)
    assert summary.success, summary
    assert summary.clutch_count >= 2, "the master's small workspace forces re-indexing"
    assert summary.unsafe_contact_steps == 0
    assert 5.0 < summary.duration_s < 30.0
    assert summary.master_path_m > 0.5 and summary.tcp_path_m > 0.5
    assert summary.peak_feedback_force_n <= 35.0 + 1e-9
    clutch = np.asarray(record.clutch)
    assert clutch.any() and not clutch.all()


def test_plot_is_written(tmp_path):
    _, record = run_teleop_demo(seed=1, progress=False)
    path = plot_episode(record, tmp_path / "nested" / "episode.png")
    assert path.exists() and path.stat().st_size > 20_000


def test_cli_demo_prints_a_summary_and_writes_the_plot(tmp_path, capsys):
    status = main(["teleop-demo", "--out", str(tmp_path), "--quiet"])
    output = capsys.readouterr().out
    assert status == 0
    assert "success                True" in output and "clutch presses" in output
    assert (tmp_path / "teleop_episode.png").exists()


@pytest.mark.slow
def test_the_main_demo_runs_the_study_subset_and_writes_its_outputs(tmp_path, capsys):
    status = main(["demo", "--out", str(tmp_path), "--quiet", "--workers", "2"])
    output = capsys.readouterr().out
    assert status == 0
    for task in ("place_floor", "return_sensor", "grid_survey"):
        assert f"| {task} | intent |" in output and f"| {task} | oracle |" in output
    assert (tmp_path / "effort.png").exists() and (tmp_path / "summary.csv").exists()
    assert "assisted episode video" in output

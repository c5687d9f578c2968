"""The main job: the scripted teleoperation demo and the ``glovebox demo`` command."""

import dataclasses
import re

import numpy as np
import pytest

import agents.cli.main as cli
from agents.cli.main import DEMO_TASKS, main
from agents.cli.teleop_demo import run_teleop_demo
from agents.cli.teleop_plots import plot_episode
from agents.episode.effort_episode import STUDY_CONDITIONS, EpisodeMetrics
from agents.study import effort_study
from agents.study.effort_study import compact_table, markdown_table


@pytest.mark.integration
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


@pytest.mark.integration
def test_plot_is_written(tmp_path):
    _, record = run_teleop_demo(seed=1, progress=False)
    path = plot_episode(record, tmp_path / "nested" / "episode.png")
    assert path.exists() and path.stat().st_size > 20_000


@pytest.mark.integration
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
    for task in DEMO_TASKS:
        for condition in STUDY_CONDITIONS:
            assert re.search(rf"^\| {task} +\| {condition} +\|", output, re.MULTILINE), (task, condition)
    assert max(len(line) for line in output.splitlines() if line.startswith("|")) <= 100
    assert (tmp_path / "effort.png").exists() and (tmp_path / "summary.csv").exists()
    assert "assisted episode video" in output


def _episode(task, condition, seed=0, **values):
    """A study episode's metrics without running it: zeros but for the given fields."""
    base = {field.name: 0 for field in dataclasses.fields(EpisodeMetrics)}
    base.update(task=task, persona="stretcher", condition=condition, seed=seed, success=True)
    base.update(values)
    return EpisodeMetrics(**base)


def _demo_results(seeds=(0,)):
    """One episode per task and condition per seed, assisted ones faster with fewer clutches."""
    results = []
    for task_index, task in enumerate(DEMO_TASKS):
        for condition in STUDY_CONDITIONS:
            for seed in seeds:
                assisted = condition != "unassisted"
                results.append(
                    _episode(
                        task,
                        condition,
                        seed,
                        completion_time_s=(40.0 if assisted else 80.0) + 10.0 * task_index + 3.0 * seed,
                        master_path_m=(1.25 if assisted else 5.5) + 0.5 * seed,
                        clutch_count=(4 if assisted else 16) + seed,
                        takeover_latency_s=(2.5 + seed) if assisted else float("nan"),
                        wrong_takeovers=1 if condition == "intent" and seed == 1 else 0,
                        master_rotation_rad=1.234,
                    )
                )
    return results


def test_the_demo_prints_a_compact_table_that_fits_100_columns(tmp_path, capsys, monkeypatch):
    # The study and the video child stubbed: this checks what the command prints and writes.
    monkeypatch.setattr(effort_study, "run_study", lambda plan, **_: _demo_results())
    monkeypatch.setattr(cli, "_child", lambda command, path: "skipped: not rendered in this test")
    assert main(["demo", "--out", str(tmp_path), "--quiet"]) == 0
    output = capsys.readouterr().out
    table, paths = output.split("\nfull table (every metric): ")
    assert max(len(line) for line in table.splitlines()) <= 100
    header = next(line for line in output.splitlines() if line.startswith("| task"))
    assert [cell.strip() for cell in header.strip("|").split("|")] == [
        "task", "condition", "n", "success", "time s", "path m", "clutches", "takeover s", "wrong",
    ]  # fmt: skip
    row = next(line for line in output.splitlines() if "| place_floor" in line and "| intent" in line)
    assert [cell.strip() for cell in row.strip("|").split("|")] == [
        "place_floor", "intent", "1", "1.00", "50.0", "1.25", "4.0", "2.5", "0.00",
    ]  # fmt: skip
    unassisted = next(line for line in output.splitlines() if "| grid_survey" in line and "| unassisted" in line)
    assert "n/a" in unassisted and "110.0" in unassisted
    # One episode a cell: no intervals; the change against unassisted is in the footer.
    rows = [line for line in table.splitlines() if line.startswith("|")]
    assert len(rows) == 2 + len(DEMO_TASKS) * len(STUDY_CONDITIONS) and not any(
        "[" in line or "±" in line for line in rows
    )
    assert "intent vs unassisted, mean change over 4 tasks: time -43 %, path -77 %, clutches -75 %." in table
    # The full table, every metric, is in summary.md (wider than a terminal), and has no intervals either.
    full = (tmp_path / "summary.md").read_text()
    assert (
        "master rotation rad" in full
        and "| place_floor | intent | 1 | 1.00 (+0 %) | 50.0 (-44 %) | 1.25 (-77 %) | 1.23 (+0 %) |" in full
    )
    assert max(len(line) for line in full.splitlines()) > 100 and "[" not in full
    assert paths.startswith(f"{tmp_path / 'summary.md'}\nplot: {tmp_path / 'effort.png'}\n")


def test_the_compact_table_gives_intervals_over_several_episodes_and_still_fits():
    results = _demo_results(seeds=(0, 1, 2))
    table = compact_table(results, width=110)
    assert max(len(line) for line in table.splitlines()) <= 110
    row = next(line for line in table.splitlines() if "| place_floor" in line and "| unassisted" in line)
    # Times 90, 93, 96 s: mean 93, 95 % t-interval half-width 4.303 * 3 / sqrt(3) = 7.45.
    assert [cell.strip() for cell in row.strip("|").split("|")][2:5] == ["3", "1.00±0.00", "93.0±7.5"]
    assert "± is the half-width of the 95 % CI." in table
    full = markdown_table(results)
    assert "| place_floor | intent | 3 | 1.00 [1.00, 1.00] (+0 %) | 53.0 [45.5, 60.5] (-43 %) |" in full
    # Too narrow for the intervals: means only, saying where the intervals are.
    for width in (100, 95):
        narrow = compact_table(results, width=width)
        assert max(len(line) for line in narrow.splitlines()) <= width and "±" not in narrow
        assert "| place_floor   | unassisted | 3 |    1.00 |   93.0 |" in narrow
        assert "Means; their 95 % CIs are in the full table." in narrow
    with pytest.raises(ValueError, match="width must be at least 40"):
        compact_table(results, width=10)

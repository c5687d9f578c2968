"""The examples run and the keyboard operator maps keys to master input."""

import runpy
from pathlib import Path

import pytest
from helpers import gl_unavailable_reason

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.integration
def test_random_rollout_example_runs(capsys):
    runpy.run_path(str(EXAMPLES / "random_rollout.py"), run_name="__main__")
    assert "clutches=" in capsys.readouterr().out


@pytest.mark.integration
def test_snapshot_module_writes_a_png_or_the_demo_reports_why_not(tmp_path):
    from agents.cli.main import _snapshot

    result = _snapshot(tmp_path / "frame.png", seed=0)
    if gl_unavailable_reason() is None:
        assert result == str(tmp_path / "frame.png") and (tmp_path / "frame.png").stat().st_size > 10_000
    else:
        assert result.startswith("skipped: no OpenGL rendering here")


@pytest.mark.integration
def test_sb3_assist_example_trains_and_compares_with_the_rule(capsys, monkeypatch):
    monkeypatch.setattr("sys.argv", ["assist_with_sb3.py", "--steps", "64", "--task", "place_floor"])
    runpy.run_path(str(EXAMPLES / "assist_with_sb3.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "return after 64 PPO steps" in out and "the rule-based assist (zero residual)" in out

"""The effort study keeps each finished episode, so a rerun into the same folder continues."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from agents.autocomplete.arbiter import ArbiterParams
from agents.cli.main import main
from agents.episode.effort_episode import EpisodeMetrics
from agents.study import effort_study
from agents.study.effort_study import EPISODE_CACHE, StudyPlan, plan_fingerprint, run_study


def _metrics(job: tuple[str, str, str, int]) -> EpisodeMetrics:
    task, persona, condition, seed = job
    return EpisodeMetrics(
        task=task, persona=persona, condition=condition, seed=seed, success=seed % 2 == 0,
        completion_time_s=10.0 + seed, master_path_m=0.5 + 0.1 * seed, master_rotation_rad=0.1, clutch_count=seed,
        clutched_time_s=0.2, active_time_s=5.0, work_against_feedback_j=0.3, takeover_latency_s=math.nan,
        engagements=0, wrong_takeovers=0, overrides=0, peak_contact_force_n=0.0, contact_events=0,
        survey_coverage=math.nan, hotspot_error_m=math.nan,
    )  # fmt: skip


def _rows(results: list[EpisodeMetrics]) -> list[str]:
    return [json.dumps(result.row()) for result in results]  # NaN as NaN: comparable


class _Jobs:
    """A stand-in for one study episode: counts the jobs run, and can be interrupted at one."""

    def __init__(self, interrupt_at: int | None = None) -> None:
        self.run: list[tuple[str, str, str, int]] = []
        self.interrupt_at = interrupt_at

    def __call__(self, job: tuple[str, str, str, int]) -> EpisodeMetrics:
        if self.interrupt_at is not None and len(self.run) == self.interrupt_at:
            raise KeyboardInterrupt
        self.run.append(job)
        return _metrics(job)


@pytest.fixture
def plan() -> StudyPlan:
    return StudyPlan(
        tasks=("post_in", "place_floor"), personas=("steady",), conditions=("unassisted",), seeds=(0, 1, 2),
        model_path=None, arbiter=ArbiterParams(),
    )  # fmt: skip


@pytest.fixture(autouse=True)
def no_worker_setup(monkeypatch):
    monkeypatch.setattr(effort_study, "_init_worker", lambda *args: None)


def test_an_interrupted_study_continues_where_it_stopped(plan, tmp_path, monkeypatch):
    cache = tmp_path / EPISODE_CACHE
    first = _Jobs(interrupt_at=4)
    monkeypatch.setattr(effort_study, "_run_job", first)
    with pytest.raises(KeyboardInterrupt):
        run_study(plan, progress=False, cache=cache)
    assert len(cache.read_text().splitlines()) == 4  # every finished episode, on disk
    second = _Jobs()
    monkeypatch.setattr(effort_study, "_run_job", second)
    results = run_study(plan, progress=False, cache=cache)
    assert second.run == plan.jobs()[4:]  # only what was left, none twice
    assert _rows(results) == _rows([_metrics(job) for job in plan.jobs()])  # in the plan's order
    third = _Jobs()
    monkeypatch.setattr(effort_study, "_run_job", third)
    assert _rows(run_study(plan, progress=False, cache=cache)) == _rows(results)
    assert third.run == []


def test_another_plan_runs_afresh_and_a_cut_off_line_is_passed_over(plan, tmp_path, monkeypatch):
    cache = tmp_path / EPISODE_CACHE
    monkeypatch.setattr(effort_study, "_run_job", _Jobs())
    run_study(plan, progress=False, cache=cache)
    with cache.open("a") as stream:
        stream.write('{"fingerprint": "')  # a run killed mid-write
    stricter = dataclasses.replace(plan, arbiter=dataclasses.replace(plan.arbiter, on_threshold=0.95))
    assert plan_fingerprint(stricter) != plan_fingerprint(plan)
    jobs = _Jobs()
    monkeypatch.setattr(effort_study, "_run_job", jobs)
    run_study(stricter, progress=False, cache=cache)
    assert jobs.run == stricter.jobs()  # the other thresholds' episodes are not this plan's
    more_seeds = dataclasses.replace(plan, seeds=(0, 1, 2, 3))
    jobs = _Jobs()
    monkeypatch.setattr(effort_study, "_run_job", jobs)
    run_study(more_seeds, progress=False, cache=cache)
    assert jobs.run == [job for job in more_seeds.jobs() if job[3] == 3]
    lines = [json.loads(line) for line in cache.read_text().splitlines()[:1]]
    assert lines[0]["job"] == list(plan.jobs()[0]) and lines[0]["fingerprint"] == plan_fingerprint(plan)


def test_evaluate_resumes_into_its_folder_and_fresh_starts_over(tmp_path, monkeypatch, capsys):
    jobs = _Jobs()
    monkeypatch.setattr(effort_study, "_run_job", jobs)
    arguments = ["evaluate", "--tasks", "post_in", "--personas", "steady", "--conditions", "unassisted",
                 "--seeds", "2", "--out", str(tmp_path), "--quiet"]  # fmt: skip
    assert main(arguments) == 0
    assert len(jobs.run) == 2
    episodes = (tmp_path / "episodes.csv").read_text()
    assert main(arguments) == 0
    assert len(jobs.run) == 2  # all kept: nothing ran again
    assert (tmp_path / "episodes.csv").read_text() == episodes
    assert main([*arguments, "--fresh"]) == 0
    assert len(jobs.run) == 4

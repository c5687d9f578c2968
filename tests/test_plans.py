"""One plan per task: the nominal plan and the completer's are one planner, in two styles.

Each task's planner (``GloveboxTask.plan``) takes the scene and a ``PlanStyle``. The nominal plan
is it in ``NOMINAL_STYLE`` on the start scene; the completer's plan (``plan_rest``) is it in
``COMPLETER_STYLE`` on the scene the assist sees. From the start state the two differ, and must:
the nominal plan paces a person (pauses at the keyframes, a longer settle before closing, a held
lift) with a person's habits (the port tray approached from the port mouth's stand-off, a lower
approach before the last descent, a look over the canister before the survey rings and a park
after them, grid rows swept end to end), and the recorded trials and the fidelity checks
measured on them rest on it; the completer holds only where the task needs it, and the handover
and effort results rest on that. ``DIFFERENCES`` pins, per task, exactly which style settings
make the difference from the start state, so it can only shrink, never grow unnoticed.
"""

import dataclasses

import gymnasium as gym
import pytest

import glovebox_env  # noqa: F401
from agents.autocomplete.completion_plans import plan_rest
from agents.autocomplete.scene_state import SceneState
from glovebox_env.tasks.plan_style import COMPLETER_STYLE, NOMINAL_STYLE, PlanStyle
from glovebox_env.tasks.registry import PAPER_TASKS, TASK_PLANNERS

#: Settings that only pace the plan: they change holds and tolerances, never where it goes.
PACE = {"pause_s", "settle_s", "align_s", "hold_lift", "insert_tolerance_m"}
#: Per task: the style settings in which, from the start state, the nominal plan and the
#: completer's differ (see PlanStyle for what each does).
DIFFERENCES = {
    "post_in": {"pause_s", "settle_s", "hold_lift", "port_setback"},
    "place_floor": {"pause_s", "low_approach"},
    "grasp_sensor": {"pause_s", "settle_s", "hold_lift"},
    # The completer starts the rings at the station nearest the probe; the nominal plan at +x.
    "radiation_survey": {"from_scene", "survey_over_centre"},
    "return_sensor": {"pause_s", "align_s", "insert_tolerance_m"},
    "post_out": {"pause_s", "settle_s", "low_approach"},
    # The completer begins the raster at the row and row end nearer the detector.
    "grid_survey": {"from_scene", "sweep_grid_rows"},
}
SETTINGS = {field.name for field in dataclasses.fields(PlanStyle)}


def _start_scene(name, seed):
    env = gym.make("Glovebox-v0", task=name)
    env.reset(seed=seed)
    core = env.unwrapped
    return env, core, SceneState.from_env(core)


def _nominal_in(style, settings):
    return dataclasses.replace(style, **{setting: getattr(NOMINAL_STYLE, setting) for setting in settings})


def test_every_paper_task_has_one_planner_and_the_completer_uses_it():
    assert list(TASK_PLANNERS) == list(PAPER_TASKS)
    assert set(DIFFERENCES) == set(PAPER_TASKS)
    assert all(settings <= SETTINGS for settings in DIFFERENCES.values())


@pytest.mark.parametrize("name", PAPER_TASKS)
@pytest.mark.parametrize("seed", [0, 1])
def test_the_nominal_plan_is_the_tasks_planner_on_the_start_scene(name, seed):
    env, core, start = _start_scene(name, seed)
    planner = TASK_PLANNERS[name]
    assert start.held == core.task.start_held
    assert core.task.nominal_plan(core.physics) == planner(start, NOMINAL_STYLE)
    assert plan_rest(name, start) == planner(start, COMPLETER_STYLE)
    env.close()


@pytest.mark.parametrize("name", PAPER_TASKS)
@pytest.mark.parametrize("seed", [0, 1])
def test_from_the_start_the_nominal_plan_is_the_completers_but_for_the_pinned_settings(name, seed):
    env, core, start = _start_scene(name, seed)
    planner = TASK_PLANNERS[name]
    nominal, completer = core.task.nominal_plan(core.physics), plan_rest(name, start)
    differing = DIFFERENCES[name]
    # The completer's style with the nominal plan's settings where they differ draws the nominal plan...
    assert planner(start, _nominal_in(COMPLETER_STYLE, differing)) == nominal
    # ...and with the nominal plan's other settings, its own plan: those make no difference here.
    assert planner(start, _nominal_in(COMPLETER_STYLE, SETTINGS - differing)) == completer
    if differing <= PACE:
        # Pace alone: the same keyframes and gripper states, only holds and tolerances differ.
        assert [(w.position_world_m, w.gripper_closure) for w in nominal] == [
            (w.position_world_m, w.gripper_closure) for w in completer
        ]
    env.close()


@pytest.mark.parametrize("name", PAPER_TASKS)
def test_each_pinned_setting_makes_a_difference(name):
    """A setting that no longer changes the start plan (seeds 0 and 1) comes off ``DIFFERENCES``."""
    starts = [_start_scene(name, seed) for seed in (0, 1)]
    for setting in DIFFERENCES[name]:
        without = DIFFERENCES[name] - {setting}
        assert any(
            TASK_PLANNERS[name](start, _nominal_in(COMPLETER_STYLE, without)) != core.task.nominal_plan(core.physics)
            for _, core, start in starts
        ), setting
    for env, _, _ in starts:
        env.close()

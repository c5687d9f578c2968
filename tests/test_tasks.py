"""The seven glovebox tasks: start states, success through teleoperation, rewards, scoring."""

import gymnasium as gym
import numpy as np
import pytest

from glovebox_env.operators.scripted_master import ScriptedMaster
from glovebox_env.tasks import TASK_CLASSES
from glovebox_env.tasks.registry import PAPER_TASKS, SEQUENCE_TASKS

STARTS_HOLDING = {
    "place_floor": "canister",
    "radiation_survey": "probe",
    "return_sensor": "probe",
    "grid_survey": "probe",
}


def _run_plan(name, seed):
    env = gym.make("Glovebox-v0", task=name)
    observation, info = env.reset(seed=seed)
    core = env.unwrapped
    start_info = info
    script = ScriptedMaster(
        waypoints=core.task.nominal_plan(core.physics), master_params=core.master_params, dt_s=core.dt
    )
    unsafe_steps = 0
    for _ in range(env.spec.max_episode_steps):
        observation, reward, terminated, truncated, info = env.step(script.act(observation))
        terms = {key: value for key, value in info.items() if key.startswith("reward_")}
        assert reward == pytest.approx(sum(terms.values()))
        unsafe_steps += bool(info["unsafe_contact_count"])
        if terminated or truncated:
            break
    env.close()
    return start_info, info, terminated, unsafe_steps, core


def test_the_seven_paper_tasks_are_registered_with_their_labels():
    assert [TASK_CLASSES[name].label for name in PAPER_TASKS] == [1, 2, 3, 4, 5, 6, 7]


@pytest.mark.integration
@pytest.mark.parametrize("name", PAPER_TASKS)
@pytest.mark.parametrize("seed", [0, 1])
def test_each_task_is_done_through_the_master_by_its_nominal_plan(name, seed):
    start, final, terminated, unsafe_steps, _ = _run_plan(name, seed)
    assert start["task"] == name and not start["success"]
    assert start["held_object"] == STARTS_HOLDING.get(name)
    assert terminated and final["success"], final["phase"]
    assert final["reward_success"] > 0.0
    assert 2.0 < final["time_s"] < 40.0
    assert unsafe_steps == 0


def test_start_states_are_randomised_by_the_seed():
    positions = []
    for seed in (0, 1):
        env = gym.make("Glovebox-v0", task="post_in")
        env.reset(seed=seed)
        positions.append(env.unwrapped.physics.data.body("canister").xpos.copy())
        env.close()
    assert np.linalg.norm(positions[0] - positions[1]) > 1e-3


def test_grid_survey_finds_the_hidden_hotspot_from_the_probe_readings():
    _, final, _, _, core = _run_plan("grid_survey", 2)
    assert final["survey_coverage"] >= 0.95
    assert final["hotspot_error_m"] < 0.03
    assert core.task.survey.estimate_hotspot().readings > 50


def test_dense_reward_rises_as_the_tcp_nears_the_goal():
    env = gym.make("Glovebox-v0", task="post_in")
    observation, info = env.reset(seed=0)
    core = env.unwrapped
    script = ScriptedMaster(
        waypoints=core.task.nominal_plan(core.physics), master_params=core.master_params, dt_s=core.dt
    )
    first = info["reward_distance"]
    for _ in range(300):
        observation, _, _, _, info = env.step(script.act(observation))
    assert info["reward_distance"] > first + 0.1
    env.close()


@pytest.mark.integration
def test_sequence_runs_tasks_one_to_six_each_from_where_the_last_ended():
    env = gym.make("Glovebox-v0", task="sequence")
    observation, info = env.reset(seed=0)
    core = env.unwrapped
    assert info["task"] == "post_in"
    done_order, unsafe_steps = [], 0
    current = core.task.active_name
    script = ScriptedMaster(
        waypoints=core.task.nominal_plan(core.physics), master_params=core.master_params, dt_s=core.dt
    )
    for _ in range(env.spec.max_episode_steps):
        observation, _, terminated, truncated, info = env.step(script.act(observation))
        unsafe_steps += bool(info["unsafe_contact_count"])
        if info["task_success"]:
            done_order.append(info["task"])
        if core.task.active_name != current and not terminated:
            # A new task begins where the last ended: re-plan from the scene as it is.
            current = core.task.active_name
            script = ScriptedMaster(
                waypoints=core.task.nominal_plan(core.physics), master_params=core.master_params, dt_s=core.dt
            )
        if terminated or truncated:
            break
    assert tuple(done_order) == SEQUENCE_TASKS
    assert terminated and info["success"] and info["sequence_index"] == 5
    assert 20.0 < info["time_s"] < 100.0
    assert unsafe_steps == 0
    env.close()


def test_the_sequence_task_does_the_registry_order():
    from glovebox_env.tasks.sequence import SequenceTask

    assert tuple(task.name for task in SequenceTask().tasks) == SEQUENCE_TASKS

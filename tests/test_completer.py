"""The autocompleter: smooth legs within limits, plans from the scene, finishes every task."""

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

import glovebox_env  # noqa: F401
from agents.autocomplete.completer import DEFAULT_CONTACT_FORCE_CAP_N
from agents.autocomplete.completion_plans import plan_rest
from agents.autocomplete.handover import run_handover
from agents.autocomplete.kinematics import ArmKinematics
from agents.autocomplete.scene_state import SceneState
from agents.autocomplete.trajectory import TrajectoryLimits, TrajectoryPlanner, UnreachablePlanError
from glovebox_env.errors import ConfigurationError
from glovebox_env.operators import NAMED_PERSONAS
from glovebox_env.tasks.plans import TOOL_DOWN_QUAT, Waypoint
from glovebox_env.tasks.registry import TASK_PLANNERS


@pytest.fixture(scope="module")
def kinematics():
    env = gym.make("Glovebox-v0")
    yield ArmKinematics(env.unwrapped.physics)
    env.close()


def _reset(task, seed=0):
    env = gym.make("Glovebox-v0", task=task)
    observation, info = env.reset(seed=seed)
    return env, env.unwrapped, observation, info


def test_legs_are_continuous_and_keep_the_cartesian_limits(kinematics):
    env, core, observation, _ = _reset("post_out")
    limits = TrajectoryLimits()
    legs = TrajectoryPlanner(kinematics, limits=limits).plan(
        plan_rest("post_out", SceneState.from_env(core)),
        start_position_world_m=tuple(observation["ee_pose"][:3]),
        start_quat_world=tuple(observation["ee_pose"][3:]),
        joint_position_rad=core.physics.arm_qpos(),
    )
    dt = 0.002
    previous = None
    for leg in legs:
        times = np.arange(0.0, leg.duration_s + dt / 2, dt)
        positions = np.array([leg.pose_at(t)[0] for t in times])
        np.testing.assert_allclose(positions[-1], leg.waypoint.position_world_m, atol=1e-9)
        if previous is not None:
            np.testing.assert_allclose(positions[0], previous, atol=1e-9)
        speed = np.linalg.norm(np.diff(positions, axis=0), axis=1) / dt
        assert speed.max() <= limits.max_speed_m_s * 1.01
        assert speed[0] < 1e-3 and speed[-1] < 1e-3  # rest to rest: smooth at the keyframes
        acceleration = np.abs(np.diff(speed)) / dt
        assert acceleration.max() <= limits.max_acceleration_m_s2 * 1.05
        previous = positions[-1]
    env.close()


def test_an_unreachable_waypoint_is_refused(kinematics):
    env, core, observation, _ = _reset("post_in")
    planner = TrajectoryPlanner(kinematics)
    with pytest.raises(UnreachablePlanError, match="out of reach"):
        planner.plan(
            [Waypoint((1.5, 0.0, 0.4), TOOL_DOWN_QUAT, 0.0)],
            start_position_world_m=tuple(observation["ee_pose"][:3]),
            start_quat_world=tuple(observation["ee_pose"][3:]),
            joint_position_rad=core.physics.arm_qpos(),
        )
    env.close()


def test_unknown_task_lists_the_completers():
    with pytest.raises(ConfigurationError, match="post_in"):
        plan_rest("juggle", None)  # type: ignore[arg-type]


def test_plans_skip_what_is_done():
    env, core, _, _ = _reset("place_floor")  # starts with the canister held
    state = SceneState.from_env(core)
    plan = plan_rest("place_floor", state)
    assert plan[0].gripper_closure == 1.0  # no re-grasp of a held canister
    assert (
        math.hypot(
            plan[1].position_world_m[0] - core.task.place_xy[0], plan[1].position_world_m[1] - core.task.place_xy[1]
        )
        < 1e-9
    )
    # Handed over on the way down above the place point: straight on down, not back up first.
    px, py = state.place_xy_m
    lower = dataclasses.replace(state, tcp_position_world_m=(px + 0.005, py, 0.20))
    descent = plan_rest("place_floor", lower)[0]
    assert descent.position_world_m[2] < 0.2 and descent.gripper_closure == 1.0
    env.close()


@pytest.mark.integration
@pytest.mark.parametrize("task", sorted(TASK_PLANNERS))
def test_the_completer_finishes_each_task_after_a_handover(task, kinematics):
    result = run_handover(task=task, persona=NAMED_PERSONAS["brisk"], handover_s=2.5, seed=3, kinematics=kinematics)
    assert result.handed_over and result.failure is None
    assert result.success, task
    assert result.peak_contact_force_n <= DEFAULT_CONTACT_FORCE_CAP_N


@pytest.mark.slow
@pytest.mark.parametrize("task", sorted(TASK_PLANNERS))
def test_autonomous_success_from_handovers_across_operators_and_times(task, kinematics):
    """Every named operator, handing over at 1, 4 and 8 s: at least 98 % finish."""
    results = [
        run_handover(task=task, persona=persona, handover_s=handover_s, seed=seed, kinematics=kinematics)
        for persona in NAMED_PERSONAS.values()
        for handover_s, seed in ((1.0, 0), (4.0, 1), (8.0, 2))
    ]
    rate = sum(result.success for result in results) / len(results)
    assert rate >= 0.98, [(r.failure, r.completion_time_s) for r in results if not r.success]
    assert max(result.peak_contact_force_n for result in results) <= DEFAULT_CONTACT_FORCE_CAP_N


@pytest.mark.integration
def test_an_offset_shifts_the_target_and_arrival_is_judged_against_it(kinematics):
    """The residual assist's correction: the plan is driven shifted, and its legs still complete."""
    from agents.autocomplete.completer import TaskCompleter
    from agents.autocomplete.handover import RESTING_ACTION

    env, core, _, info = _reset("grid_survey", seed=2)
    plain, shifted = TaskCompleter(kinematics), TaskCompleter(kinematics)
    plain.start(core, "grid_survey")
    shifted.start(core, "grid_survey")
    offset = np.array([0.02, -0.015, 0.0])
    a = plain.command(core, blend_weight=1.0, contact_force_n=0.0)
    b = shifted.command(core, blend_weight=1.0, contact_force_n=0.0, target_offset_m=offset)
    np.testing.assert_allclose(b.target_position_world_m - a.target_position_world_m, offset, atol=1e-12)
    for _ in range(1500):
        force = float(info["max_unsafe_contact_force_n"])
        core.set_assist(shifted.command(core, blend_weight=1.0, contact_force_n=force, target_offset_m=offset))
        _, _, _, _, info = env.step(RESTING_ACTION)
        if shifted.leg_index >= 3:
            break
    # Three waypoints reached within their tolerance of the shifted points: no arrival timeout.
    assert shifted.failure is None and shifted.leg_index >= 3
    reached = np.asarray(shifted.legs[2].waypoint.position_world_m) + offset
    assert math.dist(core.physics.tcp_position_view, reached) < 0.03
    env.close()

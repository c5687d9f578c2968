"""The belief-space assist: what the probable tasks share, driven before the recogniser is sure.

Scripted posteriors stand in for the recogniser, so each test knows what the assist believes.
"""

import math

import gymnasium as gym
import numpy as np
import pytest

import glovebox_env  # noqa: F401
from agents.autocomplete.arbiter import ArbiterParams
from agents.autocomplete.belief_assist import BeliefAssist, BeliefParams, begins_with, shared_prefix
from agents.autocomplete.completion_plans import plan_rest
from agents.autocomplete.kinematics import ArmKinematics
from agents.autocomplete.scene_state import SceneState
from agents.episode.effort_episode import run_episode
from agents.episode.hooks import AssistHook, RecognizerHook
from glovebox_env.episode import Episode
from glovebox_env.errors import ConfigurationError
from glovebox_env.operators import NAMED_PERSONAS
from glovebox_env.tasks.plans import TOOL_DOWN_QUAT, Waypoint
from glovebox_env.tasks.registry import PAPER_TASKS

NAMES = PAPER_TASKS
REST = np.array([0, 0, 0, 0, 0, 0, -1.0, -1.0, 1.0])  # hand still, gripper open, dead-man held
RULE = ArbiterParams(on_threshold=0.9, margin=0.2, consecutive=10)


@pytest.fixture(scope="module")
def kinematics():
    env = gym.make("Glovebox-v0")
    yield ArmKinematics(env.unwrapped.physics)
    env.close()


def posterior(**probabilities):
    """The named tasks' probabilities, the rest spread evenly over the other tasks."""
    rest = (1.0 - sum(probabilities.values())) / (len(NAMES) - len(probabilities))
    return np.array([probabilities.get(name, rest) for name in NAMES])


class Scripted:
    """An intent source that reports ``schedule(step)`` (a posterior over NAMES) at each step."""

    task_names = NAMES

    def __init__(self, schedule):
        self.schedule = schedule
        self.steps = 0

    def reset(self):
        self.steps = 0

    def update(self, joint_state):
        self.steps += 1
        return self.schedule(self.steps)


def keyframe(x, y, z, closure=0.0):
    return Waypoint((x, y, z), TOOL_DOWN_QUAT, closure)


def test_the_shared_prefix_ends_where_the_plans_part_below_the_travel_layer_or_at_the_gripper():
    params = BeliefParams()
    a = [keyframe(0.15, -0.15, 0.40), keyframe(0.49, 0.0, 0.40), keyframe(0.49, 0.0, 0.32)]
    b = [keyframe(0.155, -0.15, 0.40), keyframe(-0.45, 0.15, 0.44)]
    assert shared_prefix([a, b], params, gripper_closure=0.0) == a[:1]
    # One plan alone: everything down to the travel layer's floor.
    assert shared_prefix([a], params, gripper_closure=0.0) == a[:2]
    # Holding something, a keyframe that opens the gripper is not shared motion; nor one that closes it.
    assert shared_prefix([a], params, gripper_closure=1.0) == []
    closing = [keyframe(0.15, -0.15, 0.40), keyframe(0.15, -0.15, 0.40, closure=1.0)]
    assert shared_prefix([closing], params, gripper_closure=0.0) == closing[:1]
    assert shared_prefix([a, []], params, gripper_closure=0.0) == []
    assert begins_with(a, a[:1], params) and not begins_with(b[1:], a[:1], params)
    with pytest.raises(ConfigurationError, match="off_mass"):
        BeliefParams(on_mass=0.5, off_mass=0.6)


def run_scripted(kinematics, task, schedule, *, steps, driver=None, seed=0, belief_params=None):
    """``task``'s start, a resting operator (or ``driver``), the belief assist on ``schedule``.

    Returns the assist, the desired target per step [m] (n, 3), the TCP per step [m] (n, 3) and
    the env.
    """
    env = gym.make("Glovebox-v0", task=task)
    core = env.unwrapped
    observation, info = env.reset(seed=seed)
    assist = BeliefAssist(
        task_names=NAMES, kinematics=kinematics, arbiter_params=RULE, dt_s=core.dt, belief_params=belief_params
    )
    assist.reset(true_task=task)
    recognizer = RecognizerHook(Scripted(schedule))
    desired, tcp = [], []

    def act(observation):
        desired.append(np.array(core.teleop.desired_position_world_m))
        tcp.append(np.array(observation["ee_pose"][:3]))
        return REST.copy() if driver is None else driver(core, assist, len(desired))

    Episode(
        env, observation=observation, info=info, driver=act, hooks=[recognizer, AssistHook(assist, recognizer)]
    ).run(steps)
    return assist, np.array(desired), np.array(tcp), env


@pytest.mark.integration
def test_two_tasks_with_a_shared_start_move_the_arm_before_the_recogniser_is_sure(kinematics):
    # post_in and grasp_sensor both turn the tool down at the reorientation point first; the
    # recogniser never gets past 0.45 for either (the rule never engages).
    unsure = posterior(post_in=0.45, grasp_sensor=0.45)
    scene_env = gym.make("Glovebox-v0", task="post_in")
    scene_env.reset(seed=0)
    state = SceneState.from_env(scene_env.unwrapped)
    scene_env.close()
    plans = {name: plan_rest(name, state) for name in ("post_in", "grasp_sensor")}
    shared = plans["post_in"][0].position_world_m
    assert plans["grasp_sensor"][0].position_world_m == shared
    assist, _, tcp, env = run_scripted(kinematics, "post_in", lambda step: unsure, steps=700)
    assert assist.rule.engagements == 0 and assist.shared_engagements == 1 and assist.wrong_takeovers == 0
    start = tcp[0]
    # It moved: to the shared keyframe, tool down, and no further.
    assert np.linalg.norm(tcp[-1] - start) > 0.15
    assert np.linalg.norm(tcp[-1] - shared) < 0.03
    assert SceneState.from_env(env.unwrapped).tool_down
    # Never toward a goal that neither probable task has: each task's next goal after the shared
    # keyframe (the port tray, the probe holder) is no nearer than from the shared keyframe, and
    # the arm never strays from the straight way to the shared keyframe by more than 3 cm.
    for name in ("post_in", "grasp_sensor"):
        goal = np.array(plans[name][1].position_world_m)
        assert np.linalg.norm(tcp - goal, axis=1).min() > np.linalg.norm(np.array(shared) - goal) - 0.03
    line = (np.array(shared) - start) / np.linalg.norm(np.array(shared) - start)
    offsets = (tcp - start) - np.outer((tcp - start) @ line, line)
    assert np.linalg.norm(offsets, axis=1).max() < 0.03
    env.close()


@pytest.mark.integration
def test_tasks_that_share_no_motion_leave_the_arm_to_the_operator(kinematics):
    # radiation_survey's plan from the post-in scene (a ring round the canister on the port tray)
    # starts nowhere near post_in's: nothing in common, the other tasks improbable.
    assist, _, tcp, env = run_scripted(
        kinematics, "post_in", lambda step: posterior(post_in=0.45, radiation_survey=0.45), steps=300
    )
    assert assist.engagements == 0
    assert np.linalg.norm(tcp - tcp[0], axis=1).max() < 0.01
    env.close()
    # One probable task, not yet sure enough for the rule: a single task is the rule's to commit to.
    assist, _, tcp, env = run_scripted(kinematics, "post_in", lambda step: posterior(post_in=0.85), steps=300)
    assert assist.engagements == 0
    assert np.linalg.norm(tcp - tcp[0], axis=1).max() < 0.01
    env.close()


@pytest.mark.integration
def test_no_jump_at_shared_engage_commit_release_and_override(kinematics):
    unsure = posterior(post_in=0.45, grasp_sensor=0.45)
    sure = posterior(post_in=0.99)

    # Engage on the shared motion, then the rule commits to post_in mid-motion (a handover).
    assist, desired, _, env = run_scripted(
        kinematics, "post_in", lambda step: unsure if step < 150 else sure, steps=400
    )
    assert assist.shared_engagements == 1 and assist.rule.engagements == 1
    steps = np.linalg.norm(np.diff(desired, axis=0), axis=1)
    assert steps.max() < 0.006, steps.max()
    env.close()

    # Engage, then the operator pushes back against the shared motion: an override.
    def pushing_back(core, assist, step):
        action = REST.copy()
        if step >= 120:
            heading = assist.completer.heading_world_m(core)
            if np.linalg.norm(heading) > 1e-6:
                action[:3] = -0.2 * heading / np.linalg.norm(heading)
            else:
                action[:3] = (0.0, 0.0, 0.2)
        return action

    assist, desired, _, env = run_scripted(kinematics, "post_in", lambda step: unsure, steps=300, driver=pushing_back)
    assert assist.shared_overrides == 1 and assist.shared is None
    steps = np.linalg.norm(np.diff(desired, axis=0), axis=1)
    # The hand's own 0.1 m/s moves the target 1 mm per step; the override adds no jump.
    assert steps.max() < 0.006, steps.max()
    env.close()

    # Engage, then the belief falls apart while the operator moves gently on: a release.
    def moving_on(core, assist, step):
        action = REST.copy()
        if step >= 120:
            action[:3] = (0.05, 0.0, 0.0)
        return action

    assist, desired, _, env = run_scripted(
        kinematics,
        "post_in",
        lambda step: unsure if step < 150 else posterior(post_in=0.3, radiation_survey=0.6),
        steps=300,
        driver=moving_on,
    )
    assert assist.shared_engagements == 1 and assist.shared is None and assist.shared_overrides == 0
    steps = np.linalg.norm(np.diff(desired, axis=0), axis=1)
    assert steps.max() < 0.006, steps.max()
    env.close()


@pytest.mark.integration
def test_a_shared_motion_the_operator_does_not_share_is_a_wrong_takeover_and_is_overridden(kinematics):
    # The operator surveys the grid; the recogniser is torn between radiation_survey and
    # return_sensor, whose plans from here both carry the probe to the front via first: the grid
    # survey's does not go there.
    result = run_episode(
        task="grid_survey",
        persona=NAMED_PERSONAS["steady"],
        condition="belief",
        seed=0,
        kinematics=kinematics,
        intent=Scripted(lambda step: posterior(radiation_survey=0.45, return_sensor=0.45)),
        arbiter_params=RULE,
    )
    assert result.wrong_takeovers >= 1 and result.overrides >= 1
    assert math.isnan(result.takeover_latency_s)
    assert result.success

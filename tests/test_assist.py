"""The slave-side assist channel: blending, handover without jumps, validation, a real grasp."""

import numpy as np
import pytest
from helpers import operator_action

from glovebox_env import AssistCommand, InvalidActionError
from glovebox_env.sim.spatial import quat_error_world

TOOL_DOWN = np.array([0.0, 1.0, 0.0, 0.0])


def _drive(env, command, steps, action=None):
    env.unwrapped.set_assist(command)
    for _ in range(steps):
        observation, _, _, _, info = env.step(operator_action() if action is None else action)
    return observation, info


def test_assist_pose_target_moves_the_tcp_and_weight_blends(env):
    start = env.reset(seed=0)[0]["ee_pose"]
    target = start[:3] + np.array([0.05, 0.05, -0.05])
    observation, info = _drive(env, AssistCommand(blend_weight=1.0, target_position_world_m=target), 200)
    np.testing.assert_allclose(observation["ee_pose"][:3], target, atol=2e-3)
    assert info["assist_weight"] == 1.0
    observation, _ = _drive(env, AssistCommand(blend_weight=0.5, target_position_world_m=target), 100)
    operator_target = env.unwrapped.teleop.master.target_position_world_m
    assert np.linalg.norm(operator_target - target) > 0.05
    np.testing.assert_allclose(observation["ee_target_pose"][:3], 0.5 * (operator_target + target), atol=1e-4)


def test_release_reanchors_the_master_with_no_jump_and_the_operator_resumes(env):
    env.reset(seed=0)
    start = env.step(operator_action())[0]["ee_pose"][:3]
    observation, _ = _drive(env, AssistCommand(blend_weight=1.0, twist_world=np.array([0.1, 0, 0, 0, 0, 0.3])), 50)
    held = observation["ee_target_pose"].copy()
    assert held[0] > start[0] + 0.04
    observation, info = _drive(env, None, 1)
    assert info["assist_weight"] == 0.0
    assert np.linalg.norm(observation["ee_target_pose"][:3] - held[:3]) < 1e-3
    observation, _ = _drive(env, None, 20, operator_action(velocity_m_s=(0.0, 0.1, 0.0)))
    assert observation["ee_target_pose"][1] - held[1] == pytest.approx(0.02, abs=2e-3)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"blend_weight": 1.5}, "blend_weight"),
        ({"blend_weight": float("nan")}, "blend_weight"),
        ({"blend_weight": 1.0, "target_position_world_m": [0.1, np.nan, 0.2]}, "NaN or inf"),
        ({"blend_weight": 1.0, "target_position_world_m": [0.1, 0.2]}, r"shape \(3,\)"),
        ({"blend_weight": 1.0, "target_quat_world": [1.0, 1.0, 0.0, 0.0]}, "unit quaternion"),
        ({"blend_weight": 1.0, "target_position_world_m": [0, 0, 0.3], "twist_world": np.zeros(6)}, "not both"),
        ({"blend_weight": 1.0, "gripper_closure": 2.0}, "gripper_closure"),
    ],
)
def test_bad_assist_commands_are_rejected(kwargs, message):
    with pytest.raises(InvalidActionError, match=message):
        AssistCommand(**kwargs)


def test_fields_an_assist_leaves_out_stay_with_the_operator(env):
    start = env.reset(seed=0)[0]
    # Gripper only: the arm keeps following the handle while the assist closes the gripper.
    _drive(env, AssistCommand(blend_weight=1.0, gripper_closure=1.0), 20, operator_action(velocity_m_s=(0.1, 0, 0)))
    observation, _ = _drive(env, AssistCommand(blend_weight=1.0, gripper_closure=1.0), 60)
    assert observation["ee_target_pose"][0] - start["ee_target_pose"][0] == pytest.approx(0.02, abs=2e-3)
    assert observation["joint_state"][7] < 0.005, "the assist closed the gripper"
    # Position only: the orientation follows the operator's handle rotation.
    target = observation["ee_pose"][:3] + np.array([0.0, 0.03, 0.0])
    before = observation["ee_target_pose"][3:]
    observation, _ = _drive(
        env,
        AssistCommand(blend_weight=1.0, target_position_world_m=target),
        30,
        operator_action(rate_rad_s=(0.0, 0.0, 0.5)),
    )
    np.testing.assert_allclose(observation["ee_target_pose"][:3], target, atol=1e-6)
    turned = np.linalg.norm(quat_error_world(observation["ee_target_pose"][3:], before))
    assert turned == pytest.approx(0.15, abs=0.02)


def test_set_assist_rejects_other_types(env):
    env.reset(seed=0)
    with pytest.raises(TypeError, match="AssistCommand"):
        env.unwrapped.set_assist({"blend_weight": 1.0})


def test_grasped_canister_weight_shows_in_the_wrist_wrench_and_the_joint_efforts(env):
    env.reset(seed=0)
    core = env.unwrapped

    def go(position, closure, steps):
        return _drive(
            env,
            AssistCommand(
                blend_weight=1.0,
                target_position_world_m=np.array(position),
                target_quat_world=TOOL_DOWN,
                gripper_closure=closure,
            ),
            steps,
        )

    go((0.45, 0.0, 0.40), 0.0, 200)
    empty, _ = go((0.50, 0.0, 0.40), 0.0, 100)
    empty_effort = empty["joint_state"][16:23].copy()
    go((0.50, 0.0, 0.32), 0.0, 100)
    go((0.50, 0.0, 0.32), 1.0, 60)
    loaded, _ = go((0.50, 0.0, 0.40), 1.0, 150)
    canister = core.physics.data.body("canister")
    assert canister.xpos[2] > 0.25, "the canister was lifted off the tray"
    weight_n = 9.81 * core.physics.model.body_subtreemass[canister.id]
    wrist_world = core.physics.wrist_wrench_world()
    assert wrist_world[2] == pytest.approx(-weight_n, rel=0.1), "the payload hangs on the wrist"
    assert np.max(np.abs(loaded["joint_state"][16:23] - empty_effort)) > 1.0, "the joints carry it"
    assert loaded["joint_state"][7] < 0.04, "the fingers closed on the canister"

"""The assist's Pinocchio model agrees with MuJoCo, and its Jacobian with finite differences."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from agents.kinematics import ArmKinematics
from glovebox_env.physics import GEN3_JOINT_SPEED_LIMIT_RAD_S, GloveboxPhysics


@pytest.fixture(scope="module")
def arm():
    physics = GloveboxPhysics()
    return physics, ArmKinematics(physics)


def _random_configurations(physics, count, seed):
    rng = np.random.default_rng(seed)
    low = np.where(np.isfinite(physics.arm_lower_rad), physics.arm_lower_rad, -np.pi)
    high = np.where(np.isfinite(physics.arm_upper_rad), physics.arm_upper_rad, np.pi)
    return rng.uniform(low, high, size=(count, 7))


def test_pinocchio_and_mujoco_agree_on_the_tcp_pose(arm):
    physics, kinematics = arm
    for q in _random_configurations(physics, 50, seed=0):
        physics.set_arm_qpos(q)
        physics.forward()
        state = kinematics.tcp(q)
        np.testing.assert_allclose(state.position_world_m, physics.tcp_position_world_m(), atol=1e-6)
        rotation = np.empty(9)
        mujoco.mju_quat2Mat(rotation, physics.tcp_quat_world())
        angle_error = np.linalg.norm(pin.log3(state.rotation_world.T @ rotation.reshape(3, 3)))
        assert angle_error < 1e-6


def test_the_jacobian_matches_finite_differences_and_mujoco(arm):
    physics, kinematics = arm
    step = 1e-6
    for q in _random_configurations(physics, 10, seed=1):
        state = kinematics.tcp(q)
        numeric = np.empty((6, 7))
        for joint in range(7):
            dq = np.zeros(7)
            dq[joint] = step
            plus, minus = kinematics.tcp(q + dq), kinematics.tcp(q - dq)
            numeric[:3, joint] = (plus.position_world_m - minus.position_world_m) / (2 * step)
            # World-frame angular velocity: log of the relative rotation, expressed in world.
            numeric[3:, joint] = pin.log3(plus.rotation_world @ minus.rotation_world.T) / (2 * step)
        np.testing.assert_allclose(state.jacobian_world, numeric, atol=1e-6)
        physics.set_arm_qpos(q)
        physics.forward()
        np.testing.assert_allclose(state.jacobian_world, physics.tcp_jacobian(), atol=1e-9)


def test_limits_come_from_the_same_model(arm):
    physics, kinematics = arm
    np.testing.assert_array_equal(kinematics.lower_rad, physics.arm_lower_rad)
    np.testing.assert_array_equal(kinematics.upper_rad, physics.arm_upper_rad)
    np.testing.assert_array_equal(kinematics.speed_limit_rad_s, GEN3_JOINT_SPEED_LIMIT_RAD_S)
    # The arm's mass is the compiled model's (links plus the gripper payload).
    names = [f"{n}_link" for n in ("shoulder", "half_arm_1", "half_arm_2", "forearm")]
    names += [
        "spherical_wrist_1_link",
        "spherical_wrist_2_link",
        "bracelet_link",
        "gripper_base",
        "left_finger",
        "right_finger",
    ]
    mass = sum(physics.model.body(name).mass[0] for name in names)
    assert sum(inertia.mass for inertia in kinematics.model.inertias) == pytest.approx(mass)


def test_bad_configurations_are_refused(arm):
    _, kinematics = arm
    with pytest.raises(ValueError, match="7 finite angles"):
        kinematics.tcp(np.zeros(6))
    with pytest.raises(ValueError, match="7 finite angles"):
        kinematics.tcp(np.array([0, 0, np.nan, 0, 0, 0, 0.0]))

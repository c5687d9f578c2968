"""The assist's Pinocchio model agrees with MuJoCo, and its Jacobian with finite differences."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from agents.autocomplete.kinematics import ArmKinematics
from glovebox_env.sim.physics import GEN3_JOINT_SPEED_LIMIT_RAD_S, GloveboxPhysics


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


def _ik(arm):
    from agents.autocomplete.differential_ik import DifferentialIK

    _, kinematics = arm
    return DifferentialIK(kinematics)


def test_ik_reaches_poses_the_arm_can_take(arm):
    _, kinematics = arm
    ik = _ik(arm)
    rng = np.random.default_rng(3)
    home = ik.posture_rad
    for _ in range(8):
        # Within the joint ranges (with the IK's margin): poses the arm can take.
        goal_q = np.clip(
            home + rng.uniform(-0.5, 0.5, size=7), kinematics.lower_rad + 0.05, kinematics.upper_rad - 0.05
        )
        goal = kinematics.tcp(goal_q)
        q, reached = ik.solve(
            home, target_position_world_m=goal.position_world_m, target_rotation_world=goal.rotation_world
        )
        assert reached
        state = kinematics.tcp(q)
        assert np.linalg.norm(state.position_world_m - goal.position_world_m) <= 1e-4
        assert np.linalg.norm(pin.log3(goal.rotation_world @ state.rotation_world.T)) <= 1e-3


def test_ik_steps_respect_speed_and_position_limits(arm):
    _, kinematics = arm
    ik = _ik(arm)
    q = ik.posture_rad.copy()
    far = kinematics.tcp(ik.posture_rad + np.array([1.5, -1.2, 0.8, -0.6, -1.5, 1.2, 2.0]))
    limit = kinematics.speed_limit_rad_s * ik.params.speed_fraction
    for _ in range(300):
        q, speed = ik.step(
            q, target_position_world_m=far.position_world_m, target_rotation_world=far.rotation_world, dt_s=0.01
        )
        assert np.all(np.abs(speed) <= limit + 1e-9)
        assert np.all(q >= kinematics.lower_rad) and np.all(q <= kinematics.upper_rad)
    # The target asks joint_4 for -2.87 rad, past its -2.58 limit: it stops at the margin.
    margin = ik.params.limit_margin_rad
    assert margin - 1e-9 <= q[3] - kinematics.lower_rad[3] <= margin + 0.02


def test_the_posture_task_stays_out_of_the_tcp_motion(arm):
    _, kinematics = arm
    ik = _ik(arm)
    q = ik.posture_rad + np.array([0.3, -0.2, 0.2, 0.3, -0.3, 0.2, 0.1])
    here = kinematics.tcp(q)
    next_q, speed = ik.step(
        q, target_position_world_m=here.position_world_m, target_rotation_world=here.rotation_world, dt_s=0.01
    )
    assert np.linalg.norm(speed) > 0.05  # the posture pull moves the joints ...
    moved = kinematics.tcp(next_q)
    assert np.linalg.norm(moved.position_world_m - here.position_world_m) < 1e-6  # ... not the TCP

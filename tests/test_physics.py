"""Physics read-outs: the 24 channels, wrist wrench tare, efforts against external loads."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import glovebox_env  # noqa: F401
from glovebox_env.sim.physics import JOINT_STATE_CHANNELS, RECORDED_JOINT_NAMES, GloveboxPhysics, glovebox_model_path


@pytest.fixture
def physics():
    physics = GloveboxPhysics()
    physics.reset_to_home()
    physics.forward()
    return physics


def _settle(physics, seconds=0.5):
    physics.step(int(seconds / physics.model.opt.timestep))


def test_channel_layout_is_eight_joints_times_three_quantities():
    assert len(JOINT_STATE_CHANNELS) == 24
    assert RECORDED_JOINT_NAMES[-1] == "gripper"
    assert JOINT_STATE_CHANNELS[0] == "joint_1_position"
    assert JOINT_STATE_CHANNELS[8] == "joint_1_velocity"
    assert JOINT_STATE_CHANNELS[23] == "gripper_effort"


def test_arm_at_rest_reads_zero_wrist_wrench_and_carries_its_gravity_load(physics):
    _settle(physics)
    np.testing.assert_allclose(physics.wrist_wrench(), np.zeros(6), atol=1e-3)
    state = physics.joint_state()
    np.testing.assert_allclose(state[8:16], 0.0, atol=1e-3)
    # Joint 2 holds the outstretched arm against gravity (a sizeable torque).
    assert abs(state[17]) > 5.0


def test_external_force_on_the_gripper_appears_at_the_wrist_and_in_the_efforts(physics):
    _settle(physics)
    before = physics.joint_state()[16:23]
    force = np.array([3.0, -2.0, -6.0])
    body = physics.gripper_body
    physics.data.xfrc_applied[body, :3] = force
    _settle(physics, 1.0)
    physics.forward()
    np.testing.assert_allclose(physics.wrist_wrench_world()[:3], force, atol=0.1)
    # At rest the joint efforts balance gravity and the load: effort = gravity - J^T F.
    jacp = np.zeros((3, physics.model.nv))
    mujoco.mj_jacBodyCom(physics.model, physics.data, jacp, None, body)
    effort = physics.joint_state()[16:23]
    expected = physics.data.qfrc_bias[:7] - jacp[:, :7].T @ force
    np.testing.assert_allclose(effort, expected, atol=0.15)
    assert np.max(np.abs(effort - before)) > 1.0


def test_tcp_pose_and_jacobian_agree_with_finite_differences(physics):
    q = physics.arm_qpos()
    jacobian = physics.tcp_jacobian()
    epsilon = 1e-6
    for joint in range(7):
        physics.data.qpos[:7] = q
        physics.data.qpos[joint] += epsilon
        mujoco.mj_kinematics(physics.model, physics.data)
        plus = physics.tcp_position_world_m()
        physics.data.qpos[joint] -= 2 * epsilon
        mujoco.mj_kinematics(physics.model, physics.data)
        minus = physics.tcp_position_world_m()
        np.testing.assert_allclose((plus - minus) / (2 * epsilon), jacobian[:3, joint], atol=1e-6)


def test_arm_joint_inertia_is_the_effective_inertia_from_the_mass_matrix(physics):
    full = np.zeros((physics.model.nv, physics.model.nv))
    mujoco.mj_fullM(physics.model, physics.data, full)
    expected = 1.0 / np.diag(np.linalg.inv(full))[:7]
    np.testing.assert_allclose(physics.arm_joint_inertia(), expected, rtol=1e-9)
    assert np.all(physics.arm_joint_inertia() <= np.diag(full)[:7] + 1e-12)
    assert np.all(physics.arm_joint_inertia() >= 0.05)  # armature included


def test_each_physics_gets_its_own_model_from_one_parse(monkeypatch, tmp_path):
    source = glovebox_model_path().read_text()
    path = tmp_path / "glovebox.xml"
    # The MJCF includes its sibling files by relative path: keep them reachable.
    for sibling in glovebox_model_path().parent.iterdir():
        (tmp_path / sibling.name).write_bytes(sibling.read_bytes())
    path.write_text(source)
    parses = []
    original = mujoco.MjModel.from_xml_path

    def counting(filename, *args, **kwargs):
        parses.append(filename)
        return original(filename, *args, **kwargs)

    monkeypatch.setattr(mujoco.MjModel, "from_xml_path", counting)
    first = GloveboxPhysics(model_path=path)
    fast = GloveboxPhysics(model_path=path, timestep_s=0.002, sleep_resting_bodies=True)
    again = GloveboxPhysics(model_path=path)
    assert parses == [str(path)]
    # Options set on one copy stay there.
    assert first.model.opt.timestep == again.model.opt.timestep == 0.0005
    assert fast.model.opt.timestep == 0.002
    assert fast.model.opt.enableflags & mujoco.mjtEnableBit.mjENBL_SLEEP
    assert not again.model.opt.enableflags & mujoco.mjtEnableBit.mjENBL_SLEEP
    # A changed file is parsed again.
    path.write_text(source.replace('timestep="0.0005"', 'timestep="0.001"'))
    changed = GloveboxPhysics(model_path=path)
    assert len(parses) == 2
    assert changed.model.opt.timestep == 0.001


def test_the_haptic_loop_leaves_the_read_outs_the_physics_computes():
    env = gym.make("Glovebox-v0", task="grasp_sensor")
    observation, _ = env.reset(seed=2)
    core = env.unwrapped
    physics = core.physics
    rng = np.random.default_rng(2)
    for _ in range(40):
        action = rng.uniform(-1.0, 1.0, 9)
        action[8] = 1.0
        observation, _, _, _, info = env.step(action)
        # The compiled loop's read-outs, against the same read-outs recomputed here from MjData.
        np.testing.assert_array_equal(observation["joint_state"], physics.joint_state())
        np.testing.assert_array_equal(observation["ee_pose"], physics.ee_pose())
        np.testing.assert_array_equal(observation["wrist_wrench"], physics.wrist_wrench())
        np.testing.assert_array_equal(info["joint_limit_margin_rad"], physics.joint_limit_margin_rad())
        data = physics.data
        np.testing.assert_array_equal(observation["joint_state"][:7], data.qpos[:7])
        np.testing.assert_array_equal(observation["joint_state"][8:15], data.qvel[:7])
        np.testing.assert_array_equal(observation["ee_pose"][:3], physics.tcp_position_world_m())
    # Observations are the caller's: the next step does not change them.
    kept = observation["joint_state"].copy()
    env.step(np.zeros(9))
    np.testing.assert_array_equal(observation["joint_state"], kept)
    env.close()

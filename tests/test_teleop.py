"""Haptic teleoperation through Glovebox-v0: clutch, feedback on the handle, limits, delay."""

import gymnasium as gym
import numpy as np
import pytest
from helpers import operator_action

from glovebox_env import ConfigurationError, IndexingMode, MasterParams
from glovebox_env.sim.spatial import quat_error_world

#: On clutch release with the hand holding still the commanded target moves by at most this in
#: the next env step: only the hand's compliance answers the feedback that comes back on.
RELEASE_TOLERANCE_M = 1e-3
RELEASE_TOLERANCE_RAD = 5e-3


def _settle(env, steps=30):
    for _ in range(steps):
        observation, *_ = env.step(operator_action())
    return observation


@pytest.mark.parametrize("mode", [IndexingMode.ALL, IndexingMode.TRANS, IndexingMode.ROT])
def test_target_holds_while_clutched_and_resumes_without_a_jump(mode):
    # Feedback stays on while indexing here, so the release step shows only the re-anchoring;
    # with inhibition the returning force moves the compliant hand over its time constant.
    params = MasterParams(indexing_mode=mode, inhibit_feedback_while_indexing=False)
    env = gym.make("Glovebox-v0", master_params=params)
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    for _ in range(40):  # fast enough that the arm trails the master's target
        observation, *_ = env.step(operator_action(velocity_m_s=(0.4, 0.2, 0.0), rate_rad_s=(0.0, 0.0, 1.0)))
    frozen = observation["ee_target_pose"]
    for _ in range(150):  # clutch at once, and wave the handle about with it held
        observation, _, _, _, info = env.step(
            operator_action(
                velocity_m_s=tuple(rng.uniform(-0.3, 0.3, 3)), rate_rad_s=tuple(rng.uniform(-1, 1, 3)), clutch=True
            )
        )
        assert info["clutch_engaged"] and info["master_state"] == "indexing"
        position_held = np.array_equal(observation["ee_target_pose"][:3], frozen[:3])
        rotation_held = np.array_equal(observation["ee_target_pose"][3:], frozen[3:])
        assert position_held is mode.indexes_translation
        assert rotation_held is mode.indexes_rotation
    observation = _settle(env, 1)
    held = observation["ee_target_pose"] if not mode.indexes_translation else frozen
    after = observation["ee_target_pose"]
    if mode.indexes_translation:
        assert np.linalg.norm(after[:3] - held[:3]) < RELEASE_TOLERANCE_M
    if mode.indexes_rotation:
        assert np.linalg.norm(quat_error_world(after[3:], frozen[3:])) < RELEASE_TOLERANCE_RAD
    assert info["clutch_count"] == 1
    env.close()


def test_clutch_does_nothing_in_mode_none():
    env = gym.make("Glovebox-v0", master_params=MasterParams(indexing_mode=IndexingMode.NONE))
    env.reset(seed=0)
    start = env.step(operator_action())[0]["ee_target_pose"]
    for _ in range(20):
        observation, _, _, _, info = env.step(operator_action(velocity_m_s=(0.1, 0.0, 0.0), clutch=True))
    assert not info["clutch_engaged"] and info["clutch_count"] == 0
    assert observation["ee_target_pose"][0] > start[0] + 0.015


def test_repeated_reindexing_at_the_edge_keeps_the_target_reachable_and_is_felt():
    env = gym.make("Glovebox-v0")
    env.reset(seed=0)
    core = env.unwrapped
    pushes_felt = 0
    for _ in range(12):
        for _ in range(40):  # stroke to the left
            observation, _, _, _, info = env.step(operator_action(velocity_m_s=(-0.45, 0.0, 0.0)))
            assert core.workspace.contains(observation["ee_target_pose"][:3])
            if info["workspace_clamped"]:
                pushes_felt += observation["feedback_wrench"][0] > 1.0  # pushed back to the right
        for _ in range(40):  # clutch, bring the hand back
            env.step(operator_action(velocity_m_s=(0.45, 0.0, 0.0), clutch=True))
    assert observation["ee_target_pose"][0] == pytest.approx(core.workspace.box_low[0], abs=1e-6) or (
        np.linalg.norm(observation["ee_target_pose"][:3] - core.workspace.reach_center)
        == pytest.approx(core.workspace.reach_radius_m, abs=1e-6)
    )
    assert pushes_felt > 10
    env.close()


def test_contact_force_is_rendered_and_moves_the_handle_against_the_push():
    env = gym.make("Glovebox-v0")
    env.reset(seed=0)
    core = env.unwrapped
    for _ in range(250):  # press the gripper down onto the floor, re-indexing as needed
        observation, _, _, _, _info = env.step(operator_action(velocity_m_s=(0.0, 0.0, -0.3)))
        if observation["master_pose"][2] < -0.18:
            for _ in range(50):
                env.step(operator_action(velocity_m_s=(0.0, 0.0, 0.3), clutch=True))
    wrist_world = core.physics.wrist_wrench_world()
    assert wrist_world[2] > 5.0, "the floor pushes the gripper up"
    assert observation["feedback_wrench"][2] > 1.0, "the operator feels it upwards"
    handle = core.teleop.handle
    assert handle.handle_position_m[2] - handle.hand_position_m[2] > 1e-3, "the force moves the handle"
    assert np.linalg.norm(observation["feedback_wrench"][:3]) <= MasterParams().peak_force_n + 1e-9
    env.close()


def test_deadman_release_holds_the_arm_and_renders_nothing():
    env = gym.make("Glovebox-v0")
    env.reset(seed=0)
    for _ in range(20):
        observation, *_ = env.step(operator_action(velocity_m_s=(0.4, 0.0, 0.0)))
    frozen = observation["ee_target_pose"]
    for _ in range(30):
        observation, _, _, _, info = env.step(operator_action(velocity_m_s=(0.2, 0.1, 0.1), deadman=False))
        assert info["master_state"] == "released" and observation["deadman"][0] == 0
        np.testing.assert_array_equal(observation["ee_target_pose"], frozen)
        np.testing.assert_array_equal(observation["feedback_wrench"], np.zeros(6))
    observation = _settle(env, 1)
    assert np.linalg.norm(observation["ee_target_pose"][:3] - frozen[:3]) < RELEASE_TOLERANCE_M
    env.close()


def test_lagging_arm_is_felt_as_resistance():
    env = gym.make("Glovebox-v0", master_params=MasterParams(motion_scale=3.0))
    env.reset(seed=0)
    for _ in range(15):  # 3 x 0.5 m/s asks 1.5 m/s of a TCP limited to 0.5 m/s
        observation, *_ = env.step(operator_action(velocity_m_s=(0.5, 0.0, 0.0)))
    master_target = env.unwrapped.teleop.master.target_position_world_m
    assert master_target[0] - observation["ee_pose"][0] > 0.05
    assert observation["feedback_wrench"][0] < -3.0, "the handle is pulled back towards the arm"
    env.close()


def test_command_delay_holds_the_slave_back_by_the_stated_time():
    def first_moving_step(delay_s):
        env = gym.make("Glovebox-v0", master_params=MasterParams(command_delay_s=delay_s))
        start = env.reset(seed=0)[0]["ee_target_pose"][:3]
        for step in range(1, 10):
            target = env.step(operator_action(velocity_m_s=(0.3, 0.0, 0.0)))[0]["ee_target_pose"][:3]
            if np.linalg.norm(target - start) > 1e-9:
                env.close()
                return step
        raise AssertionError("the target never moved")

    assert first_moving_step(0.0) == 1
    assert first_moving_step(0.02) == 3  # 20 ms = two 10 ms env steps of pure delay
    with pytest.raises(ConfigurationError, match="whole number of haptic periods"):
        gym.make("Glovebox-v0", master_params=MasterParams(command_delay_s=0.003))


def test_handle_stays_in_the_device_workspace_and_rotation_range():
    env = gym.make("Glovebox-v0")
    env.reset(seed=0)
    params = MasterParams()
    for _ in range(200):
        observation, *_ = env.step(operator_action(velocity_m_s=(0.5, -0.5, 0.5), rate_rad_s=(1.5, 1.5, -1.5)))
        assert np.all(np.abs(observation["master_pose"][:3]) <= params.workspace_half_extent_m + 1e-12)
        angle = 2.0 * np.arccos(min(1.0, abs(observation["master_pose"][3])))
        assert angle <= params.rotation_range_rad + 1e-9
    env.close()


def test_handle_motion_maps_to_the_tcp_with_the_motion_scale():
    for scale in (1.0, 2.0):
        env = gym.make("Glovebox-v0", master_params=MasterParams(motion_scale=scale))
        start = env.reset(seed=0)[0]
        for _ in range(20):
            env.step(operator_action(velocity_m_s=(0.2, 0.0, 0.0)))
        observation = _settle(env, 100)
        handle_moved = observation["master_pose"][0] - start["master_pose"][0]
        tcp_moved = observation["ee_pose"][0] - start["ee_pose"][0]
        assert handle_moved == pytest.approx(0.04, abs=1e-3)
        assert tcp_moved == pytest.approx(scale * handle_moved, abs=2e-3)
        env.close()


def test_joint_speeds_stay_within_the_gen3_limits_under_aggressive_input():
    from glovebox_env.sim.physics import GEN3_JOINT_SPEED_LIMIT_RAD_S

    env = gym.make("Glovebox-v0", master_params=MasterParams(motion_scale=3.0))
    env.reset(seed=5)
    rng = np.random.default_rng(5)
    peak = np.zeros(7)
    for step in range(600):
        if step % 25 == 0:
            velocity = tuple(rng.choice([-0.5, 0.5], size=3))
            rate = tuple(rng.choice([-1.5, 1.5], size=3))
        observation, *_ = env.step(operator_action(velocity_m_s=velocity, rate_rad_s=rate, clutch=step % 50 > 40))
        peak = np.maximum(peak, np.abs(observation["joint_state"][8:15]))
    # The commanded motion respects the limits; the arm's dynamics overshoot them by a few percent
    # before the overspeed brake pulls a joint back.
    assert np.all(peak <= 1.15 * GEN3_JOINT_SPEED_LIMIT_RAD_S), peak / GEN3_JOINT_SPEED_LIMIT_RAD_S
    assert np.max(peak / GEN3_JOINT_SPEED_LIMIT_RAD_S) > 0.3, "the test drove the arm hard"
    env.close()


def test_the_state_handed_back_to_the_ticks_is_what_the_components_hold():
    # The loop passes the ticks' last result straight back in; it must equal the state read
    # afresh from the components, through clutching, dead-man releases, assists and re-anchoring.
    from glovebox_env.haptics.assist_channel import AssistCommand

    env = gym.make("Glovebox-v0", task="post_in", master_params=MasterParams(command_delay_s=0.004))
    env.reset(seed=5)
    core = env.unwrapped
    loop = core.teleop
    rng = np.random.default_rng(5)
    for step in range(120):
        if step == 60:
            core.set_assist(AssistCommand(blend_weight=0.5, twist_world=np.r_[0.02, 0.0, 0.0, 0.0, 0.0, 0.0]))
        if step == 80:
            core.set_assist(None)
            core.reanchor_operator()
        action = rng.uniform(-1.0, 1.0, 9)
        action[6] = 1.0 if 20 <= step < 30 else -1.0
        action[8] = -1.0 if 40 <= step < 45 else 1.0
        env.step(action)
        assert loop._last_tick_state is not None
        assert loop._tick_state() == loop._last_tick_state
    env.close()

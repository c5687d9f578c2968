"""The master's state machine: clutch invariants in every indexing mode, dead-man, clamping."""

import numpy as np
import pytest

from glovebox_env import IndexingMode, MasterParams
from glovebox_env.haptics.master_device import MasterDevice, MasterState
from glovebox_env.haptics.workspace import SlaveWorkspace
from glovebox_env.sim.spatial import quat_error_world, quat_from_rotvec

WORKSPACE = SlaveWorkspace(
    box_center_world_m=np.array([0.0, 0.0, 0.5]),
    box_half_extent_m=np.array([0.6, 0.4, 0.4]),
    reach_center_world_m=np.array([0.0, 0.2, 0.3]),
    reach_radius_m=0.9,
)
START = np.array([0.0, -0.2, 0.4])
START_QUAT = np.array([0.0, 1.0, 0.0, 0.0])


def _device(mode=IndexingMode.ALL, **kwargs):
    device = MasterDevice(params=MasterParams(indexing_mode=mode, **kwargs), workspace=WORKSPACE)
    device.reset(
        handle_position_m=np.zeros(3),
        handle_quat=np.array([1.0, 0, 0, 0]),
        target_position_world_m=START,
        target_quat_world=START_QUAT,
    )
    return device


def _random_handle(rng):
    return rng.uniform(-0.2, 0.2, size=3), quat_from_rotvec(rng.uniform(-0.5, 0.5, size=3))


@pytest.mark.parametrize("mode", list(IndexingMode))
def test_clutch_freezes_exactly_the_indexed_components_whatever_the_master_does(mode):
    rng = np.random.default_rng(0)
    device = _device(mode)
    position, quat = _random_handle(rng)
    device.update(handle_position_m=position, handle_quat=quat, clutch_pressed=False, deadman_engaged=True)
    frozen_position = device.target_position_world_m
    frozen_quat = device.target_quat_world
    for _ in range(200):
        position, quat = _random_handle(rng)
        device.update(handle_position_m=position, handle_quat=quat, clutch_pressed=True, deadman_engaged=True)
        moved_position = not np.array_equal(device.target_position_world_m, frozen_position)
        moved_rotation = not np.array_equal(device.target_quat_world, frozen_quat)
        assert moved_position is not mode.indexes_translation
        assert moved_rotation is not mode.indexes_rotation
    assert device.clutch_count == (0 if mode is IndexingMode.NONE else 1)


@pytest.mark.parametrize("mode", list(IndexingMode))
def test_release_resumes_from_the_frozen_target_with_no_jump(mode):
    rng = np.random.default_rng(1)
    device = _device(mode)
    for _ in range(50):
        position, quat = _random_handle(rng)
        device.update(handle_position_m=position, handle_quat=quat, clutch_pressed=True, deadman_engaged=True)
    before_position = device.target_position_world_m
    before_quat = device.target_quat_world
    # Release with the handle where it is: the target must not move at all.
    device.update(handle_position_m=position, handle_quat=quat, clutch_pressed=False, deadman_engaged=True)
    np.testing.assert_allclose(device.target_position_world_m, before_position, atol=1e-12)
    assert np.linalg.norm(quat_error_world(device.target_quat_world, before_quat)) < 1e-9
    assert device.state is MasterState.COUPLED
    # ...and from there it follows the handle 1:1 (motion scale 1).
    step = np.array([0.01, -0.02, 0.005])
    device.update(handle_position_m=position + step, handle_quat=quat, clutch_pressed=False, deadman_engaged=True)
    np.testing.assert_allclose(np.subtract(device.target_position_world_m, before_position), step, atol=1e-12)


def test_repeated_reindexing_never_ratchets_the_target_out_of_the_workspace():
    device = _device(IndexingMode.ALL, motion_scale=2.0)
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    for _ in range(40):
        for x in np.linspace(0.0, 0.2, 21):  # stroke outwards
            device.update(
                handle_position_m=np.array([x, 0.0, 0.0]),
                handle_quat=identity,
                clutch_pressed=False,
                deadman_engaged=True,
            )
            assert WORKSPACE.contains(device.target_position_world_m)
        for x in np.linspace(0.2, 0.0, 21):  # clutch and come back
            device.update(
                handle_position_m=np.array([x, 0.0, 0.0]),
                handle_quat=identity,
                clutch_pressed=True,
                deadman_engaged=True,
            )
    assert device.target_position_world_m[0] == pytest.approx(WORKSPACE.box_high[0])
    # Still pushing outwards: the clamp holds the target and reports the excess as resistance.
    device.update(
        handle_position_m=np.array([0.1, 0.0, 0.0]), handle_quat=identity, clutch_pressed=False, deadman_engaged=True
    )
    assert device.workspace_clamped and device.workspace_excess_world_m[0] > 0.0
    assert WORKSPACE.contains(device.target_position_world_m)


def test_deadman_release_freezes_the_target_and_inhibits_feedback_until_reengaged():
    rng = np.random.default_rng(2)
    device = _device()
    frozen = device.target_position_world_m
    for _ in range(30):
        position, quat = _random_handle(rng)
        device.update(handle_position_m=position, handle_quat=quat, clutch_pressed=False, deadman_engaged=False)
        assert device.state is MasterState.RELEASED and device.feedback_inhibited
        np.testing.assert_array_equal(device.target_position_world_m, frozen)
    device.update(handle_position_m=position, handle_quat=quat, clutch_pressed=False, deadman_engaged=True)
    np.testing.assert_allclose(device.target_position_world_m, frozen, atol=1e-12)
    assert device.state is MasterState.COUPLED and not device.feedback_inhibited


def test_deadman_can_be_disabled():
    device = _device(deadman_enabled=False)
    device.update(
        handle_position_m=np.array([0.05, 0, 0]),
        handle_quat=np.array([1.0, 0, 0, 0]),
        clutch_pressed=False,
        deadman_engaged=False,
    )
    assert device.state is MasterState.COUPLED
    np.testing.assert_allclose(device.target_position_world_m, START + np.array([0.05, 0.0, 0.0]))


@pytest.mark.parametrize("inhibit", [True, False])
def test_feedback_inhibition_while_indexing_follows_the_parameter(inhibit):
    device = _device(inhibit_feedback_while_indexing=inhibit)
    device.update(
        handle_position_m=np.zeros(3), handle_quat=np.array([1.0, 0, 0, 0]), clutch_pressed=True, deadman_engaged=True
    )
    assert device.indexing and device.feedback_inhibited is inhibit

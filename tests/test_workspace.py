import numpy as np
import pytest

from glovebox_env.haptics.workspace import SlaveWorkspace


@pytest.fixture
def workspace():
    return SlaveWorkspace(
        box_center_world_m=np.array([0.0, 0.0, 0.5]),
        box_half_extent_m=np.array([0.6, 0.4, 0.4]),
        reach_center_world_m=np.array([0.0, 0.2, 0.3]),
        reach_radius_m=0.7,
    )


def test_points_inside_are_returned_unchanged(workspace):
    point = (0.1, 0.0, 0.4)
    assert workspace.clamp(point) == point


def test_clamped_points_lie_in_box_and_sphere_and_clamping_is_idempotent(workspace):
    rng = np.random.default_rng(0)
    for point in rng.uniform(-3.0, 3.0, size=(500, 3)):
        clamped = workspace.clamp(point)
        assert workspace.contains(clamped)
        np.testing.assert_allclose(workspace.clamp(clamped), clamped, atol=1e-12)


def test_sphere_centre_outside_box_is_rejected():
    with pytest.raises(ValueError, match="centre"):
        SlaveWorkspace(
            box_center_world_m=np.zeros(3),
            box_half_extent_m=np.ones(3) * 0.1,
            reach_center_world_m=np.array([1.0, 0.0, 0.0]),
            reach_radius_m=0.5,
        )

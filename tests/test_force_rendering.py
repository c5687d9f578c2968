"""Force rendering: terms, saturation at the device's peak and continuous limits, inhibition."""

import numpy as np
import pytest

from glovebox_env import FeedbackGains, MasterParams
from glovebox_env.haptics.force_rendering import FeedbackRenderer, MagnitudeLimiter

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
ORIGIN = np.zeros(3)


def _render(renderer, wrench, **overrides):
    arguments = dict(
        contact_wrench_world=np.asarray(wrench, float),
        workspace_excess_world_m=None,
        target_position_world_m=ORIGIN,
        target_quat_world=IDENTITY,
        tcp_position_world_m=ORIGIN,
        tcp_quat_world=IDENTITY,
        joint_limit_force_world_n=None,
        inhibited=False,
    )
    arguments.update(overrides)
    return renderer.render(**arguments)


def _renderer(**params):
    return FeedbackRenderer(params=MasterParams(**params), gains=FeedbackGains(), haptic_dt_s=0.002)


def test_small_contact_wrench_is_scaled_by_the_force_scale():
    renderer = _renderer(force_scale=0.5)
    output = _render(renderer, [2.0, -4.0, 6.0, 0.2, 0.0, -0.4])
    np.testing.assert_allclose(output, [1.0, -2.0, 3.0, 0.1, 0.0, -0.2])
    assert not renderer.saturated


def test_force_and_torque_saturate_at_the_peak_limits_keeping_direction():
    renderer = _renderer()
    output = _render(renderer, [300.0, 400.0, 0.0, 0.0, 60.0, 80.0])
    assert np.linalg.norm(output[:3]) == pytest.approx(35.0)
    assert np.linalg.norm(output[3:]) == pytest.approx(3.0)
    np.testing.assert_allclose(output[:3] / np.linalg.norm(output[:3]), [0.6, 0.8, 0.0])
    assert renderer.saturated


def test_sustained_load_falls_back_to_the_continuous_limit_and_recovers_when_cool():
    renderer = _renderer()
    for _ in range(5000):  # 10 s at 500 Hz pressing far beyond the limits
        output = _render(renderer, [1000.0, 0.0, 0.0, 0.0, 0.0, 100.0])
    assert np.linalg.norm(output[:3]) == pytest.approx(10.0)
    assert np.linalg.norm(output[3:]) == pytest.approx(1.0)
    for _ in range(10000):
        _render(renderer, [0.0] * 6)
    assert np.linalg.norm(_render(renderer, [1000.0, 0, 0, 0, 0, 0])[:3]) == pytest.approx(35.0)


def test_limiter_never_exceeds_the_peak():
    limiter = MagnitudeLimiter(peak=35.0, continuous=10.0, time_constant_s=2.0, dt_s=0.002)
    rng = np.random.default_rng(0)
    for _ in range(2000):
        capped, _ = limiter.apply(rng.normal(0, 40.0, 3))
        assert np.linalg.norm(capped) <= 35.0 + 1e-9


def test_inhibited_device_renders_nothing():
    renderer = _renderer()
    output = _render(renderer, [5.0, 5.0, 5.0, 1.0, 1.0, 1.0], inhibited=True)
    np.testing.assert_array_equal(output, np.zeros(6))


def test_resistance_terms_push_back_towards_the_reachable():
    gains = FeedbackGains()
    renderer = FeedbackRenderer(params=MasterParams(force_scale=0.5, motion_scale=2.0), gains=gains, haptic_dt_s=0.002)
    # Workspace clamp: 1 cm of slave excess along +x is 5 mm of master travel.
    output = _render(renderer, [0.0] * 6, workspace_excess_world_m=np.array([0.01, 0.0, 0.0]))
    assert output[0] == pytest.approx(-gains.workspace_stiffness_n_per_m * 0.005)
    # Tracking: the target 3 cm ahead of the TCP along +y pulls back by k * (3 cm - dead band).
    output = _render(renderer, [0.0] * 6, target_position_world_m=np.array([0.0, 0.03, 0.0]))
    assert output[1] == pytest.approx(-gains.tracking_stiffness_n_per_m * (0.03 - gains.tracking_deadband_m))
    # Inside the dead band nothing is rendered.
    output = _render(renderer, [0.0] * 6, target_position_world_m=np.array([0.0, 0.005, 0.0]))
    np.testing.assert_array_equal(output, np.zeros(6))
    # Joint-limit resistance is added as given.
    output = _render(renderer, [0.0] * 6, joint_limit_force_world_n=np.array([0.0, 0.0, 4.0]))
    np.testing.assert_allclose(output, [0, 0, 4.0, 0, 0, 0])


def test_joint_limit_resistance_pushes_the_tcp_the_way_that_frees_the_joint():
    from glovebox_env.haptics.force_rendering import JointLimitResistance
    from glovebox_env.sim.physics import GloveboxPhysics

    physics = GloveboxPhysics()
    physics.reset_to_home()
    physics.forward()
    gains = FeedbackGains()
    resistance = JointLimitResistance(
        gains=gains,
        lower_rad=physics.arm_lower_rad,
        upper_rad=physics.arm_upper_rad,
        limited=physics.arm_joint_limited,
    )
    jacobian = physics.tcp_jacobian()
    resistance.update_mapping(jacobian)
    q = physics.arm_qpos()
    assert resistance.force_world(q) is None  # home is clear of every margin
    q[3] = physics.arm_lower_rad[3] + 0.05  # joint 4 deep in its lower margin
    force = np.array(resistance.force_world(q))
    torque = gains.joint_limit_stiffness_nm_per_rad * (gains.joint_limit_margin_rad - 0.05)
    # Static duality: J^T F reproduces the resisting torque on joint 4 (least squares).
    assert (jacobian[:3].T @ force)[3] == pytest.approx(torque, rel=0.05)

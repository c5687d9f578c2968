import pytest

from glovebox_env import Clocks, ConfigurationError


def test_default_clocks_derive_substeps_dt_and_fps():
    clocks = Clocks()
    assert clocks.physics_steps_per_haptic_tick == 4
    assert clocks.haptic_ticks_per_control_step == 5
    assert clocks.physics_steps_per_control_step == 20
    assert clocks.dt == pytest.approx(0.01)
    assert clocks.haptic_dt_s == pytest.approx(0.002)
    assert clocks.render_fps == 100


def test_one_kilohertz_haptic_loop_is_accepted():
    clocks = Clocks(physics_timestep_s=0.0005, haptic_rate_hz=1000.0, control_rate_hz=100.0)
    assert clocks.physics_steps_per_haptic_tick == 2
    assert clocks.haptic_ticks_per_control_step == 10


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"physics_timestep_s": 0.0007}, "haptic period / physics timestep"),
        ({"haptic_rate_hz": 1000.0, "control_rate_hz": 300.0}, "haptic rate / control rate"),
        ({"haptic_rate_hz": 400.0}, "at least 500 Hz"),
        ({"control_rate_hz": 0.0}, "must be positive"),
    ],
)
def test_clocks_that_do_not_divide_are_rejected(kwargs, message):
    with pytest.raises(ConfigurationError, match=message):
        Clocks(**kwargs)

"""The three named clocks of the simulation and everything derived from them.

Physics integrates at ``physics_timestep_s``; the haptic loop (master device, force rendering,
slave Cartesian controller) runs at ``haptic_rate_hz``; the env (operator decisions, recorded
data, observations) steps at ``control_rate_hz``, the 100 Hz rate of the paper's data.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from glovebox_env.errors import ConfigurationError
from glovebox_env.validation import require_positive

_RATIO_TOLERANCE = 1e-9


def _whole_ratio(numerator: float, denominator: float, what: str) -> int:
    ratio = numerator / denominator
    whole = round(ratio)
    if whole < 1 or abs(ratio - whole) > _RATIO_TOLERANCE * max(1.0, ratio):
        raise ConfigurationError(f"{what} must be a whole multiple, got ratio {ratio:.6g}")
    return int(whole)


@dataclass(frozen=True)
class Clocks:
    """Physics, haptic and control clocks; checked to divide on construction.

    The derived values are computed once per instance (the env reads ``dt`` every step).

    Attributes:
        physics_timestep_s: MuJoCo integration step [s].
        haptic_rate_hz: master-device / force-rendering / slave-controller rate [Hz], >= 500.
        control_rate_hz: env step rate [Hz] (the recorded data rate).
    """

    physics_timestep_s: float = 0.0005
    haptic_rate_hz: float = 500.0
    control_rate_hz: float = 100.0

    def __post_init__(self) -> None:
        require_positive(self)
        if self.haptic_rate_hz < 500.0:
            raise ConfigurationError(
                f"haptic_rate_hz must be at least 500 Hz for stable force rendering, got {self.haptic_rate_hz}"
            )
        _whole_ratio(1.0 / self.haptic_rate_hz, self.physics_timestep_s, "haptic period / physics timestep")
        _whole_ratio(self.haptic_rate_hz, self.control_rate_hz, "haptic rate / control rate")

    @cached_property
    def physics_steps_per_haptic_tick(self) -> int:
        """MuJoCo steps per haptic tick."""
        return _whole_ratio(1.0 / self.haptic_rate_hz, self.physics_timestep_s, "haptic/physics")

    @cached_property
    def haptic_ticks_per_control_step(self) -> int:
        """Haptic ticks per env step."""
        return _whole_ratio(self.haptic_rate_hz, self.control_rate_hz, "haptic/control")

    @cached_property
    def physics_steps_per_control_step(self) -> int:
        """MuJoCo steps per env step (the env's substeps)."""
        return self.physics_steps_per_haptic_tick * self.haptic_ticks_per_control_step

    @cached_property
    def haptic_dt_s(self) -> float:
        """Haptic period [s]."""
        return self.physics_timestep_s * self.physics_steps_per_haptic_tick

    @cached_property
    def dt(self) -> float:
        """Env step duration [s]."""
        return self.physics_timestep_s * self.physics_steps_per_control_step

    @cached_property
    def render_fps(self) -> int:
        """Frames per second of rendered episodes: one frame per env step."""
        return round(self.control_rate_hz)

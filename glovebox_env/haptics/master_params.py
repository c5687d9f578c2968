"""Parameters of the Virtuose-6D-like haptic master (frozen, validated on construction).

Figures marked ~ in DESIGN.md are engineering estimates, not datasheet values.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from glovebox_env.errors import ConfigurationError
from glovebox_env.validation import require_positive


class IndexingMode(enum.Enum):
    """What the clutch (indexing) button re-indexes, after the VirtuoseAPI modes.

    ALL: translation and rotation; TRANS: translation only (orientation stays 1:1);
    ROT: rotation only (translation stays coupled); NONE: the button does nothing.
    """

    ALL = "all"
    TRANS = "trans"
    ROT = "rot"
    NONE = "none"

    @property
    def indexes_translation(self) -> bool:
        """Whether holding the clutch freezes the slave's target position."""
        return self in (IndexingMode.ALL, IndexingMode.TRANS)

    @property
    def indexes_rotation(self) -> bool:
        """Whether holding the clutch freezes the slave's target orientation."""
        return self in (IndexingMode.ALL, IndexingMode.ROT)


@dataclass(frozen=True)
class MasterParams:
    """The master device: workspace, coupling, indexing, force limits and link delay.

    Attributes:
        workspace_half_extent_m: half side of the handle's translational workspace cube [m]
            (~0.45 m cube).
        rotation_range_rad: largest handle rotation from its neutral orientation [rad] (~35 deg).
        motion_scale: slave displacement per master displacement [-] (position-position).
        force_scale: master force per slave contact force [-].
        peak_force_n: instantaneous force limit of the device [N] (~35 N).
        continuous_force_n: force the device can hold indefinitely [N] (~10 N).
        peak_torque_nm: instantaneous torque limit [N m] (~3 N m).
        continuous_torque_nm: torque the device can hold indefinitely [N m] (~1 N m).
        thermal_time_constant_s: time constant of the motor heating estimate that blends the
            limit from peak down to continuous under sustained load [s].
        indexing_mode: what the clutch re-indexes.
        inhibit_feedback_while_indexing: render no force while the clutch is held.
        deadman_enabled: honour the dead-man switch (when False it always reads "engaged").
        command_delay_s: one-way master-to-slave communication delay [s]; a whole number of
            haptic periods.
        max_handle_speed_m_s: handle speed at action +-1 [m/s].
        max_handle_rate_rad_s: handle angular rate at action +-1 [rad/s].
    """

    workspace_half_extent_m: float = 0.225
    rotation_range_rad: float = 0.61
    motion_scale: float = 1.0
    force_scale: float = 0.5
    peak_force_n: float = 35.0
    continuous_force_n: float = 10.0
    peak_torque_nm: float = 3.0
    continuous_torque_nm: float = 1.0
    thermal_time_constant_s: float = 2.0
    indexing_mode: IndexingMode = IndexingMode.ALL
    inhibit_feedback_while_indexing: bool = True
    deadman_enabled: bool = True
    command_delay_s: float = 0.0
    max_handle_speed_m_s: float = 0.5
    max_handle_rate_rad_s: float = 1.5

    def __post_init__(self) -> None:
        positive = (
            "workspace_half_extent_m",
            "rotation_range_rad",
            "motion_scale",
            "peak_force_n",
            "continuous_force_n",
            "peak_torque_nm",
            "continuous_torque_nm",
            "thermal_time_constant_s",
            "max_handle_speed_m_s",
            "max_handle_rate_rad_s",
        )
        require_positive(self, positive)
        require_positive(self, ("force_scale", "command_delay_s"), allow_zero=True)
        if self.rotation_range_rad > math.pi:
            raise ConfigurationError("MasterParams.rotation_range_rad must be at most pi")
        if self.continuous_force_n > self.peak_force_n:
            raise ConfigurationError("MasterParams.continuous_force_n exceeds peak_force_n")
        if self.continuous_torque_nm > self.peak_torque_nm:
            raise ConfigurationError("MasterParams.continuous_torque_nm exceeds peak_torque_nm")
        if not isinstance(self.indexing_mode, IndexingMode):
            raise ConfigurationError(f"MasterParams.indexing_mode must be an IndexingMode, got {self.indexing_mode!r}")

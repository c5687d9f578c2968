"""Force feedback rendered on the master handle.

The rendered wrench (master frame = world axes) is the sum of

* the wrist contact wrench (force-torque site, gripper weight tared) times ``force_scale``;
* workspace resistance: a spring on the part of the commanded target the workspace clamp cut
  off, mapped back to master displacement through ``motion_scale``;
* tracking resistance: translational and rotational springs, beyond dead bands, from the
  commanded target back to where the TCP actually is (the arm lags, is blocked or is held at
  a joint limit);
* joint-limit resistance: a torque pushing each limited joint out of its last
  ``joint_limit_margin_rad``, mapped to a TCP force through the Jacobian;

then zeroed while the device is inhibited, and saturated at the device's limits: the force and
torque magnitudes are capped at the peak values while a motor-heating estimate (a running mean
of the squared output, time constant ``thermal_time_constant_s``) is low, and blended down to
the continuous values as that estimate reaches them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from glovebox_env.errors import ConfigurationError
from glovebox_env.master_params import MasterParams
from glovebox_env.spatial import FloatArray, norm_sq, quat_dot, quat_error_world


@dataclass(frozen=True)
class FeedbackGains:
    """Gains of the resistance terms rendered on the master.

    Attributes:
        workspace_stiffness_n_per_m: spring on the clamped-off target excess [N/m of master].
        tracking_stiffness_n_per_m: spring on the TCP tracking error beyond the dead band [N/m].
        tracking_deadband_m: tracking error that is not rendered [m].
        tracking_rot_stiffness_nm_per_rad: rotational tracking spring [N m/rad].
        tracking_rot_deadband_rad: rotational error that is not rendered [rad].
        joint_limit_margin_rad: distance to a joint limit where resistance starts [rad].
        joint_limit_stiffness_nm_per_rad: joint-space spring inside that margin [N m/rad].

    """

    workspace_stiffness_n_per_m: float = 1500.0
    tracking_stiffness_n_per_m: float = 150.0
    tracking_deadband_m: float = 0.01
    tracking_rot_stiffness_nm_per_rad: float = 1.0
    tracking_rot_deadband_rad: float = 0.05
    joint_limit_margin_rad: float = 0.2
    joint_limit_stiffness_nm_per_rad: float = 40.0

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigurationError(f"FeedbackGains.{name} must be >= 0 and finite, got {value!r}")


class MagnitudeLimiter:
    """Peak / continuous magnitude limit of a 3-vector with a first-order heating estimate."""

    def __init__(self, *, peak: float, continuous: float, time_constant_s: float, dt_s: float) -> None:
        self.peak = peak
        self.continuous = continuous
        self._alpha = min(1.0, dt_s / time_constant_s)
        # Below this mean square the limit is the peak value.
        self._heat_onset = 0.5 * continuous * continuous
        self.mean_square = 0.0

    def reset(self) -> None:
        """Cool the motors down."""
        self.mean_square = 0.0

    @property
    def limit(self) -> float:
        """Magnitude allowed now: peak while cool, falling to continuous as heat builds up."""
        heat = min(1.0, max(0.0, (self.mean_square - self._heat_onset) / self._heat_onset))
        return self.peak + heat * (self.continuous - self.peak)

    def cool(self) -> None:
        """One step with zero output."""
        self.mean_square -= self._alpha * self.mean_square

    def apply(self, vector: FloatArray) -> tuple[FloatArray, bool]:
        """The vector with its magnitude capped; and whether it was capped."""
        capped = np.array(vector, dtype=float)
        saturated = self.limit_in_place(capped)
        return capped, saturated

    def limit_in_place(self, vector: FloatArray) -> bool:
        """Cap the magnitude of ``vector`` in place; returns whether it was capped."""
        magnitude_sq = norm_sq(vector)
        mean_square = self.mean_square
        limit = self.peak
        if mean_square > self._heat_onset:
            limit = self.limit
        saturated = magnitude_sq > limit * limit
        if saturated:
            vector *= limit / math.sqrt(magnitude_sq)
            magnitude_sq = limit * limit
        self.mean_square = mean_square + self._alpha * (magnitude_sq - mean_square)
        return saturated


def joint_limit_torque(
    *,
    joint_position_rad: FloatArray,
    lower_rad: FloatArray,
    upper_rad: FloatArray,
    limited: FloatArray,
    gains: FeedbackGains,
) -> FloatArray:
    """Joint-space resistance torque [N m], shape (7,), pushing joints out of the limit margin."""
    margin = gains.joint_limit_margin_rad
    into_lower = np.maximum(0.0, (lower_rad + margin) - joint_position_rad)
    into_upper = np.maximum(0.0, joint_position_rad - (upper_rad - margin))
    return gains.joint_limit_stiffness_nm_per_rad * (into_lower - into_upper) * limited


class FeedbackRenderer:
    """Sums the feedback terms and saturates them at the master's limits."""

    def __init__(self, *, params: MasterParams, gains: FeedbackGains, haptic_dt_s: float) -> None:
        self.params = params
        self.gains = gains
        self._force_limiter = MagnitudeLimiter(
            peak=params.peak_force_n,
            continuous=params.continuous_force_n,
            time_constant_s=params.thermal_time_constant_s,
            dt_s=haptic_dt_s,
        )
        self._torque_limiter = MagnitudeLimiter(
            peak=params.peak_torque_nm,
            continuous=params.continuous_torque_nm,
            time_constant_s=params.thermal_time_constant_s,
            dt_s=haptic_dt_s,
        )
        self._deadband_sq = gains.tracking_deadband_m**2
        self._rot_deadband_cos = math.cos(0.5 * gains.tracking_rot_deadband_rad)
        self._workspace_gain = gains.workspace_stiffness_n_per_m / params.motion_scale
        self.wrench_master = np.zeros(6)
        self.saturated = False

    def reset(self) -> None:
        """Zero the output and cool the limiters."""
        self._force_limiter.reset()
        self._torque_limiter.reset()
        self.wrench_master = np.zeros(6)
        self.saturated = False

    def render(
        self,
        *,
        contact_wrench_world: FloatArray,
        workspace_excess_world_m: FloatArray | None,
        commanded_position_world_m: FloatArray,
        commanded_quat_world: FloatArray,
        tcp_position_world_m: FloatArray,
        tcp_quat_world: FloatArray,
        joint_limit_force_world_n: FloatArray | None,
        inhibited: bool,
    ) -> FloatArray:
        """The wrench [N, N m] applied to the handle, master frame, shape (6,).

        Args:
            contact_wrench_world: external force [N] and torque [N m] on the gripper, (6,).
            workspace_excess_world_m: commanded target minus its clamped value [m], (3,), or
                None when the target is not clamped.
            commanded_position_world_m: the slave's commanded TCP position [m], (3,).
            commanded_quat_world: its commanded orientation (4,).
            tcp_position_world_m: the actual TCP position [m], (3,).
            tcp_quat_world: the actual TCP orientation (4,).
            joint_limit_force_world_n: TCP force equivalent to the joint-limit torque [N], (3,),
                or None when no joint is inside its margin.
            inhibited: render nothing (dead-man released, or inhibited indexing).

        """
        if inhibited:
            self.wrench_master = np.zeros(6)
            self.saturated = False
            # The motors idle and cool.
            self._force_limiter.cool()
            self._torque_limiter.cool()
            return self.wrench_master
        gains = self.gains
        wrench = contact_wrench_world * self.params.force_scale
        force = wrench[:3]  # views: the terms below add into ``wrench``
        torque = wrench[3:]
        if workspace_excess_world_m is not None:
            force -= self._workspace_gain * workspace_excess_world_m
        # Tracking springs pull the handle back towards where the TCP actually is.
        position_error = commanded_position_world_m - tcp_position_world_m
        error_sq = norm_sq(position_error)
        if error_sq > self._deadband_sq:
            error = math.sqrt(error_sq)
            force -= (gains.tracking_stiffness_n_per_m * (error - gains.tracking_deadband_m) / error) * position_error
        if abs(quat_dot(commanded_quat_world, tcp_quat_world)) < self._rot_deadband_cos:
            rotation_error = quat_error_world(commanded_quat_world, tcp_quat_world)
            angle = math.sqrt(norm_sq(rotation_error))
            excess = angle - gains.tracking_rot_deadband_rad
            torque -= (gains.tracking_rot_stiffness_nm_per_rad * excess / angle) * rotation_error
        if joint_limit_force_world_n is not None:
            force += joint_limit_force_world_n
        force_saturated = self._force_limiter.limit_in_place(force)
        torque_saturated = self._torque_limiter.limit_in_place(torque)
        self.saturated = force_saturated or torque_saturated
        self.wrench_master = wrench
        return wrench

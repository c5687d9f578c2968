"""Force feedback rendered on the master handle.

The rendered wrench (master frame = world axes) is the sum of

* the wrist contact wrench (force-torque site, gripper weight tared) times ``force_scale``;
* workspace resistance: a spring on the part of the commanded target the workspace clamp cut
  off, mapped back to master displacement through ``motion_scale``;
* tracking resistance: translational and rotational springs, beyond dead bands, from the
  target the operator asks for (before the slave's rate limits) back to where the TCP
  actually is, so the operator feels the arm lag (speed limits), be blocked or be held at a
  joint limit;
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

import mujoco
import numpy as np

from glovebox_env.master_params import MasterParams
from glovebox_env.spatial import FloatArray, Vec3, VectorLike, quat_dot, quat_error_world, vec3
from glovebox_env.validation import require_positive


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
        guidance_stiffness_n_per_m: while an assist drives, spring pulling the handle towards
            the assist's target, times the blend weight [N/m of slave displacement].
        guidance_max_force_n: cap of that guidance force [N] (a cue, not a drag).
        guidance_slew_n_per_s: fastest change of the guidance force [N/s], so it fades in and
            out without a jump at engage, release or override.
    """

    workspace_stiffness_n_per_m: float = 1500.0
    tracking_stiffness_n_per_m: float = 150.0
    tracking_deadband_m: float = 0.01
    tracking_rot_stiffness_nm_per_rad: float = 1.0
    tracking_rot_deadband_rad: float = 0.05
    joint_limit_margin_rad: float = 0.2
    joint_limit_stiffness_nm_per_rad: float = 40.0
    guidance_stiffness_n_per_m: float = 40.0
    guidance_max_force_n: float = 3.0
    guidance_slew_n_per_s: float = 30.0

    def __post_init__(self) -> None:
        require_positive(self, allow_zero=True)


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

    def apply(self, vector: VectorLike) -> tuple[Vec3, bool]:
        """The vector with its magnitude capped, and whether it was capped; one time step."""
        x, y, z = vector
        magnitude_sq = x * x + y * y + z * z
        mean_square = self.mean_square
        limit = self.peak if mean_square <= self._heat_onset else self.limit
        saturated = magnitude_sq > limit * limit
        if saturated:
            factor = limit / math.sqrt(magnitude_sq)
            x, y, z = x * factor, y * factor, z * factor
            magnitude_sq = limit * limit
        self.mean_square = mean_square + self._alpha * (magnitude_sq - mean_square)
        return (x, y, z), saturated


class JointLimitResistance:
    """Joint-limit resistance as a TCP force.

    Each limited joint inside its last ``joint_limit_margin_rad`` gets a spring torque
    ``tau = k * depth`` pushing it out; the TCP force the torques amount to follows from static
    duality tau = J^T F, F = (J J^T + d^2 I)^-1 J tau with the translational Jacobian. The
    mapping is refreshed once per env step (joints move little within 10 ms); the force is
    evaluated every haptic tick.
    """

    def __init__(
        self, *, gains: FeedbackGains, lower_rad: FloatArray, upper_rad: FloatArray, limited: FloatArray
    ) -> None:
        margin = gains.joint_limit_margin_rad
        self.stiffness_nm_per_rad = gains.joint_limit_stiffness_nm_per_rad
        #: (joint index, lower bound of the free range, upper bound) of each limited joint [rad].
        self.joints = [
            (int(index), float(lower_rad[index] + margin), float(upper_rad[index] - margin))
            for index in np.flatnonzero(limited)
        ]
        self._columns: list[Vec3] = [(0.0, 0.0, 0.0)] * len(self.joints)
        self._damping_sq = 1e-4 * np.eye(3)

    def update_mapping(self, jacobian: FloatArray) -> None:
        """Refresh the torque-to-TCP-force map from the TCP Jacobian (6, 7)."""
        linear = jacobian[:3]
        gram = linear @ linear.T + self._damping_sq
        factor = gram.copy()
        mujoco.mju_cholFactor(factor, 0.0)
        column = np.empty(3)
        columns = []
        for index, _, _ in self.joints:
            mujoco.mju_cholSolve(column, factor, np.ascontiguousarray(linear[:, index]))
            columns.append(vec3(column))
        self._columns = columns

    def force_world(self, joint_position_rad: VectorLike) -> Vec3 | None:
        """TCP force [N], world frame; None while no joint is inside its margin."""
        fx = fy = fz = 0.0
        active = False
        stiffness = self.stiffness_nm_per_rad
        for (index, lower, upper), (mx, my, mz) in zip(self.joints, self._columns, strict=True):
            position = joint_position_rad[index]
            if position < lower:
                torque = stiffness * (lower - position)
            elif position > upper:
                torque = stiffness * (upper - position)
            else:
                continue
            active = True
            fx, fy, fz = fx + mx * torque, fy + my * torque, fz + mz * torque
        return (fx, fy, fz) if active else None


_NO_WRENCH = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class FeedbackRenderer:
    """Sums the feedback terms and saturates them at the master's limits.

    Vectors are float tuples (see :mod:`glovebox_env.spatial`); the output ``wrench_master``
    is a 6-tuple, force [N] then torque [N m].
    """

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
        self.wrench_master: tuple[float, ...] = _NO_WRENCH
        self.saturated = False

    def reset(self) -> None:
        """Zero the output and cool the limiters."""
        self._force_limiter.reset()
        self._torque_limiter.reset()
        self.wrench_master = _NO_WRENCH
        self.saturated = False

    def render(
        self,
        *,
        contact_wrench_world: VectorLike,
        workspace_excess_world_m: VectorLike | None,
        target_position_world_m: VectorLike,
        target_quat_world: VectorLike,
        tcp_position_world_m: VectorLike,
        tcp_quat_world: VectorLike,
        joint_limit_force_world_n: VectorLike | None,
        inhibited: bool,
        guidance_force_world_n: VectorLike | None = None,
    ) -> tuple[float, ...]:
        """The wrench [N, N m] applied to the handle, master frame, 6-tuple.

        Args:
            contact_wrench_world: external force [N] and torque [N m] on the gripper, (6,).
            workspace_excess_world_m: commanded target minus its clamped value [m], (3,), or
                None when the target is not clamped.
            target_position_world_m: the TCP position asked of the slave [m], (3,).
            target_quat_world: the orientation asked of it (4,).
            tcp_position_world_m: the actual TCP position [m], (3,).
            tcp_quat_world: the actual TCP orientation (4,).
            joint_limit_force_world_n: TCP force equivalent to the joint-limit torque [N], (3,),
                or None when no joint is inside its margin.
            inhibited: render nothing (dead-man released, or inhibited indexing).
            guidance_force_world_n: the assist's guidance force [N], (3,), or None.
        """
        if inhibited:
            self.wrench_master = _NO_WRENCH
            self.saturated = False
            # The motors idle and cool.
            self._force_limiter.cool()
            self._torque_limiter.cool()
            return _NO_WRENCH
        gains = self.gains
        scale = self.params.force_scale
        fx, fy, fz, tx, ty, tz = contact_wrench_world
        fx, fy, fz, tx, ty, tz = fx * scale, fy * scale, fz * scale, tx * scale, ty * scale, tz * scale
        if workspace_excess_world_m is not None:
            k = self._workspace_gain
            ex, ey, ez = workspace_excess_world_m
            fx, fy, fz = fx - k * ex, fy - k * ey, fz - k * ez
        # Tracking springs pull the handle back towards where the TCP actually is.
        cx, cy, cz = target_position_world_m
        ax, ay, az = tcp_position_world_m
        ex, ey, ez = cx - ax, cy - ay, cz - az
        error_sq = ex * ex + ey * ey + ez * ez
        if error_sq > self._deadband_sq:
            error = math.sqrt(error_sq)
            k = gains.tracking_stiffness_n_per_m * (error - gains.tracking_deadband_m) / error
            fx, fy, fz = fx - k * ex, fy - k * ey, fz - k * ez
        if abs(quat_dot(target_quat_world, tcp_quat_world)) < self._rot_deadband_cos:
            rx, ry, rz = quat_error_world(target_quat_world, tcp_quat_world)
            angle = math.sqrt(rx * rx + ry * ry + rz * rz)
            k = gains.tracking_rot_stiffness_nm_per_rad * (angle - gains.tracking_rot_deadband_rad) / angle
            tx, ty, tz = tx - k * rx, ty - k * ry, tz - k * rz
        if joint_limit_force_world_n is not None:
            jx, jy, jz = joint_limit_force_world_n
            fx, fy, fz = fx + jx, fy + jy, fz + jz
        if guidance_force_world_n is not None:
            gx, gy, gz = guidance_force_world_n
            fx, fy, fz = fx + gx, fy + gy, fz + gz
        force, force_saturated = self._force_limiter.apply((fx, fy, fz))
        torque, torque_saturated = self._torque_limiter.apply((tx, ty, tz))
        self.saturated = force_saturated or torque_saturated
        wrench = (*force, *torque)
        self.wrench_master = wrench
        return wrench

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
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from glovebox_env.haptics.master_params import MasterParams
from glovebox_env.sim.compiled import jitable
from glovebox_env.sim.spatial import ZERO3, FloatArray, Vec3, VectorLike, quat_dot, quat_error_world
from glovebox_env.validation import require_positive

IntArray = NDArray[np.int64]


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


class LimiterConstants(NamedTuple):
    """A magnitude limiter's settings as plain floats (what :func:`limit_magnitude` needs)."""

    peak: float
    continuous: float
    #: Below this mean square of the output the limit is the peak value.
    heat_onset: float
    #: Weight of the newest squared output in the heating estimate, per time step.
    alpha: float


@jitable
def _allowed_magnitude(mean_square: float, constants: LimiterConstants) -> float:
    """The peak while cool, falling linearly to the continuous value from the onset to twice it."""
    if mean_square <= constants.heat_onset:
        return constants.peak
    heat = min(1.0, max(0.0, (mean_square - constants.heat_onset) / constants.heat_onset))
    return constants.peak + heat * (constants.continuous - constants.peak)


@jitable
def limit_magnitude(vector: VectorLike, mean_square: float, constants: LimiterConstants) -> tuple[Vec3, float, bool]:
    """One time step of the limiter: (capped vector, new mean square, whether it was capped).

    The allowed magnitude follows the heating estimate ``mean_square`` (see
    :func:`_allowed_magnitude`).
    """
    x, y, z = vector
    magnitude_sq = x * x + y * y + z * z
    limit = _allowed_magnitude(mean_square, constants)
    saturated = magnitude_sq > limit * limit
    if saturated:
        factor = limit / math.sqrt(magnitude_sq)
        x, y, z = x * factor, y * factor, z * factor
        magnitude_sq = limit * limit
    return (x, y, z), mean_square + constants.alpha * (magnitude_sq - mean_square), saturated


class MagnitudeLimiter:
    """Peak / continuous magnitude limit of a 3-vector with a first-order heating estimate."""

    def __init__(self, *, peak: float, continuous: float, time_constant_s: float, dt_s: float) -> None:
        self.peak = peak
        self.continuous = continuous
        self.constants = LimiterConstants(
            peak=float(peak),
            continuous=float(continuous),
            heat_onset=0.5 * continuous * continuous,
            alpha=min(1.0, dt_s / time_constant_s),
        )
        self.mean_square = 0.0

    def reset(self) -> None:
        """Cool the motors down."""
        self.mean_square = 0.0

    @property
    def limit(self) -> float:
        """Magnitude allowed now: peak while cool, falling to continuous as heat builds up."""
        return _allowed_magnitude(self.mean_square, self.constants)

    def cool(self) -> None:
        """One step with zero output."""
        self.mean_square -= self.constants.alpha * self.mean_square

    def apply(self, vector: VectorLike) -> tuple[Vec3, bool]:
        """The vector with its magnitude capped, and whether it was capped; one time step."""
        capped, self.mean_square, saturated = limit_magnitude(vector, self.mean_square, self.constants)
        return capped, saturated


@jitable
def joint_limit_force(
    joint_position_rad: VectorLike,
    joint_index: IntArray,
    free_lower_rad: FloatArray,
    free_upper_rad: FloatArray,
    force_per_torque: FloatArray,
    stiffness_nm_per_rad: float,
) -> tuple[bool, Vec3]:
    """(whether any joint is inside its margin, the TCP force [N] its spring torques amount to).

    Args:
        joint_position_rad: arm joint positions [rad], (7,).
        joint_index: the limited joints, (n,).
        free_lower_rad: lower end of each one's free range (limit plus margin) [rad], (n,).
        free_upper_rad: upper end of its free range [rad], (n,).
        force_per_torque: TCP force per unit torque at each one [N / N m], (n, 3).
        stiffness_nm_per_rad: the joint-space spring [N m/rad].
    """
    fx = fy = fz = 0.0
    active = False
    for row in range(joint_index.shape[0]):
        position = joint_position_rad[joint_index[row]]
        if position < free_lower_rad[row]:
            torque = stiffness_nm_per_rad * (free_lower_rad[row] - position)
        elif position > free_upper_rad[row]:
            torque = stiffness_nm_per_rad * (free_upper_rad[row] - position)
        else:
            continue
        active = True
        fx += force_per_torque[row, 0] * torque
        fy += force_per_torque[row, 1] * torque
        fz += force_per_torque[row, 2] * torque
    return active, (fx, fy, fz)


@jitable
def update_joint_limit_map(jacobian: FloatArray, joint_index: IntArray, force_per_torque_out: FloatArray) -> None:
    """TCP force per unit torque at each limited joint, (n, 3), from the TCP Jacobian (6, 7).

    Static duality with the translational Jacobian L: F = (L L^T + d^2 I)^-1 L tau, lightly
    damped (d^2 = 1e-4) so that it stays finite at singular poses.
    """
    linear = np.ascontiguousarray(jacobian[:3])
    gram = linear @ linear.T + 1e-4 * np.eye(3)
    for row in range(joint_index.shape[0]):
        force_per_torque_out[row] = np.linalg.solve(gram, np.ascontiguousarray(linear[:, joint_index[row]]))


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
        self.stiffness_nm_per_rad = float(gains.joint_limit_stiffness_nm_per_rad)
        #: The limited joints, and the bounds of their free ranges (limits less the margin) [rad].
        self.joint_index = np.flatnonzero(limited).astype(np.int64)
        self.free_lower_rad = np.asarray(lower_rad, dtype=np.float64)[self.joint_index] + margin
        self.free_upper_rad = np.asarray(upper_rad, dtype=np.float64)[self.joint_index] - margin
        #: TCP force per unit joint torque, one row per limited joint [N / N m], (n, 3).
        self.force_per_torque = np.zeros((self.joint_index.size, 3))

    def update_mapping(self, jacobian: FloatArray) -> None:
        """Refresh the torque-to-TCP-force map from the TCP Jacobian (6, 7)."""
        update_joint_limit_map(jacobian, self.joint_index, self.force_per_torque)

    def force_world(self, joint_position_rad: VectorLike) -> Vec3 | None:
        """TCP force [N], world frame; None while no joint is inside its margin."""
        active, force = joint_limit_force(
            joint_position_rad,
            self.joint_index,
            self.free_lower_rad,
            self.free_upper_rad,
            self.force_per_torque,
            self.stiffness_nm_per_rad,
        )
        return force if active else None


_NO_WRENCH = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
Wrench = tuple[float, float, float, float, float, float]


class RenderConstants(NamedTuple):
    """The renderer's settings as plain floats (what :func:`render_wrench` needs)."""

    force_scale: float
    #: Workspace spring per metre of slave excess [N/m]: the master stiffness over the motion scale.
    workspace_gain_n_per_m: float
    tracking_stiffness_n_per_m: float
    tracking_deadband_m: float
    tracking_deadband_sq_m2: float
    tracking_rot_stiffness_nm_per_rad: float
    tracking_rot_deadband_rad: float
    #: cos(rotational dead band / 2): below it the rotational error is rendered.
    tracking_rot_deadband_cos: float
    force_limiter: LimiterConstants
    torque_limiter: LimiterConstants


@jitable
def render_wrench(
    contact_wrench_world: VectorLike,
    workspace_excess_world_m: VectorLike,
    target_position_world_m: VectorLike,
    target_quat_world: VectorLike,
    tcp_position_world_m: VectorLike,
    tcp_quat_world: VectorLike,
    joint_limit_force_world_n: VectorLike,
    guidance_force_world_n: VectorLike,
    inhibited: bool,
    force_mean_square: float,
    torque_mean_square: float,
    constants: RenderConstants,
) -> tuple[Wrench, float, float, bool]:
    """One haptic tick of the renderer: (wrench [N, N m], force and torque heat, saturated).

    The excess, joint-limit and guidance terms are zero where :meth:`FeedbackRenderer.render`
    takes None; the heat values are the limiters' mean squares before and after the tick. See
    that method for the arguments.
    """
    if inhibited:
        # The motors idle and cool.
        force_mean_square -= constants.force_limiter.alpha * force_mean_square
        torque_mean_square -= constants.torque_limiter.alpha * torque_mean_square
        return _NO_WRENCH, force_mean_square, torque_mean_square, False
    scale = constants.force_scale
    fx, fy, fz, tx, ty, tz = contact_wrench_world
    fx, fy, fz, tx, ty, tz = fx * scale, fy * scale, fz * scale, tx * scale, ty * scale, tz * scale
    k = constants.workspace_gain_n_per_m
    ex, ey, ez = workspace_excess_world_m
    fx, fy, fz = fx - k * ex, fy - k * ey, fz - k * ez
    # Tracking springs pull the handle back towards where the TCP actually is.
    cx, cy, cz = target_position_world_m
    ax, ay, az = tcp_position_world_m
    ex, ey, ez = cx - ax, cy - ay, cz - az
    error_sq = ex * ex + ey * ey + ez * ez
    if error_sq > constants.tracking_deadband_sq_m2:
        error = math.sqrt(error_sq)
        k = constants.tracking_stiffness_n_per_m * (error - constants.tracking_deadband_m) / error
        fx, fy, fz = fx - k * ex, fy - k * ey, fz - k * ez
    if abs(quat_dot(target_quat_world, tcp_quat_world)) < constants.tracking_rot_deadband_cos:
        rx, ry, rz = quat_error_world(target_quat_world, tcp_quat_world)
        angle = math.sqrt(rx * rx + ry * ry + rz * rz)
        k = constants.tracking_rot_stiffness_nm_per_rad * (angle - constants.tracking_rot_deadband_rad) / angle
        tx, ty, tz = tx - k * rx, ty - k * ry, tz - k * rz
    jx, jy, jz = joint_limit_force_world_n
    fx, fy, fz = fx + jx, fy + jy, fz + jz
    gx, gy, gz = guidance_force_world_n
    fx, fy, fz = fx + gx, fy + gy, fz + gz
    force, force_mean_square, force_saturated = limit_magnitude(
        (fx, fy, fz), force_mean_square, constants.force_limiter
    )
    torque, torque_mean_square, torque_saturated = limit_magnitude(
        (tx, ty, tz), torque_mean_square, constants.torque_limiter
    )
    wrench = (force[0], force[1], force[2], torque[0], torque[1], torque[2])
    return wrench, force_mean_square, torque_mean_square, force_saturated or torque_saturated


class FeedbackRenderer:
    """Sums the feedback terms and saturates them at the master's limits.

    Vectors are float tuples (see :mod:`glovebox_env.sim.spatial`); the output ``wrench_master``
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
        self.constants = RenderConstants(
            force_scale=float(params.force_scale),
            workspace_gain_n_per_m=gains.workspace_stiffness_n_per_m / params.motion_scale,
            tracking_stiffness_n_per_m=float(gains.tracking_stiffness_n_per_m),
            tracking_deadband_m=float(gains.tracking_deadband_m),
            tracking_deadband_sq_m2=gains.tracking_deadband_m**2,
            tracking_rot_stiffness_nm_per_rad=float(gains.tracking_rot_stiffness_nm_per_rad),
            tracking_rot_deadband_rad=float(gains.tracking_rot_deadband_rad),
            tracking_rot_deadband_cos=math.cos(0.5 * gains.tracking_rot_deadband_rad),
            force_limiter=self._force_limiter.constants,
            torque_limiter=self._torque_limiter.constants,
        )
        self.wrench_master: Wrench = _NO_WRENCH
        self.saturated = False

    @property
    def heat(self) -> tuple[float, float]:
        """The force and torque limiters' heating estimates (mean squares of their output)."""
        return self._force_limiter.mean_square, self._torque_limiter.mean_square

    @heat.setter
    def heat(self, value: tuple[float, float]) -> None:
        self._force_limiter.mean_square, self._torque_limiter.mean_square = value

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
    ) -> Wrench:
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
        wrench, force_heat, torque_heat, self.saturated = render_wrench(
            tuple(contact_wrench_world),
            ZERO3 if workspace_excess_world_m is None else tuple(workspace_excess_world_m),
            tuple(target_position_world_m),
            tuple(target_quat_world),
            tuple(tcp_position_world_m),
            tuple(tcp_quat_world),
            ZERO3 if joint_limit_force_world_n is None else tuple(joint_limit_force_world_n),
            ZERO3 if guidance_force_world_n is None else tuple(guidance_force_world_n),
            inhibited,
            self._force_limiter.mean_square,
            self._torque_limiter.mean_square,
            self.constants,
        )
        self.heat = (force_heat, torque_heat)
        self.wrench_master = wrench
        return wrench

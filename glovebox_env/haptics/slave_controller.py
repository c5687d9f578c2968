"""The slave's Cartesian controller, as the Gen3 runs in torque mode.

The arm is driven by a Cartesian impedance at the TCP: six site-transmission servos in
``assets/gen3.xml`` pull the TCP towards the mocap body ``tcp_target`` (2000 N/m, 60 N m/rad,
capped at 80 N and 10 N m so a blocked arm presses gently), a joint-space pull towards the
start posture projected into the task's null space resolves the redundancy (updated once per
env step), and gravity compensation goes through the actuators.
MuJoCo evaluates all of it every physics step, so the joint effort reflects gravity load,
payload and contact at the physics rate.

Each haptic tick this controller moves the commanded target (the mocap pose) towards the
desired pose at no more than the Gen3's Cartesian limits (0.5 m/s, 100 deg/s), so no input can
make the reference jump, slowed further where the motion would ask a joint for more than its
speed limit (1.3963 rad/s for J1-J4, 1.2218 rad/s for J5-J7, through the damped
pseudo-inverse of the Jacobian), and sets the gripper servo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from glovebox_env.sim.compiled import jitable
from glovebox_env.sim.physics import GEN3_JOINT_SPEED_LIMIT_RAD_S, GRIPPER_OPENING_MAX_M, GloveboxPhysics
from glovebox_env.sim.spatial import (
    IDENTITY_QUAT,
    ZERO3,
    FloatArray,
    Quat,
    Vec3,
    VectorLike,
    clamp_norm,
    norm_sq,
    quat,
    quat_dot,
    quat_error_world,
    rotate_world,
    vec3,
)
from glovebox_env.validation import require_positive


@dataclass(frozen=True)
class SlaveControllerParams:
    """Limits of the commanded TCP target.

    Attributes:
        max_linear_speed_m_s: Cartesian speed limit of the target [m/s] (Gen3: 0.5).
        max_angular_speed_rad_s: Cartesian rate limit of the target [rad/s] (Gen3: 100 deg/s).
        posture_stiffness_nm_per_rad: joint spring towards the start posture [N m/rad], applied
            in the task's null space only.
        posture_damping_nms_per_rad: joint damping of that posture pull [N m s/rad].
        posture_projection_damping: damped-least-squares regularisation of the null-space
            projector [m] (robust near singularities).
        overspeed_brake_fraction: share of a joint's speed beyond its limit that the brake
            removes per haptic tick (its gain follows the joint's inertia; < 1 keeps it stable).
    """

    max_linear_speed_m_s: float = 0.5
    max_angular_speed_rad_s: float = math.radians(100.0)
    posture_stiffness_nm_per_rad: float = 5.0
    posture_damping_nms_per_rad: float = 1.0
    posture_projection_damping: float = 0.02
    overspeed_brake_fraction: float = 0.9

    def __post_init__(self) -> None:
        require_positive(self)


class ControllerConstants(NamedTuple):
    """The target's rate limits per haptic tick, as plain floats (what :func:`step_commanded_pose` needs)."""

    max_step_m: float
    max_turn_rad: float
    #: cos(max_turn_rad / 2): a turn at least this close fits in one tick.
    max_turn_cos_half: float
    tick_s: float


@jitable
def _joint_rate_scale(rate_map: FloatArray, step_m: Vec3, turn_rad: Vec3, tick_s: float) -> float:
    """Factor <= 1 that keeps every joint within its speed limit for this tick's motion."""
    motion = (step_m[0], step_m[1], step_m[2], turn_rad[0], turn_rad[1], turn_rad[2])
    peak = 0.0
    for joint in range(rate_map.shape[0]):
        rate = 0.0
        for axis in range(6):
            rate += rate_map[joint, axis] * motion[axis]
        peak = max(peak, abs(rate))
    peak /= tick_s
    return 1.0 if peak <= 1.0 else 1.0 / peak


@jitable
def step_commanded_pose(
    commanded_position_world_m: Vec3,
    commanded_quat_world: Quat,
    desired_position_world_m: Vec3,
    desired_quat_world: Quat,
    rate_map: FloatArray,
    safe_step_sq_m2: float,
    constants: ControllerConstants,
) -> tuple[Vec3, Quat]:
    """One tick of the commanded target towards the desired pose, within the rate limits.

    Args:
        commanded_position_world_m: the target's position now [m].
        commanded_quat_world: its orientation now, unit quaternion (w, x, y, z).
        desired_position_world_m: where it should go [m].
        desired_quat_world: the orientation it should reach.
        rate_map: joint rate per unit TCP twist as a fraction of each joint's limit, (7, 6).
        safe_step_sq_m2: squared motion per tick below which no joint can reach its limit.
        constants: the Cartesian limits per tick.
    """
    cx, cy, cz = commanded_position_world_m
    dx, dy, dz = desired_position_world_m
    full_step = (dx - cx, dy - cy, dz - cz)
    step = clamp_norm(full_step, constants.max_step_m)
    # |q_a . q_b| = cos(angle / 2): the angle to go, without forming the rotation vector.
    cos_half = min(1.0, abs(quat_dot(desired_quat_world, commanded_quat_world)))
    angle = min(2.0 * math.acos(cos_half), constants.max_turn_rad)
    turn = ZERO3
    turn_known = False
    scale = 1.0
    if norm_sq(step) + angle * angle > safe_step_sq_m2:
        turn = clamp_norm(quat_error_world(desired_quat_world, commanded_quat_world), constants.max_turn_rad)
        turn_known = True
        scale = _joint_rate_scale(rate_map, step, turn, constants.tick_s)
    if scale == 1.0 and step == full_step and cos_half >= constants.max_turn_cos_half:
        # The whole way fits in this tick: take the desired pose itself.
        return desired_position_world_m, desired_quat_world
    sx, sy, sz = step
    position = (cx + scale * sx, cy + scale * sy, cz + scale * sz)
    if cos_half >= 1.0:
        return position, commanded_quat_world
    if not turn_known:
        turn = clamp_norm(quat_error_world(desired_quat_world, commanded_quat_world), constants.max_turn_rad)
    return position, rotate_world(commanded_quat_world, (scale * turn[0], scale * turn[1], scale * turn[2]))


@jitable
def overspeed_brake_torque(
    joint_velocity_rad_s: FloatArray,
    speed_limits_rad_s: FloatArray,
    brake_gain_nms_per_rad: FloatArray,
    posture_torque_nm: FloatArray,
    braking: bool,
    torque_out_nm: FloatArray,
) -> tuple[bool, bool]:
    """Posture torque plus a brake on each arm joint beyond its speed limit [N m].

    Returns (whether ``torque_out_nm`` (7,) was written and must be applied, whether a joint is
    over its limit now). Nothing is written while every joint is within the lowest limit and
    no brake was on: the posture torque set at the start of the step stands. Each over-speed
    joint gets ``gain * excess`` against its motion; the gain follows the joint's inertia.
    """
    fastest = 0.0
    lowest_limit = speed_limits_rad_s[0]
    for joint in range(7):
        fastest = max(fastest, abs(joint_velocity_rad_s[joint]))
        lowest_limit = min(lowest_limit, speed_limits_rad_s[joint])
    if fastest <= lowest_limit and not braking:
        return False, False
    over = False
    for joint in range(7):
        rate = joint_velocity_rad_s[joint]
        limit = speed_limits_rad_s[joint]
        torque = posture_torque_nm[joint]
        if rate > limit:
            torque -= brake_gain_nms_per_rad[joint] * (rate - limit)
            over = True
        elif rate < -limit:
            torque -= brake_gain_nms_per_rad[joint] * (rate + limit)
            over = True
        torque_out_nm[joint] = torque
    return True, over


class PostureConstants(NamedTuple):
    """The once-per-step posture and brake settings as plain floats (see :func:`update_posture`)."""

    stiffness_nm_per_rad: float
    damping_nms_per_rad: float
    projection_damping_sq_m2: float
    overspeed_brake_fraction: float
    tick_s: float


@jitable
def update_posture(
    jacobian: FloatArray,
    joint_inertia: FloatArray,
    joint_position_rad: FloatArray,
    joint_velocity_rad_s: FloatArray,
    posture_rad: FloatArray,
    speed_limits_rad_s: FloatArray,
    constants: PostureConstants,
    posture_torque_out_nm: FloatArray,
    brake_gain_out: FloatArray,
    rate_map_out: FloatArray,
) -> float:
    """Once per env step: the null-space posture torque, the brake gains and the joint-rate map.

    Posture: tau = (I - J^T (J J^T + d^2 I)^-1 J) tau_0 with tau_0 = K (q_0 - q) - D dq, the
    part of the posture pull that does not disturb the TCP. Joint rates: the commanded TCP
    twist maps to joint rates through the damped pseudo-inverse J^T (J J^T + d^2 I)^-1.

    Args:
        jacobian: TCP Jacobian over the arm joints, rows linear then angular, (6, 7).
        joint_inertia: inertia each arm joint feels [kg m^2], (7,).
        joint_position_rad: arm joint positions [rad], (7,).
        joint_velocity_rad_s: arm joint velocities [rad/s], (7,).
        posture_rad: the posture held [rad], (7,).
        speed_limits_rad_s: joint speed limits [rad/s], (7,).
        constants: gains and the tick.
        posture_torque_out_nm: receives the posture torque [N m], (7,).
        brake_gain_out: receives the brake gains [N m s/rad], (7,).
        rate_map_out: receives joint rate per unit TCP twist as a fraction of each joint's
            limit, (7, 6).

    Returns:
        The squared TCP motion per tick [m^2, rad^2] below which no joint can reach its limit.
    """
    torque = constants.stiffness_nm_per_rad * (posture_rad - joint_position_rad)
    torque -= constants.damping_nms_per_rad * joint_velocity_rad_s
    # J^+ = J^T (J J^T + d^2 I)^-1, the damped pseudo-inverse (7, 6).
    pseudo_inverse = jacobian.T @ np.linalg.inv(jacobian @ jacobian.T + constants.projection_damping_sq_m2 * np.eye(6))
    posture_torque_out_nm[:] = torque - jacobian.T @ (pseudo_inverse.T @ torque)
    # Brake gain: removes the given share of the excess speed in one tick.
    brake_gain_out[:] = constants.overspeed_brake_fraction * joint_inertia / constants.tick_s
    frobenius_sq = 0.0
    for joint in range(7):
        for axis in range(6):
            rate = pseudo_inverse[joint, axis] / speed_limits_rad_s[joint]
            rate_map_out[joint, axis] = rate
            frobenius_sq += rate * rate
    # By Cauchy-Schwarz no joint can exceed its limit while |twist|^2 (per tick: |step|^2)
    # stays below 1 / max row norm^2; the Frobenius norm bounds that from the safe side.
    return constants.tick_s * constants.tick_s / frobenius_sq


@jitable
def gripper_opening_m(gripper_closure: float) -> float:
    """Per-finger opening [m] for a closure command, 0 open to 1 closed (clipped)."""
    closure = min(1.0, max(0.0, gripper_closure))
    return (1.0 - closure) * GRIPPER_OPENING_MAX_M


class SlaveController:
    """Rate-limits the desired TCP pose into the commanded one, one haptic tick at a time.

    Positions are ``Vec3`` [m] and orientations ``Quat`` tuples (see :mod:`glovebox_env.sim.spatial`).
    """

    def __init__(self, *, physics: GloveboxPhysics, params: SlaveControllerParams, haptic_dt_s: float) -> None:
        self.physics = physics
        self.params = params
        max_turn_rad = params.max_angular_speed_rad_s * haptic_dt_s
        self.constants = ControllerConstants(
            max_step_m=params.max_linear_speed_m_s * haptic_dt_s,
            max_turn_rad=max_turn_rad,
            max_turn_cos_half=math.cos(0.5 * max_turn_rad),
            tick_s=float(haptic_dt_s),
        )
        self.speed_limits_rad_s = GEN3_JOINT_SPEED_LIMIT_RAD_S.astype(np.float64)
        #: Per env step (see :meth:`begin_step`): the joint-rate map (7, 6), the squared motion
        #: per tick that is safe without it [m^2], the brake gains [N m s/rad] and the posture
        #: torque [N m] (7,).
        self.rate_map = np.zeros((7, 6))
        self.safe_step_sq_m2 = math.inf
        self.brake_gain_nms_per_rad = np.zeros(7)
        self.posture_torque_nm = np.zeros(7)
        #: Scratch for the braked posture torque [N m], (7,).
        self.brake_torque_nm = np.zeros(7)
        self._braking = False
        self.commanded_position_world_m: Vec3 = ZERO3
        self.commanded_quat_world: Quat = IDENTITY_QUAT
        #: The gripper closure last commanded (NaN: none yet).
        self.gripper_closure = math.nan
        self.posture_rad = np.zeros(7)
        #: TCP Jacobian (6, 7) as of the last posture update (once per env step).
        self.jacobian = np.zeros((6, 7))
        self.posture_constants = PostureConstants(
            stiffness_nm_per_rad=float(params.posture_stiffness_nm_per_rad),
            damping_nms_per_rad=float(params.posture_damping_nms_per_rad),
            projection_damping_sq_m2=params.posture_projection_damping**2,
            overspeed_brake_fraction=float(params.overspeed_brake_fraction),
            tick_s=float(haptic_dt_s),
        )

    @property
    def braking(self) -> bool:
        """Whether a joint was over its speed limit at the last tick (the brake stays on)."""
        return self._braking

    @braking.setter
    def braking(self, value: bool) -> None:
        self._braking = bool(value)

    def reset(self, *, position_world_m: VectorLike, quat_world: VectorLike) -> None:
        """Set the commanded target (normally the TCP's current pose) and hold this posture."""
        self.commanded_position_world_m = vec3(position_world_m)
        self.commanded_quat_world = quat(quat_world)
        self.gripper_closure = math.nan
        self.posture_rad = self.physics.arm_qpos()
        self.physics.set_posture_torque(np.zeros(7))
        self.begin_step()
        self.physics.set_tcp_target(self.commanded_position_world_m, self.commanded_quat_world)

    def tracking_error_world_m(self) -> Vec3:
        """Commanded minus actual TCP position [m]."""
        cx, cy, cz = self.commanded_position_world_m
        ax, ay, az = self.physics.tcp_position_view.tolist()
        return (cx - ax, cy - ay, cz - az)

    def tracking_error_world_rad(self) -> Vec3:
        """Rotation vector from the actual to the commanded TCP orientation [rad]."""
        return quat_error_world(self.commanded_quat_world, self.physics.tcp_quat_view.tolist())

    def begin_step(self) -> None:
        """Once per env step: refresh the Jacobian, the joint-rate map and the posture torque.

        See :func:`update_posture`; the compiled haptic loop does the same at the start of its
        ticks.
        """
        physics = self.physics
        self.jacobian[:] = physics.tcp_jacobian()
        self.safe_step_sq_m2 = update_posture(
            self.jacobian,
            physics.arm_joint_inertia(),
            physics.qpos_view[:7].copy(),
            physics.qvel_view[:7].copy(),
            self.posture_rad,
            self.speed_limits_rad_s,
            self.posture_constants,
            self.posture_torque_nm,
            self.brake_gain_nms_per_rad,
            self.rate_map,
        )
        physics.set_posture_torque(self.posture_torque_nm)
        self._braking = False

    def _brake_overspeed_joints(self) -> None:
        """Add a damping torque on joints moving faster than their speed limit (else none).

        The Cartesian impedance can still whip a joint past its limit when the arm lags its
        target or passes near a singularity; the brake, updated every haptic tick, pulls such a
        joint back to its limit as the Gen3's joint speed limiting does. The gain scales with
        the joint's inertia (the mass-matrix diagonal), so light wrist joints are braked as
        firmly as the shoulder without the explicit 500 Hz update going unstable. The torque
        goes through the posture motors, so it is capped at their +-20 N m.
        """
        written, self._braking = overspeed_brake_torque(
            self.physics.qvel_view,
            self.speed_limits_rad_s,
            self.brake_gain_nms_per_rad,
            self.posture_torque_nm,
            self._braking,
            self.brake_torque_nm,
        )
        if written:
            self.physics.set_posture_torque(self.brake_torque_nm)

    def command(self, *, desired_position_world_m: Vec3, desired_quat_world: Quat, gripper_closure: float) -> None:
        """One tick: move the commanded target towards the desired pose; set the gripper.

        Args:
            desired_position_world_m: where the TCP should go [m].
            desired_quat_world: its orientation, unit quaternion (w, x, y, z).
            gripper_closure: 0 fully open to 1 fully closed.
        """
        self.commanded_position_world_m, self.commanded_quat_world = step_commanded_pose(
            self.commanded_position_world_m,
            self.commanded_quat_world,
            desired_position_world_m,
            desired_quat_world,
            self.rate_map,
            self.safe_step_sq_m2,
            self.constants,
        )
        self.physics.set_tcp_target(self.commanded_position_world_m, self.commanded_quat_world)
        self._brake_overspeed_joints()
        if gripper_closure != self.gripper_closure:
            self.gripper_closure = gripper_closure
            self.physics.set_gripper_opening(gripper_opening_m(gripper_closure))

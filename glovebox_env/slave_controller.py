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

import numpy as np

from glovebox_env.physics import GEN3_JOINT_SPEED_LIMIT_RAD_S, GRIPPER_OPENING_MAX_M, GloveboxPhysics
from glovebox_env.spatial import (
    IDENTITY_QUAT,
    ZERO3,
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


class SlaveController:
    """Rate-limits the desired TCP pose into the commanded one, one haptic tick at a time.

    Positions are ``Vec3`` [m] and orientations ``Quat`` tuples (see :mod:`glovebox_env.spatial`).
    """

    def __init__(self, *, physics: GloveboxPhysics, params: SlaveControllerParams, haptic_dt_s: float) -> None:
        self.physics = physics
        self.params = params
        self._max_step_m = params.max_linear_speed_m_s * haptic_dt_s
        self._max_step_sq = self._max_step_m**2
        self._max_turn_rad = params.max_angular_speed_rad_s * haptic_dt_s
        self._max_turn_cos = math.cos(0.5 * self._max_turn_rad)
        self._dt = haptic_dt_s
        self._rate_map = np.zeros((7, 6))
        self._speed_limits = GEN3_JOINT_SPEED_LIMIT_RAD_S.tolist()
        self._lowest_speed_limit = min(self._speed_limits)
        self._brake_gain = [0.0] * 7
        self._posture_torque = np.zeros(7)
        self._braking = False
        self._safe_step_sq = math.inf
        self.commanded_position_world_m: Vec3 = ZERO3
        self.commanded_quat_world: Quat = IDENTITY_QUAT
        self._gripper_closure = math.nan
        self.posture_rad = np.zeros(7)
        #: TCP Jacobian (6, 7) as of the last posture update (once per env step).
        self.jacobian = np.zeros((6, 7))
        self._projection_damping_sq = np.eye(6) * params.posture_projection_damping**2

    def reset(self, *, position_world_m: VectorLike, quat_world: VectorLike) -> None:
        """Set the commanded target (normally the TCP's current pose) and hold this posture."""
        self.commanded_position_world_m = vec3(position_world_m)
        self.commanded_quat_world = quat(quat_world)
        self._gripper_closure = math.nan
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

        Posture: tau = (I - J^T (J J^T + d^2 I)^-1 J) tau_0 with tau_0 = K (q_0 - q) - D dq, the
        part of the posture pull that does not disturb the TCP. Joint rates: the commanded TCP
        twist maps to joint rates through the damped pseudo-inverse J^T (J J^T + d^2 I)^-1.
        """
        physics = self.physics
        params = self.params
        q = physics.qpos_view[:7]
        torque = params.posture_stiffness_nm_per_rad * (self.posture_rad - q)
        torque -= params.posture_damping_nms_per_rad * physics.qvel_view[:7]
        jacobian = physics.tcp_jacobian()
        self.jacobian = jacobian
        # J^+ = J^T (J J^T + d^2 I)^-1, the damped pseudo-inverse (7, 6).
        pseudo_inverse = jacobian.T @ np.linalg.inv(jacobian @ jacobian.T + self._projection_damping_sq)
        self._posture_torque = torque - jacobian.T @ (pseudo_inverse.T @ torque)
        physics.set_posture_torque(self._posture_torque)
        self._braking = False
        # Brake gain [N m s/rad]: removes the given share of the excess speed in one tick.
        inertia = physics.arm_joint_inertia()
        self._brake_gain = (params.overspeed_brake_fraction * inertia / self._dt).tolist()
        # Rows: joint rate per unit TCP twist, as a fraction of that joint's speed limit.
        self._rate_map = pseudo_inverse / GEN3_JOINT_SPEED_LIMIT_RAD_S[:, None]
        # By Cauchy-Schwarz no joint can exceed its limit while |twist|^2 (per tick: |step|^2)
        # stays below 1 / max row norm^2; the Frobenius norm bounds that from the safe side.
        self._safe_step_sq = self._dt * self._dt / float(np.vdot(self._rate_map, self._rate_map))

    def _brake_overspeed_joints(self) -> None:
        """Add a damping torque on joints moving faster than their speed limit (else none).

        The Cartesian impedance can still whip a joint past its limit when the arm lags its
        target or passes near a singularity; the brake, updated every haptic tick, pulls such a
        joint back to its limit as the Gen3's joint speed limiting does. The gain scales with
        the joint's inertia (the mass-matrix diagonal), so light wrist joints are braked as
        firmly as the shoulder without the explicit 500 Hz update going unstable. The torque
        goes through the posture motors, so it is capped at their +-20 N m.
        """
        rates = self.physics.qvel_view[:7].tolist()
        fastest = max(max(rates), -min(rates))
        if fastest <= self._lowest_speed_limit and not self._braking:
            return
        braking = any(rate > limit or rate < -limit for rate, limit in zip(rates, self._speed_limits, strict=True))
        torque = self._posture_torque.copy()
        for joint, (rate, limit, gain) in enumerate(zip(rates, self._speed_limits, self._brake_gain, strict=True)):
            if rate > limit:
                torque[joint] -= gain * (rate - limit)
            elif rate < -limit:
                torque[joint] -= gain * (rate + limit)
        self.physics.set_posture_torque(torque)
        self._braking = braking

    def _joint_rate_scale(self, step_m: Vec3, turn_rad: Vec3) -> float:
        """Factor <= 1 that keeps every joint within its speed limit for this tick's motion."""
        rates = (self._rate_map @ np.array(step_m + turn_rad)).tolist()
        peak = max(max(rates), -min(rates)) / self._dt
        return 1.0 if peak <= 1.0 else 1.0 / peak

    def command(self, *, desired_position_world_m: Vec3, desired_quat_world: Quat, gripper_closure: float) -> None:
        """One tick: move the commanded target towards the desired pose; set the gripper.

        Args:
            desired_position_world_m: where the TCP should go [m].
            desired_quat_world: its orientation, unit quaternion (w, x, y, z).
            gripper_closure: 0 fully open to 1 fully closed.
        """
        cx, cy, cz = self.commanded_position_world_m
        dx, dy, dz = desired_position_world_m
        full_step = (dx - cx, dy - cy, dz - cz)
        step = clamp_norm(full_step, self._max_step_m)
        commanded_quat = self.commanded_quat_world
        # |q_a . q_b| = cos(angle / 2): the angle to go, without forming the rotation vector.
        cos_half = min(1.0, abs(quat_dot(desired_quat_world, commanded_quat)))
        angle = min(2.0 * math.acos(cos_half), self._max_turn_rad)
        turn: Vec3 | None = None
        scale = 1.0
        if norm_sq(step) + angle * angle > self._safe_step_sq:
            turn = clamp_norm(quat_error_world(desired_quat_world, commanded_quat), self._max_turn_rad)
            scale = self._joint_rate_scale(step, turn)
        if scale == 1.0 and step == full_step and cos_half >= self._max_turn_cos:
            # The whole way fits in this tick: take the desired pose itself.
            self.commanded_position_world_m = desired_position_world_m
            self.commanded_quat_world = desired_quat_world
        else:
            sx, sy, sz = step
            self.commanded_position_world_m = (cx + scale * sx, cy + scale * sy, cz + scale * sz)
            if cos_half < 1.0:
                if turn is None:
                    turn = clamp_norm(quat_error_world(desired_quat_world, commanded_quat), self._max_turn_rad)
                self.commanded_quat_world = rotate_world(
                    commanded_quat, (scale * turn[0], scale * turn[1], scale * turn[2])
                )
        self.physics.set_tcp_target(self.commanded_position_world_m, self.commanded_quat_world)
        self._brake_overspeed_joints()
        if gripper_closure != self._gripper_closure:
            self._gripper_closure = gripper_closure
            closure = min(1.0, max(0.0, gripper_closure))
            self.physics.set_gripper_opening((1.0 - closure) * GRIPPER_OPENING_MAX_M)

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
make the reference jump, and sets the gripper servo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from glovebox_env.errors import ConfigurationError
from glovebox_env.physics import GRIPPER_OPENING_MAX_M, GloveboxPhysics
from glovebox_env.spatial import (
    IDENTITY_QUAT,
    ZERO3,
    Quat,
    Vec3,
    VectorLike,
    clamp_norm,
    quat,
    quat_dot,
    quat_error_world,
    rotate_world,
    solve_spd,
    vec3,
)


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
    """

    max_linear_speed_m_s: float = 0.5
    max_angular_speed_rad_s: float = math.radians(100.0)
    posture_stiffness_nm_per_rad: float = 5.0
    posture_damping_nms_per_rad: float = 1.0
    posture_projection_damping: float = 0.02

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigurationError(f"SlaveControllerParams.{name} must be positive, got {value!r}")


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
        self.jacobian = self.physics.tcp_jacobian()
        self.physics.set_posture_torque(np.zeros(7))
        self.physics.set_tcp_target(self.commanded_position_world_m, self.commanded_quat_world)

    def tracking_error_world_m(self) -> Vec3:
        """Commanded minus actual TCP position [m]."""
        cx, cy, cz = self.commanded_position_world_m
        ax, ay, az = self.physics.tcp_position_view.tolist()
        return (cx - ax, cy - ay, cz - az)

    def tracking_error_world_rad(self) -> Vec3:
        """Rotation vector from the actual to the commanded TCP orientation [rad]."""
        return quat_error_world(self.commanded_quat_world, self.physics.tcp_quat_view.tolist())

    def update_posture_torque(self) -> None:
        """Set the null-space posture torque for the current state (once per env step).

        tau = (I - J^T (J J^T + d^2 I)^-1 J) tau_0 with tau_0 = K (q_0 - q) - D dq: the part of
        the posture pull that does not disturb the TCP.
        """
        physics = self.physics
        params = self.params
        q = physics.qpos_view[:7]
        torque = params.posture_stiffness_nm_per_rad * (self.posture_rad - q)
        torque -= params.posture_damping_nms_per_rad * physics.qvel_view[:7]
        jacobian = physics.tcp_jacobian()
        self.jacobian = jacobian
        solved = solve_spd(jacobian @ jacobian.T + self._projection_damping_sq, jacobian @ torque)
        physics.set_posture_torque(torque - jacobian.T @ solved)

    def command(self, *, desired_position_world_m: Vec3, desired_quat_world: Quat, gripper_closure: float) -> None:
        """One tick: move the commanded target towards the desired pose; set the gripper.

        Args:
            desired_position_world_m: where the TCP should go [m].
            desired_quat_world: its orientation, unit quaternion (w, x, y, z).
            gripper_closure: 0 fully open to 1 fully closed.
        """
        cx, cy, cz = self.commanded_position_world_m
        dx, dy, dz = desired_position_world_m
        sx, sy, sz = dx - cx, dy - cy, dz - cz
        if sx * sx + sy * sy + sz * sz <= self._max_step_sq:
            self.commanded_position_world_m = desired_position_world_m
        else:
            sx, sy, sz = clamp_norm((sx, sy, sz), self._max_step_m)
            self.commanded_position_world_m = (cx + sx, cy + sy, cz + sz)
        # |q_a . q_b| = cos(angle / 2): within one tick's turn the desired orientation is taken.
        if abs(quat_dot(desired_quat_world, self.commanded_quat_world)) >= self._max_turn_cos:
            self.commanded_quat_world = desired_quat_world
        else:
            turn = quat_error_world(desired_quat_world, self.commanded_quat_world)
            self.commanded_quat_world = rotate_world(self.commanded_quat_world, clamp_norm(turn, self._max_turn_rad))
        self.physics.set_tcp_target(self.commanded_position_world_m, self.commanded_quat_world)
        if gripper_closure != self._gripper_closure:
            self._gripper_closure = gripper_closure
            closure = min(1.0, max(0.0, gripper_closure))
            self.physics.set_gripper_opening((1.0 - closure) * GRIPPER_OPENING_MAX_M)

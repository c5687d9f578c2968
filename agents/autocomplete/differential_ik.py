"""Differential IK on the Pinocchio model: damped least squares, null-space posture, joint limits.

Why DLS and not a QP: the Gen3 has seven joints with box limits and one 6-D task; damped least
squares gives a smooth, always-defined step near singularities, the posture task in the
Jacobian's null space uses the redundancy, speed limits are met by scaling the whole step (so
the TCP keeps its direction of travel), and position limits by shrinking the step so no joint
crosses its range. It needs nothing beyond Pinocchio and numpy, and one step costs about as
much as one FK + Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from agents.autocomplete.kinematics import ArmKinematics
from glovebox_env.sim.physics import GEN3_HOME_QPOS_RAD


@dataclass(frozen=True)
class IkParams:
    """Gains and limits of :class:`DifferentialIK`.

    Attributes:
        position_gain_per_s: TCP position error feedback [1/s].
        rotation_gain_per_s: TCP orientation error feedback [1/s].
        damping: DLS damping [m] (larger: smoother near singularities, slower convergence).
        posture_gain_per_s: null-space pull towards the posture [1/s].
        limit_margin_rad: joints stay this far inside their ranges [rad].
        speed_fraction: fraction of the Gen3 joint speed limits the IK may use.
    """

    position_gain_per_s: float = 10.0
    rotation_gain_per_s: float = 10.0
    damping: float = 0.02
    posture_gain_per_s: float = 1.0
    limit_margin_rad: float = 0.02
    speed_fraction: float = 0.8


class DifferentialIK:
    """One velocity-level IK step at a time, towards a TCP pose target.

    Args:
        kinematics: the Pinocchio arm model.
        params: gains and limits.
        posture_rad: the null-space posture (7,), the Gen3 home pose by default.
    """

    def __init__(
        self,
        kinematics: ArmKinematics,
        *,
        params: IkParams | None = None,
        posture_rad: NDArray[np.floating] | None = None,
    ) -> None:
        self.kinematics = kinematics
        self.params = params or IkParams()
        self.posture_rad = np.asarray(GEN3_HOME_QPOS_RAD if posture_rad is None else posture_rad, dtype=float)
        margin = self.params.limit_margin_rad
        self._lower = kinematics.lower_rad + margin
        self._upper = kinematics.upper_rad - margin
        self._speed = kinematics.speed_limit_rad_s * self.params.speed_fraction

    def task_error(
        self,
        joint_position_rad: NDArray[np.floating],
        target_position_world_m: NDArray[np.floating],
        target_rotation_world: NDArray[np.floating],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The 6-D error (position [m], world-frame rotation vector [rad]) and the Jacobian (6, 7)."""
        state = self.kinematics.tcp(joint_position_rad)
        error = np.empty(6)
        error[:3] = np.asarray(target_position_world_m, dtype=float) - state.position_world_m
        error[3:] = pin.log3(np.asarray(target_rotation_world, dtype=float) @ state.rotation_world.T)
        return error, state.jacobian_world

    def step(
        self,
        joint_position_rad: NDArray[np.floating],
        *,
        target_position_world_m: NDArray[np.floating],
        target_rotation_world: NDArray[np.floating],
        dt_s: float,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Next joint positions (7,) [rad] and the joint speeds taken (7,) [rad/s] over ``dt_s``."""
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {dt_s}")
        q = np.asarray(joint_position_rad, dtype=float)
        error, jacobian = self.task_error(q, target_position_world_m, target_rotation_world)
        return self._step(q, error, jacobian, dt_s)

    def _step(
        self, q: NDArray[np.float64], error: NDArray[np.float64], jacobian: NDArray[np.float64], dt_s: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`step` from the task error and Jacobian at ``q``, already computed."""
        p = self.params
        gains = np.array([p.position_gain_per_s] * 3 + [p.rotation_gain_per_s] * 3)
        damped = jacobian @ jacobian.T + p.damping**2 * np.eye(6)
        task_speed = jacobian.T @ np.linalg.solve(damped, gains * error)
        if p.posture_gain_per_s == 0.0:
            speed = task_speed  # no posture pull: its projection (an SVD) would add zeros
        else:
            # Posture in the task's exact null space: the orthogonal projector I - J+ J (bounded
            # even near singularities), so the posture never leaks into the TCP motion.
            projector = np.eye(7) - np.linalg.pinv(jacobian, rcond=1e-6) @ jacobian
            speed = task_speed + projector @ (p.posture_gain_per_s * (self.posture_rad - q))
        # Speed limits: scale the whole step, keeping the direction of travel.
        ratio = float(np.max(np.abs(speed) / self._speed))
        if ratio > 1.0:
            speed /= ratio
        # Position limits: shrink the step so no joint crosses its (margined) range.
        scale = 1.0
        for joint in range(7):
            move = speed[joint] * dt_s
            if move > 0.0 and np.isfinite(self._upper[joint]):
                scale = min(scale, max(0.0, self._upper[joint] - q[joint]) / move)
            elif move < 0.0 and np.isfinite(self._lower[joint]):
                scale = min(scale, max(0.0, q[joint] - self._lower[joint]) / -move)
        speed *= scale
        return q + speed * dt_s, speed

    def solve(
        self,
        joint_position_rad: NDArray[np.floating],
        *,
        target_position_world_m: NDArray[np.floating],
        target_rotation_world: NDArray[np.floating],
        dt_s: float = 0.01,
        max_steps: int = 2000,
        position_tolerance_m: float = 1e-4,
        rotation_tolerance_rad: float = 1e-3,
    ) -> tuple[NDArray[np.float64], bool]:
        """Iterate :meth:`step` until within tolerance; the joint positions and whether it got there."""
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {dt_s}")
        q = np.asarray(joint_position_rad, dtype=float)
        for _ in range(max_steps):
            # One error and Jacobian per iteration serve both the check and the step.
            error, jacobian = self.task_error(q, target_position_world_m, target_rotation_world)
            if (
                np.linalg.norm(error[:3]) <= position_tolerance_m
                and np.linalg.norm(error[3:]) <= rotation_tolerance_rad
            ):
                return q, True
            q, _ = self._step(q, error, jacobian, dt_s)
        return q, False

"""Time-scaled TCP trajectories through a plan's waypoints, within the Gen3's limits.

Each leg from one pose to the next waypoint is a minimum-jerk profile (zero velocity and
acceleration at both ends: smooth at every keyframe), position along the straight line and
orientation along the great arc. Its duration is the shortest that keeps

* the TCP speed under ``max_speed_m_s`` (a minimum-jerk leg peaks at 1.875 D / T),
* its acceleration under ``max_acceleration_m_s2`` (peak 5.774 D / T^2),
* its angular rate under ``max_rate_rad_s``,
* every joint's speed, as a minimum-jerk profile of its whole travel over the leg, under
  ``joint_speed_fraction`` of its Gen3 speed limit, with the joint path predicted by the
  Pinocchio IK along the leg (which also keeps every joint inside its range: a leg the IK
  cannot follow within ``UNREACHABLE_M`` is refused as unreachable; closer misses are left to
  the arm, since the local IK stops a few millimetres short against a joint limit that the
  impedance-controlled arm slides along).

The joint term uses each joint's total travel, not its local peak rate: where a straight leg
passes near a wrist singularity (turning the tool down from the home pose does) two wrist
joints spin through a short stretch of the path, and timing the whole leg by that stretch would
slow it tenfold. There the slave controller's per-tick joint-rate scaling keeps every joint
within its limit, and the completer waits at the leg's end until the arm has arrived.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.autocomplete.differential_ik import DifferentialIK, IkParams
from agents.autocomplete.kinematics import ArmKinematics
from glovebox_env.errors import ConfigurationError
from glovebox_env.sim.spatial import FloatArray, Quat, Vec3, quat_error_world, quat_to_matrix, rotate_world
from glovebox_env.tasks.plans import Waypoint

#: Peak speed of a minimum-jerk leg per unit distance and duration.
MIN_JERK_PEAK_SPEED = 1.875
#: Peak acceleration of a minimum-jerk leg per unit distance and squared duration (10 / sqrt 3).
MIN_JERK_PEAK_ACCELERATION = 5.7735
#: IK miss beyond which a leg counts as out of reach [m].
UNREACHABLE_M = 0.03


class UnreachablePlanError(ConfigurationError):
    """A waypoint or leg lies outside what the arm can reach within its joint ranges."""


@dataclass(frozen=True)
class TrajectoryLimits:
    """Limits the assist's trajectories keep (below the Gen3's own 0.5 m/s, 100 deg/s).

    Attributes:
        max_speed_m_s: peak TCP speed [m/s].
        max_acceleration_m_s2: peak TCP acceleration [m/s^2].
        max_rate_rad_s: peak TCP angular rate [rad/s].
        joint_speed_fraction: share of each joint's speed limit a leg may ask for.
        min_duration_s: shortest leg [s].
        ik_samples: IK samples per leg for the joint-speed check.
    """

    max_speed_m_s: float = 0.25
    max_acceleration_m_s2: float = 0.8
    max_rate_rad_s: float = 1.0
    joint_speed_fraction: float = 0.8
    min_duration_s: float = 0.3
    ik_samples: int = 6


def minimum_jerk(tau: float) -> float:
    """Fraction of the way at normalised time ``tau`` in [0, 1] (clamped)."""
    tau = min(1.0, max(0.0, tau))
    return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))


@dataclass(frozen=True)
class Leg:
    """One minimum-jerk move to ``waypoint``.

    Attributes:
        start_position_world_m: where the leg starts [m].
        start_quat_world: its start orientation (w, x, y, z).
        waypoint: the goal, with gripper command and dwell.
        rotation_world_rad: rotation vector from start to goal orientation, world frame [rad].
        duration_s: time of the move, not counting the dwell [s].
    """

    start_position_world_m: Vec3
    start_quat_world: Quat
    waypoint: Waypoint
    rotation_world_rad: Vec3
    duration_s: float

    def pose_at(self, elapsed_s: float) -> tuple[Vec3, Quat]:
        """TCP target position [m] and orientation ``elapsed_s`` into the leg."""
        fraction = minimum_jerk(elapsed_s / self.duration_s)
        sx, sy, sz = self.start_position_world_m
        gx, gy, gz = self.waypoint.position_world_m
        position = (sx + fraction * (gx - sx), sy + fraction * (gy - sy), sz + fraction * (gz - sz))
        rx, ry, rz = self.rotation_world_rad
        orientation = rotate_world(self.start_quat_world, (fraction * rx, fraction * ry, fraction * rz))
        return position, orientation


class TrajectoryPlanner:
    """Turns waypoints into timed :class:`Leg` s (see the module docstring for the rules).

    Args:
        kinematics: the Pinocchio arm model (joint ranges and speed limits).
        limits: Cartesian and joint limits to keep.
    """

    def __init__(self, kinematics: ArmKinematics, *, limits: TrajectoryLimits | None = None) -> None:
        self.kinematics = kinematics
        self.limits = limits or TrajectoryLimits()
        self._joint_speed_rad_s = kinematics.speed_limit_rad_s * self.limits.joint_speed_fraction

    def plan(
        self,
        waypoints: list[Waypoint],
        *,
        start_position_world_m: Vec3,
        start_quat_world: Quat,
        joint_position_rad: FloatArray,
    ) -> list[Leg]:
        """Legs from the start pose through ``waypoints``; raises UnreachablePlanError."""
        # No posture pull: the minimum-norm joint motion, which is what the slave's Cartesian
        # impedance (with its weak null-space posture) does; a pull towards the start posture
        # can pin the prediction against a joint limit the real arm goes round.
        ik = DifferentialIK(
            self.kinematics, params=IkParams(speed_fraction=1.0, posture_gain_per_s=0.0, limit_margin_rad=0.0)
        )
        q = np.asarray(joint_position_rad, dtype=float)
        position, orientation = start_position_world_m, start_quat_world
        legs = []
        for index, waypoint in enumerate(waypoints):
            rotation = quat_error_world(waypoint.quat_world, orientation)
            leg = Leg(position, orientation, waypoint, rotation, 1.0)
            q, joint_duration = self._joint_path_duration(ik, q, leg, index)
            legs.append(Leg(position, orientation, waypoint, rotation, self._duration(leg, joint_duration)))
            position, orientation = waypoint.position_world_m, waypoint.quat_world
        return legs

    def _duration(self, leg: Leg, joint_duration_s: float) -> float:
        limits = self.limits
        distance = math.dist(leg.start_position_world_m, leg.waypoint.position_world_m)
        angle = math.sqrt(sum(component * component for component in leg.rotation_world_rad))
        return max(
            limits.min_duration_s,
            MIN_JERK_PEAK_SPEED * distance / limits.max_speed_m_s,
            math.sqrt(MIN_JERK_PEAK_ACCELERATION * distance / limits.max_acceleration_m_s2),
            MIN_JERK_PEAK_SPEED * angle / limits.max_rate_rad_s,
            joint_duration_s,
        )

    def _joint_path_duration(self, ik: DifferentialIK, q: FloatArray, leg: Leg, index: int) -> tuple[FloatArray, float]:
        """Follow the leg with the IK; the end joints and the duration the joint speeds allow."""
        samples = self.limits.ik_samples
        travel = np.zeros(7)  # |dq| summed along the leg [rad]
        for sample in range(1, samples + 1):
            position, orientation = leg.pose_at(_time_of_fraction(sample / samples))
            q_next, reached = ik.solve(
                q,
                target_position_world_m=np.asarray(position),
                target_rotation_world=quat_to_matrix(orientation),
                dt_s=0.05,
                max_steps=300,
                position_tolerance_m=5e-4,
                rotation_tolerance_rad=5e-3,
            )
            if not reached:
                error, _ = ik.task_error(q_next, np.asarray(position), quat_to_matrix(orientation))
                if np.linalg.norm(error[:3]) > UNREACHABLE_M:
                    raise UnreachablePlanError(
                        f"waypoint {index} {leg.waypoint.position_world_m} is out of reach within the joint ranges "
                        f"(IK stops {np.linalg.norm(error[:3]) * 1000:.0f} mm short)"
                    )
            travel += np.abs(q_next - q)
            q = q_next
        return q, MIN_JERK_PEAK_SPEED * float(np.max(travel / self._joint_speed_rad_s))


def _time_of_fraction(fraction: float) -> float:
    """Normalised time at which a minimum-jerk leg has covered ``fraction`` of the way."""
    low, high = 0.0, 1.0
    for _ in range(40):
        middle = 0.5 * (low + high)
        if minimum_jerk(middle) < fraction:
            low = middle
        else:
            high = middle
    return 0.5 * (low + high)

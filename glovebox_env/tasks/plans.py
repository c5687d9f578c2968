"""Task plans: task-space keyframes with gripper states, and the tool-down keyframe helper."""

from __future__ import annotations

from dataclasses import dataclass

from glovebox_env.sim.spatial import Vec3

#: TCP pointing down, fingers closing along world y: the pose for top grasps.
TOOL_DOWN_QUAT = (0.0, 1.0, 0.0, 0.0)


@dataclass(frozen=True)
class Waypoint:
    """A TCP goal with a gripper command, held for ``dwell_s`` once reached.

    Attributes:
        position_world_m: TCP goal, world frame [m], (3,).
        quat_world: TCP goal orientation (w, x, y, z), (4,).
        gripper_closure: 0 open to 1 closed, commanded from the start of this waypoint.
        dwell_s: time to hold after arriving [s].
        tolerance_m: arrival tolerance on position [m].
    """

    position_world_m: tuple[float, float, float]
    quat_world: tuple[float, float, float, float]
    gripper_closure: float
    dwell_s: float = 0.3
    tolerance_m: float = 0.01


def tool_down(position_world_m: Vec3, closure: float, *, dwell_s: float = 0.0, tolerance_m: float = 0.01) -> Waypoint:
    """A waypoint with the tool pointing down (:data:`TOOL_DOWN_QUAT`) at a TCP position, world frame [m].

    ``closure``: the gripper command, 0 open to 1 closed; ``dwell_s``: the hold once there [s];
    ``tolerance_m``: the arrival tolerance [m].
    """
    return Waypoint(position_world_m, TOOL_DOWN_QUAT, closure, dwell_s=dwell_s, tolerance_m=tolerance_m)

"""Task plans: task-space keyframes with gripper states."""

from __future__ import annotations

from dataclasses import dataclass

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

"""What a task's planner reads: the scene as a camera and the arm's sensors show it.

Poses of the arm, the canister and the probe, what the gripper holds, the fixed scene positions,
and what the task shows the operator (:class:`TaskDisplay`: the place point, the survey grid and
the cells already covered). Never a simulated operator's plan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, TypeVar

import numpy as np

from glovebox_env.sim.physics import GloveboxPhysics
from glovebox_env.sim.spatial import Quat, Vec3, quat, quat_dot, vec3
from glovebox_env.tasks.plans import TOOL_DOWN_QUAT
from glovebox_env.tasks.scene import SceneFacts

#: The TCP counts as pointing down within this angle of :data:`TOOL_DOWN_QUAT` [rad].
TOOL_DOWN_WITHIN_RAD = math.radians(20.0)


class TaskDisplay(NamedTuple):
    """What a task shows the operator besides the scene.

    Attributes:
        place_xy_m: the floor place point, world frame [m], (2,).
        grid_cell_centers_m: x centres (nx,) and y centres (ny,) of the survey grid [m]; None
            outside a grid survey.
        grid_visited: cells already surveyed, (ny, nx) booleans; None outside a grid survey.
    """

    place_xy_m: tuple[float, float]
    grid_cell_centers_m: tuple[np.ndarray, np.ndarray] | None = None
    grid_visited: np.ndarray | None = None


_Scene = TypeVar("_Scene", bound="PlanScene")


@dataclass(frozen=True)
class PlanScene:
    """A snapshot of the scene, world frame.

    Attributes:
        tcp_position_world_m: TCP position [m], (3,).
        tcp_quat_world: TCP orientation (w, x, y, z).
        held: the body in the gripper ("canister", "probe") or None.
        canister_position_world_m: canister base centre [m].
        canister_axis_world: the canister's own axis, base to top, as a world unit vector (3,).
        probe_position_world_m: probe origin (top of its head) [m].
        detector_offset_m: TCP minus the probe's detector [m] as the probe hangs now.
        facts: fixed scene positions (tray, holder, grid region).
        place_xy_m: the floor place point the task shows the operator [m], (2,).
        grid_cell_centers_m: x centres (nx,) and y centres (ny,) of the survey grid [m].
        grid_visited: cells already surveyed, (ny, nx) booleans; None outside a grid survey.
    """

    tcp_position_world_m: Vec3
    tcp_quat_world: Quat
    held: str | None
    canister_position_world_m: Vec3
    probe_position_world_m: Vec3
    detector_offset_m: Vec3
    facts: SceneFacts
    place_xy_m: tuple[float, float]
    grid_cell_centers_m: tuple[np.ndarray, np.ndarray] | None = None
    grid_visited: np.ndarray | None = None
    canister_axis_world: Vec3 = (0.0, 0.0, 1.0)

    @classmethod
    def from_physics(
        cls: type[_Scene], physics: GloveboxPhysics, *, held: str | None, facts: SceneFacts, display: TaskDisplay
    ) -> _Scene:
        """Read the scene off ``physics`` as of its last forward pass; ``held`` is the gripper's payload."""
        data = physics.data
        tcp = vec3(physics.tcp_position_view)
        detector = vec3(data.site("probe_detector").xpos)
        place = display.place_xy_m
        canister_rotation = data.body("canister").xmat  # row-major 3x3: the z axis is its third column
        return cls(
            tcp_position_world_m=tcp,
            tcp_quat_world=quat(physics.tcp_quat_view),
            held=held,
            canister_position_world_m=vec3(data.body("canister").xpos),
            probe_position_world_m=vec3(data.body("probe").xpos),
            detector_offset_m=(tcp[0] - detector[0], tcp[1] - detector[1], tcp[2] - detector[2]),
            facts=facts,
            place_xy_m=(float(place[0]), float(place[1])),
            grid_cell_centers_m=display.grid_cell_centers_m,
            grid_visited=display.grid_visited,
            canister_axis_world=(float(canister_rotation[2]), float(canister_rotation[5]), float(canister_rotation[8])),
        )

    @property
    def tool_down(self) -> bool:
        """The TCP points down within :data:`TOOL_DOWN_WITHIN_RAD` (ready for a top grasp)."""
        cos_half = abs(quat_dot(self.tcp_quat_world, TOOL_DOWN_QUAT))
        return 2.0 * math.acos(min(1.0, cos_half)) < TOOL_DOWN_WITHIN_RAD

    @property
    def canister_tilt_rad(self) -> float:
        """The canister's axis from vertical: 0 upright, pi/2 lying on its side [rad]."""
        return math.acos(max(-1.0, min(1.0, self.canister_axis_world[2])))

    def horizontal_distance_m(self, xy: tuple[float, float] | Vec3) -> float:
        """TCP's horizontal distance to a point [m]."""
        return math.hypot(self.tcp_position_world_m[0] - xy[0], self.tcp_position_world_m[1] - xy[1])

    def tcp_for_detector(self, detector_world_m: Vec3) -> Vec3:
        """Where the TCP goes to put the probe's detector at a point, as the probe hangs now [m]."""
        ox, oy, oz = self.detector_offset_m
        return (detector_world_m[0] + ox, detector_world_m[1] + oy, detector_world_m[2] + oz)

"""What the assist may see of the glovebox: the scene as a camera and the arm's sensors show it.

The completers plan from this and nothing else: poses of the arm, the canister and the probe,
what the gripper holds, the task's published goal (the place point an operator is shown) and
the survey display (cells and patches already covered). Never the simulated operator's plan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from glovebox_env.env import GloveboxEnv
from glovebox_env.sim.spatial import Quat, Vec3, quat, quat_dot, vec3
from glovebox_env.tasks.base import Task
from glovebox_env.tasks.manipulation import FLOOR_PLACE_XY_M
from glovebox_env.tasks.plans import TOOL_DOWN_QUAT
from glovebox_env.tasks.scene import SceneFacts
from glovebox_env.tasks.sequence import SequenceTask
from glovebox_env.tasks.surveys import GridSurveyTask


def _current_task(task: Task) -> Task:
    return task.current if isinstance(task, SequenceTask) else task


@dataclass(frozen=True)
class SceneState:
    """A snapshot of the scene, world frame.

    Attributes:
        tcp_position_world_m: TCP position [m], (3,).
        tcp_quat_world: TCP orientation (w, x, y, z).
        held: the body in the gripper ("canister", "probe") or None.
        canister_position_world_m: canister base centre [m].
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

    @classmethod
    def from_env(cls, env: GloveboxEnv) -> SceneState:
        """Read the state of ``env`` (the unwrapped Glovebox-v0) as it is now."""
        physics = env.physics
        data = physics.data
        task = _current_task(env.task)
        tcp = vec3(physics.tcp_position_view)
        detector = vec3(data.site("probe_detector").xpos)
        centers = visited = None
        if isinstance(task, GridSurveyTask):
            centers = task.survey.cell_centers_m()
            visited = task.survey.visited_cells().astype(bool)
        place = getattr(task, "place_xy", FLOOR_PLACE_XY_M)
        return cls(
            tcp_position_world_m=tcp,
            tcp_quat_world=quat(physics.tcp_quat_view),
            held=env.grasp.held_body(data),
            canister_position_world_m=vec3(data.body("canister").xpos),
            probe_position_world_m=vec3(data.body("probe").xpos),
            detector_offset_m=(tcp[0] - detector[0], tcp[1] - detector[1], tcp[2] - detector[2]),
            facts=getattr(task, "scene", None) or SceneFacts.from_model(physics.model),
            place_xy_m=(float(place[0]), float(place[1])),
            grid_cell_centers_m=centers,
            grid_visited=visited,
        )

    @property
    def tool_down(self) -> bool:
        """The TCP points down within 20 degrees (ready for a top grasp)."""
        cos_half = abs(quat_dot(self.tcp_quat_world, TOOL_DOWN_QUAT))
        return 2.0 * math.acos(min(1.0, cos_half)) < math.radians(20.0)

    def horizontal_distance_m(self, xy: tuple[float, float] | Vec3) -> float:
        """TCP's horizontal distance to a point [m]."""
        return math.hypot(self.tcp_position_world_m[0] - xy[0], self.tcp_position_world_m[1] - xy[1])

"""Plans that finish each of the seven tasks from the scene as it is now.

A plan is a list of :class:`~glovebox_env.tasks.plans.Waypoint` (TCP keyframes with gripper states);
:mod:`agents.autocomplete.trajectory` times it. Each planner looks at what is already done (is the object
held? is the tool down? is the TCP already above the grasp?) and plans only the rest, through
the scene's safe heights and vias: tool-down moves at travel height, vertical approaches to
grasp and place points, the front via when crossing the box past the base (straight across,
the elbow swings into the back wall), and, for the surveys, the probe's detector kept at its
stand-off distance.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from agents.autocomplete.scene_state import SceneState
from glovebox_env.errors import ConfigurationError
from glovebox_env.sim.spatial import Vec3
from glovebox_env.tasks.manipulation import PORT_MOUTH_XY_M
from glovebox_env.tasks.plans import TOOL_DOWN_QUAT, Waypoint
from glovebox_env.tasks.scene import (
    CANISTER_GRASP_HEIGHT_M,
    CANISTER_HEIGHT_M,
    CANISTER_RADIUS_M,
    FRONT_VIA_M,
    PROBE_GRASP_HEIGHT_M,
    REORIENT_POINT_M,
    TRAVEL_HEIGHT_M,
)
from glovebox_env.tasks.surveys import GRID_SURVEY_HEIGHT_M, RadiationSurveyTask

#: Height above the probe holder for moving the probe in and out [m].
PROBE_TRAVEL_HEIGHT_M = 0.44
#: Horizontal distance within which the TCP counts as above a grasp point [m].
ABOVE_RADIUS_M = 0.015
#: Time to close or open the gripper on an object [s].
GRIP_DWELL_S = 0.8
#: Dwell over each grid cell: longer than the probe's 0.1 s counting window, so every cell
#: gets a full reading for the dose map [s].
CELL_DWELL_S = 0.15
#: Canister survey: rings at these detector heights [m], eight stations per ring.
SURVEY_RING_HEIGHTS_M = (0.10, 0.065, 0.03)
SURVEY_STATIONS = 8
#: Closer than this (horizontally) to the holder, the probe goes straight there; from further
#: away it goes through the front via, as straight across the elbow meets the back wall [m].
HOLDER_DIRECT_RADIUS_M = 0.12


def _down(position: Vec3, closure: float, *, dwell_s: float = 0.0, tolerance_m: float = 0.01) -> Waypoint:
    return Waypoint(position, TOOL_DOWN_QUAT, closure, dwell_s=dwell_s, tolerance_m=tolerance_m)


def _reorient(state: SceneState, closure: float) -> list[Waypoint]:
    """Turn the tool down first, at a point clear of the walls, unless it already points down."""
    return [] if state.tool_down else [_down(REORIENT_POINT_M, closure, tolerance_m=0.02)]


def _grasp(state: SceneState, object_position: Vec3, grasp_height_m: float, approach_z_m: float) -> list[Waypoint]:
    """Open, come down vertically onto ``object_position`` + grasp height, close, lift."""
    x, y, z = object_position
    grasp_z = z + grasp_height_m
    plan = _reorient(state, 0.0)
    tcp_z = state.tcp_position_world_m[2]
    # Already above the grasp with room to come down: go straight down, else via the approach.
    if not (state.horizontal_distance_m((x, y)) < ABOVE_RADIUS_M and grasp_z - 0.005 < tcp_z < approach_z_m + 0.03):
        plan.append(_down((x, y, approach_z_m), 0.0))
    plan.append(_down((x, y, grasp_z), 0.0, dwell_s=0.2, tolerance_m=0.005))
    plan.append(_down((x, y, grasp_z), 1.0, dwell_s=GRIP_DWELL_S))
    plan.append(_down((x, y, approach_z_m), 1.0, dwell_s=0.2))
    return plan


def _place(
    xy: tuple[float, float], place_z_m: float, retreat_z_m: float, *, start_m: Vec3 | None = None
) -> list[Waypoint]:
    """With the object held: above ``xy``, down to ``place_z_m``, let go, straight up.

    ``start_m``: where the TCP is when this part begins, if known; already above ``xy`` on the
    way down, it goes straight on down instead of back up first.
    """
    x, y = xy
    on_the_way_down = (
        start_m is not None
        and math.hypot(start_m[0] - x, start_m[1] - y) < ABOVE_RADIUS_M
        and place_z_m - 0.005 < start_m[2] < retreat_z_m + 0.03
    )
    above = [] if on_the_way_down else [_down((x, y, retreat_z_m), 1.0)]
    return [
        *above,
        _down((x, y, place_z_m), 1.0, dwell_s=0.3, tolerance_m=0.005),
        _down((x, y, place_z_m), 0.0, dwell_s=0.6),
        _down((x, y, retreat_z_m), 0.0),
    ]


def _rise_to(state: SceneState, z_m: float, closure: float) -> list[Waypoint]:
    """Straight up to ``z_m`` where the TCP is lower (clear of what it is next to), else nothing."""
    x, y, z = state.tcp_position_world_m
    return [_down((x, y, z_m), closure)] if z < z_m - 0.02 else []


def _canister_grasp(state: SceneState, approach_z_m: float) -> list[Waypoint]:
    return _grasp(state, state.canister_position_world_m, CANISTER_GRASP_HEIGHT_M, approach_z_m)


def plan_post_in(state: SceneState) -> list[Waypoint]:
    """1. Grasp the canister on the port tray and lift it to travel height."""
    x, y, _ = state.canister_position_world_m
    if state.held == "canister":
        return [_down((x, y, TRAVEL_HEIGHT_M), 1.0, dwell_s=0.5)]
    return _canister_grasp(state, TRAVEL_HEIGHT_M)


def plan_place_floor(state: SceneState) -> list[Waypoint]:
    """2. Set the canister down upright at the place point and let go (re-grasping it if dropped)."""
    if state.held == "canister":
        return _place(state.place_xy_m, CANISTER_GRASP_HEIGHT_M + 0.005, 0.28, start_m=state.tcp_position_world_m)
    return _canister_grasp(state, 0.30) + _place(state.place_xy_m, CANISTER_GRASP_HEIGHT_M + 0.005, 0.28)


def plan_grasp_sensor(state: SceneState) -> list[Waypoint]:
    """3. Grasp the probe in its holder and lift it out of the cup."""
    x, y, _ = state.probe_position_world_m
    if state.held == "probe":
        return [_down((x, y, PROBE_TRAVEL_HEIGHT_M), 1.0, dwell_s=0.3)]
    return _grasp(state, state.probe_position_world_m, PROBE_GRASP_HEIGHT_M, PROBE_TRAVEL_HEIGHT_M)


def plan_return_sensor(state: SceneState) -> list[Waypoint]:
    """5. Bring the held probe back to the holder, lower it into the cup, let go, rise."""
    hx, hy, hz = state.facts.holder_slot_m
    if state.held != "probe":
        plan = _grasp(state, state.probe_position_world_m, PROBE_GRASP_HEIGHT_M, PROBE_TRAVEL_HEIGHT_M)
        from_xy = state.probe_position_world_m
    else:
        plan = _rise_to(state, 0.30, 1.0)
        from_xy = state.tcp_position_world_m
    if math.hypot(from_xy[0] - hx, from_xy[1] - hy) > HOLDER_DIRECT_RADIUS_M:
        plan.append(_down(FRONT_VIA_M, 1.0, tolerance_m=0.03))
    start = state.tcp_position_world_m if not plan else None
    return plan + _place((hx, hy), hz + PROBE_GRASP_HEIGHT_M + 0.004, PROBE_TRAVEL_HEIGHT_M, start_m=start)


def plan_post_out(state: SceneState) -> list[Waypoint]:
    """6. Pick the canister up (unless held), carry it to the port mouth, set it on the tray."""
    plan = [] if state.held == "canister" else _canister_grasp(state, 0.36)
    mx, my = PORT_MOUTH_XY_M
    plan.append(_down((mx - 0.05, my, TRAVEL_HEIGHT_M), 1.0))
    place_z = state.facts.tray_top_z_m + CANISTER_GRASP_HEIGHT_M + 0.005
    place = _place((mx, my), place_z, TRAVEL_HEIGHT_M)
    # The last approach and retreat keep 5 cm off the port mouth, as an operator does.
    return plan + place[1:3] + [_down((mx - 0.05, my, TRAVEL_HEIGHT_M), 0.0)]


def _tcp_for_detector(state: SceneState, detector: Vec3) -> Vec3:
    ox, oy, oz = state.detector_offset_m
    return (detector[0] + ox, detector[1] + oy, detector[2] + oz)


def plan_radiation_survey(state: SceneState) -> list[Waypoint]:
    """4. Ring the canister with the probe's detector at three heights, at its stand-off."""
    x, y, _ = state.canister_position_world_m
    ring = CANISTER_RADIUS_M + RadiationSurveyTask.STANDOFF_M
    over_top = CANISTER_HEIGHT_M + 0.06
    plan = _rise_to(state, _tcp_for_detector(state, (x, y, over_top))[2], 1.0)
    if state.tcp_position_world_m[0] < FRONT_VIA_M[0] - 0.05:
        # Coming from the holder's side: across in front of the base.
        plan.append(_down(FRONT_VIA_M, 1.0, tolerance_m=0.03))
    # Start the rings at the station nearest the probe; out and down beside the canister,
    # never across its rim.
    tx, ty, _ = state.tcp_position_world_m
    start = math.atan2(ty - y, tx - x)
    plan.append(
        _down(_tcp_for_detector(state, (x + ring * math.cos(start), y + ring * math.sin(start), over_top)), 1.0)
    )
    angles = start + np.linspace(0.0, 2.0 * math.pi, SURVEY_STATIONS + 1)
    for level, height in enumerate(SURVEY_RING_HEIGHTS_M):
        for angle in angles if level % 2 == 0 else angles[::-1]:
            detector = (x + ring * math.cos(angle), y + ring * math.sin(angle), height)
            plan.append(_down(_tcp_for_detector(state, detector), 1.0, tolerance_m=0.012))
    last = float(angles[-1] if len(SURVEY_RING_HEIGHTS_M) % 2 else angles[0])
    plan.append(_down(_tcp_for_detector(state, (x + ring * math.cos(last), y + ring * math.sin(last), over_top)), 1.0))
    return plan


def plan_grid_survey(state: SceneState) -> list[Waypoint]:
    """7. Raster the cells not yet surveyed at survey height, dwelling over each for a reading.

    Rows go in boustrophedon order from the end row nearer the detector, each from its nearer end.
    """
    if state.grid_cell_centers_m is None or state.grid_visited is None:
        raise ConfigurationError("the grid survey plan needs the survey grid (grid_survey task)")
    xs, ys = state.grid_cell_centers_m
    visited = state.grid_visited
    tx, ty, _ = state.tcp_position_world_m
    ox, oy, _ = state.detector_offset_m
    detector_x, detector_y = tx - ox, ty - oy
    rows = [row for row in range(len(ys)) if not visited[row].all()]
    if rows and abs(float(ys[rows[-1]]) - detector_y) < abs(float(ys[rows[0]]) - detector_y):
        rows.reverse()
    plan: list[Waypoint] = []
    x_now = detector_x
    for row in rows:
        columns = list(range(len(xs)))
        if abs(float(xs[-1]) - x_now) < abs(float(xs[0]) - x_now):
            columns.reverse()
        for column in columns:
            detector = (float(xs[column]), float(ys[row]), GRID_SURVEY_HEIGHT_M)
            plan.append(_down(_tcp_for_detector(state, detector), 1.0, dwell_s=CELL_DWELL_S, tolerance_m=0.012))
        x_now = float(xs[columns[-1]])
    return plan


PLANNERS: dict[str, Callable[[SceneState], list[Waypoint]]] = {
    "post_in": plan_post_in,
    "place_floor": plan_place_floor,
    "grasp_sensor": plan_grasp_sensor,
    "radiation_survey": plan_radiation_survey,
    "return_sensor": plan_return_sensor,
    "post_out": plan_post_out,
    "grid_survey": plan_grid_survey,
}


def plan_rest(task: str, state: SceneState) -> list[Waypoint]:
    """Waypoints that finish ``task`` from ``state``; an unknown task lists the valid ones."""
    if task not in PLANNERS:
        raise ConfigurationError(f"no completer for task {task!r}; completers exist for {sorted(PLANNERS)}")
    return PLANNERS[task](state)

"""The pieces the tasks' planners share: turning the tool down, a top grasp, a set-down, a rise.

All keyframes keep the tool pointing down (:func:`~glovebox_env.tasks.plans.tool_down`); moves go
through the scene's safe heights, and grasps and set-downs come down vertically. Each piece takes
the task's :class:`~glovebox_env.tasks.plan_style.PlanStyle`: from the scene, it leaves out what
is already done.
"""

from __future__ import annotations

import math

from glovebox_env.sim.spatial import Vec3
from glovebox_env.tasks.plan_scene import PlanScene
from glovebox_env.tasks.plan_style import PlanStyle
from glovebox_env.tasks.plans import Waypoint, tool_down
from glovebox_env.tasks.scene import REORIENT_POINT_M

#: Horizontal distance within which the TCP counts as above a grasp or place point [m].
ABOVE_RADIUS_M = 0.015
#: Above a point, the TCP counts as on its way down from this far below the target height...
DESCENT_BELOW_M = 0.005
#: ...to this far above the height it would come down from [m].
DESCENT_ABOVE_M = 0.03
#: The TCP rises first where it is lower than the height it rises to by more than this [m].
RISE_MARGIN_M = 0.02
#: Arrival tolerance at the reorientation point, at a via, and at a grasp or set-down point [m].
REORIENT_TOLERANCE_M = 0.02
VIA_TOLERANCE_M = 0.03
CONTACT_TOLERANCE_M = 0.005
#: Time to close the gripper on an object, to hold a lift, to settle an object set down before
#: letting go, and to open the gripper on it [s].
GRIP_DWELL_S = 0.8
LIFT_DWELL_S = 0.2
SET_DOWN_DWELL_S = 0.3
RELEASE_DWELL_S = 0.6


def on_the_way_down(tcp_world_m: Vec3, xy: tuple[float, float], low_z_m: float, high_z_m: float) -> bool:
    """The TCP is above ``xy`` between ``low_z_m`` (the target) and ``high_z_m`` (the approach) [m]."""
    near = math.hypot(tcp_world_m[0] - xy[0], tcp_world_m[1] - xy[1]) < ABOVE_RADIUS_M
    return near and low_z_m - DESCENT_BELOW_M < tcp_world_m[2] < high_z_m + DESCENT_ABOVE_M


def reorient(scene: PlanScene, style: PlanStyle, closure: float) -> list[Waypoint]:
    """Turn the tool down first, at a point clear of the walls (from the scene: unless it points down)."""
    if style.from_scene and scene.tool_down:
        return []
    return [tool_down(REORIENT_POINT_M, closure, dwell_s=style.pause_s, tolerance_m=REORIENT_TOLERANCE_M)]


def via(position_world_m: Vec3, closure: float) -> Waypoint:
    """A point to pass through on the way (no hold, a loose tolerance) [m]."""
    return tool_down(position_world_m, closure, tolerance_m=VIA_TOLERANCE_M)


def grasp(
    scene: PlanScene,
    style: PlanStyle,
    object_position_world_m: Vec3,
    *,
    grasp_height_m: float,
    approach_z_m: float,
    lift_z_m: float,
    lift_dwell_s: float = LIFT_DWELL_S,
    setback_x_m: float = 0.0,
) -> list[Waypoint]:
    """Open, come down vertically onto the object's position + ``grasp_height_m``, close, lift.

    The approach is at ``approach_z_m`` above the object, ``setback_x_m`` short of it along -x
    (from the scene: left out when the TCP is already on its way down there); the lift goes
    straight up to ``lift_z_m`` and holds ``lift_dwell_s`` [m, s].
    """
    x, y, z = object_position_world_m
    grasp_z = z + grasp_height_m
    plan = reorient(scene, style, 0.0)
    if not (style.from_scene and on_the_way_down(scene.tcp_position_world_m, (x, y), grasp_z, approach_z_m)):
        plan.append(tool_down((x - setback_x_m, y, approach_z_m), 0.0, dwell_s=style.pause_s))
    plan.append(tool_down((x, y, grasp_z), 0.0, dwell_s=style.settle_s, tolerance_m=CONTACT_TOLERANCE_M))
    plan.append(tool_down((x, y, grasp_z), 1.0, dwell_s=GRIP_DWELL_S))
    plan.append(tool_down((x, y, lift_z_m), 1.0, dwell_s=lift_dwell_s))
    return plan


def pick_up(
    scene: PlanScene,
    style: PlanStyle,
    body: str,
    *,
    grasp_height_m: float,
    travel_z_m: float,
    hold_s: float,
    setback_x_m: float = 0.0,
) -> list[Waypoint]:
    """Grasp ``body`` (``"canister"`` or ``"probe"``) where it lies and lift it to ``travel_z_m`` [m].

    From the scene with ``body`` already held, only the lift. ``hold_s`` is the hold after the
    lift where the style holds it (:attr:`PlanStyle.hold_lift`), else :data:`LIFT_DWELL_S` [s];
    ``setback_x_m`` as for :func:`grasp`.
    """
    position = scene.canister_position_world_m if body == "canister" else scene.probe_position_world_m
    x, y, _ = position
    if style.from_scene and scene.held == body:
        return [tool_down((x, y, travel_z_m), 1.0, dwell_s=hold_s)]
    return grasp(
        scene,
        style,
        position,
        grasp_height_m=grasp_height_m,
        approach_z_m=travel_z_m,
        lift_z_m=travel_z_m,
        lift_dwell_s=hold_s if style.hold_lift else LIFT_DWELL_S,
        setback_x_m=setback_x_m,
    )


def set_down(xy: tuple[float, float], z_m: float, *, tolerance_m: float = CONTACT_TOLERANCE_M) -> list[Waypoint]:
    """With the object held: down to the TCP height ``z_m`` over ``xy``, settle, let go [m]."""
    x, y = xy
    return [
        tool_down((x, y, z_m), 1.0, dwell_s=SET_DOWN_DWELL_S, tolerance_m=tolerance_m),
        tool_down((x, y, z_m), 0.0, dwell_s=RELEASE_DWELL_S),
    ]


def place(
    style: PlanStyle,
    xy: tuple[float, float],
    *,
    place_z_m: float,
    retreat_z_m: float,
    approach_z_m: float | None = None,
    approach_dwell_s: float = 0.0,
    tolerance_m: float = CONTACT_TOLERANCE_M,
    start_m: Vec3 | None = None,
) -> list[Waypoint]:
    """With the object held: above ``xy`` at ``approach_z_m``, down to ``place_z_m``, let go, up to ``retreat_z_m``.

    ``approach_z_m`` defaults to the retreat height. ``start_m``: where the TCP is when this part
    begins, if known (from the scene); already above ``xy`` on the way down, it goes straight on
    down instead of back up first [m].
    """
    x, y = xy
    approach_z = retreat_z_m if approach_z_m is None else approach_z_m
    descending = style.from_scene and start_m is not None and on_the_way_down(start_m, xy, place_z_m, retreat_z_m)
    above = [] if descending else [tool_down((x, y, approach_z), 1.0, dwell_s=approach_dwell_s)]
    return [
        *above,
        *set_down(xy, place_z_m, tolerance_m=tolerance_m),
        tool_down((x, y, retreat_z_m), 0.0, dwell_s=style.pause_s),
    ]


def rise_to(scene: PlanScene, z_m: float, closure: float) -> list[Waypoint]:
    """Straight up to ``z_m`` where the TCP is lower (clear of what it is next to), else nothing [m]."""
    x, y, z = scene.tcp_position_world_m
    return [tool_down((x, y, z_m), closure)] if z < z_m - RISE_MARGIN_M else []

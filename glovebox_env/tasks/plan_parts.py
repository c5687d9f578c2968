"""The pieces the tasks' planners share: turning the tool down, a grasp, a set-down, a rise.

Keyframes keep the tool pointing down (:func:`~glovebox_env.tasks.plans.tool_down`); moves go
through the scene's safe heights, and grasps and set-downs come down vertically. A canister
standing up is grasped from the top at any yaw; one lying on its side (:func:`canister_grasp`)
across its middle, the tool turned about vertical so the fingers close square to its axis, and
held so, it is stood up in the air with the tool turned to point sideways
(:class:`CanisterTurn`) before it is set down. Each piece takes the task's
:class:`~glovebox_env.tasks.plan_style.PlanStyle`: from the scene, it leaves out what is already
done.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from glovebox_env.sim.spatial import Quat, Vec3, quat_from_rotvec, quat_multiply, quat_to_matrix
from glovebox_env.tasks.plan_scene import PlanScene
from glovebox_env.tasks.plan_style import PlanStyle
from glovebox_env.tasks.plans import TOOL_DOWN_QUAT, Waypoint, tool_down
from glovebox_env.tasks.scene import (
    CANISTER_GRASP_HEIGHT_M,
    CANISTER_HEIGHT_M,
    CANISTER_RADIUS_M,
    REORIENT_POINT_M,
)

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
#: The canister is set down with its base (lying: its lowest point) this much above the surface [m].
CANISTER_SET_DOWN_CLEARANCE_M = 0.005
#: Time to close the gripper on an object, to hold a lift, to settle an object set down before
#: letting go, and to open the gripper on it [s].
GRIP_DWELL_S = 0.8
LIFT_DWELL_S = 0.2
SET_DOWN_DWELL_S = 0.3
RELEASE_DWELL_S = 0.6
#: A canister tilted further than this from upright is grasped from its side [rad]: a top grasp
#: over its base would close on nothing.
SIDE_GRASP_FROM_TILT_RAD = math.radians(60.0)
#: Side grasp: the palm (3 cm above the TCP, 2 cm either side of it along the canister's axis)
#: stays this far clear of the canister's top surface, and the TCP at least this far above the
#: axis, so the finger pads (2.7 cm down from the TCP) close across the middle [m].
SIDE_GRASP_PALM_CLEARANCE_M = 0.005
SIDE_GRASP_MIN_ABOVE_AXIS_M = 0.01
_PALM_ABOVE_TCP_M = 0.03
_PALM_HALF_LENGTH_M = 0.02
#: Side grasp: the pads (2.2 cm wide) close at least this far in from either end of the canister,
#: and the TCP stays this far inside the glovebox's walls (the gripper is 4 cm in radius), so a
#: canister lying half in the posting port is grasped nearer its inner end [m].
SIDE_GRASP_END_MARGIN_M = 0.015
SIDE_GRASP_WALL_MARGIN_M = 0.05
#: A canister stood up in the grip is set down only with the TCP this far above its base: the
#: gripper, pointing sideways, is 4 cm in radius. Held lower (near its base, as a canister lying
#: half in the posting port can only be held), it is first laid down in the open and grasped
#: again across its middle (:func:`lay_down_and_regrip`) [m].
STAND_UP_MIN_TCP_ABOVE_BASE_M = 0.055
#: Where the tool points (about vertical, from +x) once it has stood a held canister up: to the
#: operator's right, the way the Gen3 turns its wrist within its joint limits both over the floor
#: place point and at the port mouth (a turn away from the arm's base runs joint 4 into its limit)
#: [rad].
STOOD_TOOL_HEADING_RAD = 0.0
#: The glovebox interior, world frame: x and y half-extents [m] (glovebox.xml).
_INTERIOR_HALF_X_M = 0.60
_INTERIOR_HALF_Y_M = 0.40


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
    yaw_rad: float = 0.0,
) -> list[Waypoint]:
    """Open, come down vertically onto the object's position + ``grasp_height_m``, close, lift.

    The approach is at ``approach_z_m`` above the object, ``setback_x_m`` short of it along -x
    (from the scene: left out when the TCP is already on its way down there); the lift goes
    straight up to ``lift_z_m`` and holds ``lift_dwell_s`` [m, s]. ``yaw_rad`` turns the tool
    about vertical from approach to lift, so the fingers close along world y turned by it [rad].
    """
    x, y, z = object_position_world_m
    grasp_z = z + grasp_height_m
    plan: list[Waypoint] = []
    if not (style.from_scene and on_the_way_down(scene.tcp_position_world_m, (x, y), grasp_z, approach_z_m)):
        plan.append(tool_down((x - setback_x_m, y, approach_z_m), 0.0, dwell_s=style.pause_s))
    plan.append(tool_down((x, y, grasp_z), 0.0, dwell_s=style.settle_s, tolerance_m=CONTACT_TOLERANCE_M))
    plan.append(tool_down((x, y, grasp_z), 1.0, dwell_s=GRIP_DWELL_S))
    plan.append(tool_down((x, y, lift_z_m), 1.0, dwell_s=lift_dwell_s))
    if yaw_rad != 0.0:
        plan = turned(plan, quat_multiply(quat_from_rotvec((0.0, 0.0, yaw_rad)), TOOL_DOWN_QUAT))
    return reorient(scene, style, 0.0) + plan


def side_grasp_pose(scene: PlanScene) -> tuple[Vec3, float]:
    """Where a side grasp of a lying canister closes: (TCP position world [m], tool yaw [rad]).

    The TCP is over the middle of the canister's axis (or, where the middle lies too close to a
    wall, the point of the axis nearest it that does not), high enough that the palm clears the
    canister's top surface (which rises along a tilted axis); the tool's yaw, within +-pi/2,
    lines the fingers' closing direction up square to the axis seen from above.
    """
    bx, by, bz = scene.canister_position_world_m
    ax, ay, az = scene.canister_axis_world
    limit_x = _INTERIOR_HALF_X_M - SIDE_GRASP_WALL_MARGIN_M
    limit_y = _INTERIOR_HALF_Y_M - SIDE_GRASP_WALL_MARGIN_M

    def badness(along_m: float) -> tuple[float, float]:
        # How far outside the walls' margin, then how far off the middle.
        x, y = bx + along_m * ax, by + along_m * ay
        outside = max(0.0, abs(x) - limit_x) + max(0.0, abs(y) - limit_y)
        return outside, abs(along_m - 0.5 * CANISTER_HEIGHT_M)

    ends = np.linspace(SIDE_GRASP_END_MARGIN_M, CANISTER_HEIGHT_M - SIDE_GRASP_END_MARGIN_M, 31)
    along = float(min(ends, key=badness))
    middle = (bx + along * ax, by + along * ay, bz + along * az)
    sin_tilt = max(math.sin(scene.canister_tilt_rad), 1e-6)
    # Top surface above the axis, plus the rise of a tilted axis under the palm's half-length.
    surface_above_axis_m = CANISTER_RADIUS_M / sin_tilt + _PALM_HALF_LENGTH_M * abs(az) / sin_tilt
    above_axis_m = max(
        SIDE_GRASP_MIN_ABOVE_AXIS_M, surface_above_axis_m + SIDE_GRASP_PALM_CLEARANCE_M - _PALM_ABOVE_TCP_M
    )
    yaw = math.atan2(ay, ax)
    if yaw > math.pi / 2:
        yaw -= math.pi
    elif yaw < -math.pi / 2:
        yaw += math.pi
    return (middle[0], middle[1], middle[2] + above_axis_m), yaw


class CanisterTurn(NamedTuple):
    """How a canister held lying is stood up in the air before it is set down.

    Attributes:
        quat_world: the tool's orientation (w, x, y, z) with the canister's axis vertical, base
            down: the tool then points sideways, along :data:`STOOD_TOOL_HEADING_RAD`.
        base_from_tcp_m: the canister's base centre relative to the TCP once turned, world [m].
    """

    quat_world: Quat
    base_from_tcp_m: Vec3

    @property
    def stands_clear(self) -> bool:
        """The grip is high enough up the stood canister for the sideways gripper to clear the surface it goes on."""
        return -self.base_from_tcp_m[2] >= STAND_UP_MIN_TCP_ABOVE_BASE_M


def canister_turn(tool_quat_world: Quat, canister_axis_world: Vec3, base_from_tcp_m: Vec3) -> CanisterTurn:
    """The tool's turn that stands a held canister up, from how it is held now.

    ``tool_quat_world``: the tool's orientation; ``canister_axis_world``: the canister's axis,
    base to top, unit (3,); ``base_from_tcp_m``: its base centre relative to the TCP, world [m].
    The smallest turn that brings the axis up, then a turn about vertical that points the tool
    along :data:`STOOD_TOOL_HEADING_RAD`.
    """
    ax, ay, az = canister_axis_world
    # axis x up: the rotation axis; its length is the sine of the angle to turn through.
    cx, cy = ay, -ax
    sine = math.hypot(cx, cy)
    angle = math.atan2(sine, az)
    stand = quat_from_rotvec((0.0, 0.0, 0.0) if sine < 1e-9 else (cx / sine * angle, cy / sine * angle, 0.0))
    pointing = quat_to_matrix(quat_multiply(stand, tool_quat_world))[:, 2]
    heading = STOOD_TOOL_HEADING_RAD - math.atan2(pointing[1], pointing[0])
    turn = quat_multiply(quat_from_rotvec((0.0, 0.0, heading)), stand)
    base = quat_to_matrix(turn) @ np.asarray(base_from_tcp_m)
    return CanisterTurn(quat_multiply(turn, tool_quat_world), (float(base[0]), float(base[1]), float(base[2])))


def held_canister_turn(scene: PlanScene) -> CanisterTurn | None:
    """The turn that stands up the canister the gripper holds lying (a side grasp); None if not so held."""
    if scene.held != "canister" or scene.canister_tilt_rad <= SIDE_GRASP_FROM_TILT_RAD:
        return None
    tcp, base = scene.tcp_position_world_m, scene.canister_position_world_m
    base_from_tcp = (base[0] - tcp[0], base[1] - tcp[1], base[2] - tcp[2])
    return canister_turn(scene.tcp_quat_world, scene.canister_axis_world, base_from_tcp)


def lying_canister_turn(scene: PlanScene) -> CanisterTurn | None:
    """The turn a side grasp of the canister lying in ``scene`` will need once it holds it; None if it stands."""
    if scene.held == "canister" or scene.canister_tilt_rad <= SIDE_GRASP_FROM_TILT_RAD:
        return None
    tcp, yaw = side_grasp_pose(scene)
    base = scene.canister_position_world_m
    tool = quat_multiply(quat_from_rotvec((0.0, 0.0, yaw)), TOOL_DOWN_QUAT)
    base_from_tcp = (base[0] - tcp[0], base[1] - tcp[1], base[2] - tcp[2])
    return canister_turn(tool, scene.canister_axis_world, base_from_tcp)


def lay_down_and_regrip(
    scene: PlanScene,
    style: PlanStyle,
    *,
    down_xy_m: tuple[float, float],
    clear_z_m: float,
) -> tuple[list[Waypoint], CanisterTurn | None]:
    """For a canister held lying too near its base to stand up: lay it down, grasp it across its middle.

    The canister goes down lying, as it is held, with its middle over ``down_xy_m`` on the floor;
    the gripper opens and rises to ``clear_z_m``, then grasps it again across its middle, where
    it will lie, and lifts it back to ``clear_z_m``. Returns the keyframes and the turn that then
    stands the canister up (:func:`canister_turn`) [m].
    """
    tcp, base = scene.tcp_position_world_m, scene.canister_position_world_m
    ax, ay, az = scene.canister_axis_world
    half = 0.5 * CANISTER_HEIGHT_M
    middle_from_tcp = (base[0] - tcp[0] + half * ax, base[1] - tcp[1] + half * ay, base[2] - tcp[2] + half * az)
    lowest_below_middle_m = half * abs(az) + CANISTER_RADIUS_M * math.sqrt(max(0.0, 1.0 - az * az))
    release_xy = (down_xy_m[0] - middle_from_tcp[0], down_xy_m[1] - middle_from_tcp[1])
    release_z = lowest_below_middle_m - middle_from_tcp[2] + CANISTER_SET_DOWN_CLEARANCE_M
    lay_down = place(style, release_xy, place_z_m=release_z, retreat_z_m=clear_z_m, quat_world=scene.tcp_quat_world)
    # Where it will lie: flat on the floor, its middle at down_xy_m, its axis as held seen from above.
    heading = math.atan2(ay, ax)
    flat_axis = (math.cos(heading), math.sin(heading), 0.0)
    lying = replace(
        scene,
        held=None,
        tcp_position_world_m=(release_xy[0], release_xy[1], clear_z_m),
        tcp_quat_world=scene.tcp_quat_world,
        canister_position_world_m=(
            down_xy_m[0] - half * flat_axis[0],
            down_xy_m[1] - half * flat_axis[1],
            CANISTER_RADIUS_M,
        ),
        canister_axis_world=flat_axis,
    )
    # Planned from where the gripper will be, tool still down: no trip to the reorientation point.
    regrip = canister_grasp(lying, replace(style, from_scene=True), approach_z_m=clear_z_m, lift_z_m=clear_z_m)
    return lay_down + regrip, lying_canister_turn(lying)


def canister_grasp(
    scene: PlanScene,
    style: PlanStyle,
    *,
    approach_z_m: float,
    lift_z_m: float,
    lift_dwell_s: float = LIFT_DWELL_S,
    setback_x_m: float = 0.0,
) -> list[Waypoint]:
    """:func:`grasp` of the canister as it stands: from the top, or from its side where it lies.

    A canister tilted beyond :data:`SIDE_GRASP_FROM_TILT_RAD` (fallen over) is grasped across its
    middle (:func:`side_grasp_pose`), from straight above, with no setback; otherwise from the
    top over its base, :data:`~glovebox_env.tasks.scene.CANISTER_GRASP_HEIGHT_M` up [m].
    """
    if scene.canister_tilt_rad <= SIDE_GRASP_FROM_TILT_RAD:
        position, height_m, yaw = scene.canister_position_world_m, CANISTER_GRASP_HEIGHT_M, 0.0
    else:
        tcp, yaw = side_grasp_pose(scene)
        position, height_m, setback_x_m = (tcp[0], tcp[1], 0.0), tcp[2], 0.0
    return grasp(
        scene,
        style,
        position,
        grasp_height_m=height_m,
        approach_z_m=approach_z_m,
        lift_z_m=lift_z_m,
        lift_dwell_s=lift_dwell_s,
        setback_x_m=setback_x_m,
        yaw_rad=yaw,
    )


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
    lift_dwell_s = hold_s if style.hold_lift else LIFT_DWELL_S
    if body == "canister":
        return canister_grasp(
            scene,
            style,
            approach_z_m=travel_z_m,
            lift_z_m=travel_z_m,
            lift_dwell_s=lift_dwell_s,
            setback_x_m=setback_x_m,
        )
    return grasp(
        scene,
        style,
        position,
        grasp_height_m=grasp_height_m,
        approach_z_m=travel_z_m,
        lift_z_m=travel_z_m,
        lift_dwell_s=lift_dwell_s,
        setback_x_m=setback_x_m,
    )


def set_down(
    xy: tuple[float, float],
    z_m: float,
    *,
    tolerance_m: float = CONTACT_TOLERANCE_M,
    quat_world: Quat = TOOL_DOWN_QUAT,
) -> list[Waypoint]:
    """With the object held: down to the TCP height ``z_m`` over ``xy``, settle, let go [m].

    ``quat_world``: the tool's orientation throughout (tool down unless a canister held lying
    has been stood up, :class:`CanisterTurn`).
    """
    x, y = xy
    plan = [
        tool_down((x, y, z_m), 1.0, dwell_s=SET_DOWN_DWELL_S, tolerance_m=tolerance_m),
        tool_down((x, y, z_m), 0.0, dwell_s=RELEASE_DWELL_S),
    ]
    return turned(plan, quat_world)


def turned(plan: list[Waypoint], quat_world: Quat) -> list[Waypoint]:
    """``plan`` with every keyframe at the tool orientation ``quat_world`` (w, x, y, z)."""
    if quat_world == TOOL_DOWN_QUAT:
        return plan
    return [replace(waypoint, quat_world=quat_world) for waypoint in plan]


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
    quat_world: Quat = TOOL_DOWN_QUAT,
) -> list[Waypoint]:
    """With the object held: above ``xy`` at ``approach_z_m``, down to ``place_z_m``, let go, up to ``retreat_z_m``.

    ``approach_z_m`` defaults to the retreat height. ``start_m``: where the TCP is when this part
    begins, if known (from the scene); already above ``xy`` on the way down, it goes straight on
    down instead of back up first [m]. ``quat_world``: the tool's orientation throughout, as
    for :func:`set_down`.
    """
    x, y = xy
    approach_z = retreat_z_m if approach_z_m is None else approach_z_m
    descending = style.from_scene and start_m is not None and on_the_way_down(start_m, xy, place_z_m, retreat_z_m)
    above = [] if descending else [tool_down((x, y, approach_z), 1.0, dwell_s=approach_dwell_s)]
    plan = [
        *above,
        *set_down(xy, place_z_m, tolerance_m=tolerance_m),
        tool_down((x, y, retreat_z_m), 0.0, dwell_s=style.pause_s),
    ]
    return turned(plan, quat_world)


def rise_to(scene: PlanScene, z_m: float, closure: float, *, quat_world: Quat = TOOL_DOWN_QUAT) -> list[Waypoint]:
    """Straight up to ``z_m`` where the TCP is lower (clear of what it is next to), else nothing [m].

    ``quat_world``: the tool's orientation on the way up (tool down unless given).
    """
    x, y, z = scene.tcp_position_world_m
    return turned([tool_down((x, y, z_m), closure)], quat_world) if z < z_m - RISE_MARGIN_M else []

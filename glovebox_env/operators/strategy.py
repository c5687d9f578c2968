"""A person's own way through a task's plan: yaw, via points, reorientation, parking, errors.

The task's nominal plan is the way a regular operator goes (:mod:`glovebox_env.tasks.plan_style`).
A varied one (:class:`~glovebox_env.operators.variability.TrialHabits`) goes its own way through
the same keyframes: it holds the tool at its own yaw about vertical (the objects are round, any
yaw grasps them; a canister lying on its side it grasps square to its axis, as planned), takes
long transfers through a via point of its own, may park the arm elsewhere before the next task of
a sequence, surveys the rings in its own order and height, and now and then closes a grasp too
early, above the object, and opens again before coming down the rest of the way. Every change
keeps the keyframes that touch an object where the plan has them.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from glovebox_env.operators.variability import TrialHabits
from glovebox_env.sim.spatial import Vec3, quat, quat_from_rotvec, quat_multiply
from glovebox_env.tasks.plan_parts import VIA_TOLERANCE_M
from glovebox_env.tasks.plan_style import NOMINAL_STYLE, PlanStyle
from glovebox_env.tasks.plans import TOOL_DOWN_QUAT, Waypoint

#: Transfers at least this long horizontally, at or above this height, may go through a via [m].
VIA_MIN_LENGTH_M = 0.2
TRANSFER_HEIGHT_M = 0.35
#: Where a person parks between tasks: a box in the middle of the glovebox, clear of the
#: objects, its bounds (low corner, high corner), world frame [m].
PARK_BOX_M = ((-0.05, -0.15, 0.38), (0.2, 0.0, 0.44))
#: A grasp closed too early closes this far above the grasp point (at most 70 % of the descent) [m].
EARLY_CLOSURE_ABOVE_M = 0.06
#: Holds while closed too early on nothing, and after opening again [s].
EARLY_CLOSURE_HOLD_S = (0.3, 0.3)


def plan_style(habits: TrialHabits | None) -> PlanStyle:
    """The nominal style with the person's survey choices in it (``habits`` None: the nominal style)."""
    if habits is None:
        return NOMINAL_STYLE
    return replace(
        NOMINAL_STYLE,
        ring_direction=-1.0 if habits.ring_reverse else 1.0,
        rings_bottom_up=habits.ring_reverse,
        ring_lift_m=habits.ring_lift_m,
    )


def grasp_index(plan: list[Waypoint], index: int) -> bool:
    """Whether ``plan[index]`` closes the gripper where the keyframe before it came down (a grasp)."""
    if index < 1:
        return False
    before, after = plan[index - 1], plan[index]
    return before.gripper_closure < 0.5 <= after.gripper_closure and before.position_world_m == after.position_world_m


def set_down_index(plan: list[Waypoint], index: int) -> bool:
    """Whether ``plan[index]`` is a set-down: held, and let go at the same point on the next keyframe."""
    if index + 1 >= len(plan):
        return False
    here, after = plan[index], plan[index + 1]
    return here.gripper_closure >= 0.5 > after.gripper_closure and here.position_world_m == after.position_world_m


def _yawed(waypoint: Waypoint, yaw_quat: tuple[float, float, float, float]) -> Waypoint:
    # A keyframe the plan already turns (the side grasp of a fallen canister) is aligned with its
    # object: the person keeps that yaw.
    if waypoint.quat_world != TOOL_DOWN_QUAT:
        return waypoint
    return replace(waypoint, quat_world=quat(quat_multiply(yaw_quat, waypoint.quat_world)))


def _via(before: Waypoint, after: Waypoint, offset_m: float, rng: np.random.Generator) -> Waypoint:
    """A point off the straight line from ``before`` to ``after``: sideways and a little up."""
    (ax, ay, az), (bx, by, bz) = before.position_world_m, after.position_world_m
    length = math.hypot(bx - ax, by - ay)
    side = 1.0 if rng.random() < 0.5 else -1.0
    nx, ny = -(by - ay) / length * side, (bx - ax) / length * side
    fraction = float(rng.uniform(0.35, 0.65))
    position = (
        ax + fraction * (bx - ax) + offset_m * nx,
        ay + fraction * (by - ay) + offset_m * ny,
        max(az, bz) + 0.5 * offset_m * float(rng.random()),
    )
    return Waypoint(position, before.quat_world, before.gripper_closure, dwell_s=0.0, tolerance_m=VIA_TOLERANCE_M)


def _early_closure(plan: list[Waypoint], index: int) -> list[Waypoint]:
    """Before the descent onto the grasp ``plan[index]``: close above the object, see it empty, open."""
    descent, approach = plan[index - 1], plan[index - 2] if index >= 2 else plan[index - 1]
    x, y, z = descent.position_world_m
    above = min(EARLY_CLOSURE_ABOVE_M, 0.7 * max(0.0, approach.position_world_m[2] - z))
    point = (x, y, z + above)
    closed, reopened = EARLY_CLOSURE_HOLD_S
    return [
        Waypoint(point, descent.quat_world, 1.0, dwell_s=closed, tolerance_m=descent.tolerance_m),
        Waypoint(point, descent.quat_world, 0.0, dwell_s=reopened, tolerance_m=descent.tolerance_m),
    ]


def _park(before: Waypoint, from_m: Vec3, rng: np.random.Generator) -> list[Waypoint]:
    """Straight up from ``from_m`` to the park box's height, then over to a point in it [m]."""
    low, high = PARK_BOX_M
    x, y, z = (float(rng.uniform(a, b)) for a, b in zip(low, high, strict=True))
    rise = (from_m[0], from_m[1], max(from_m[2], z))
    return [
        Waypoint(rise, before.quat_world, before.gripper_closure, dwell_s=0.0, tolerance_m=VIA_TOLERANCE_M),
        Waypoint(
            (x, y, z),
            before.quat_world,
            before.gripper_closure,
            dwell_s=float(rng.uniform(0.2, 0.6)),
            tolerance_m=VIA_TOLERANCE_M,
        ),
    ]


def vary_plan(
    plan: list[Waypoint], habits: TrialHabits, rng: np.random.Generator, *, park_from_m: Vec3 | None = None
) -> tuple[list[Waypoint], int]:
    """``plan`` the person's own way (see the module docstring); also the early closures put in.

    ``park_from_m``: this plan starts a later task of a sequence with the TCP here [m], so the
    person may park first (lifting clear of what it worked on, then over to the park point).
    """
    varied = list(plan)
    out: list[Waypoint] = []
    early_closures = 0
    if park_from_m is not None and rng.random() < habits.park_probability:
        out.extend(_park(varied[0], park_from_m, rng))
    for index, waypoint in enumerate(varied):
        if (
            index + 1 < len(varied)
            and grasp_index(varied, index + 1)
            and rng.random() < habits.early_closure_probability
        ):
            out.extend(_early_closure(varied, index + 1))
            early_closures += 1
        out.append(waypoint)
        if index + 1 < len(varied):
            after = varied[index + 1]
            (ax, ay, az), (bx, by, bz) = waypoint.position_world_m, after.position_world_m
            transfer = min(az, bz) >= TRANSFER_HEIGHT_M and math.hypot(bx - ax, by - ay) >= VIA_MIN_LENGTH_M
            if transfer and rng.random() < habits.via_probability:
                out.append(_via(waypoint, after, habits.via_offset_m, rng))
    yaw_quat = quat_from_rotvec((0.0, 0.0, habits.grasp_yaw_rad))
    return [_yawed(waypoint, yaw_quat) for waypoint in out], early_closures

"""The glovebox's pick-and-place tasks: post in, place, grasp and return the probe, post out.

Each samples a start state, reports its phase and goal point, tests success on the physics,
and has one planner (tool-down top grasps and set-downs, see :mod:`~glovebox_env.tasks.plan_parts`)
for its nominal plan and the completer's.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from glovebox_env.sim.physics import GloveboxPhysics
from glovebox_env.sim.spatial import Quat, Vec3
from glovebox_env.tasks.base import GloveboxTask
from glovebox_env.tasks.plan_parts import (
    CANISTER_SET_DOWN_CLEARANCE_M,
    CONTACT_TOLERANCE_M,
    SIDE_GRASP_FROM_TILT_RAD,
    CanisterTurn,
    canister_grasp,
    grasp,
    held_canister_turn,
    lay_down_and_regrip,
    lying_canister_turn,
    pick_up,
    place,
    rise_to,
    set_down,
    turned,
    via,
)
from glovebox_env.tasks.plan_scene import PlanScene, TaskDisplay
from glovebox_env.tasks.plan_style import PlanStyle
from glovebox_env.tasks.plans import TOOL_DOWN_QUAT, Waypoint, tool_down
from glovebox_env.tasks.scene import (
    CANISTER_GRASP_HEIGHT_M,
    CANISTER_HEIGHT_M,
    CANISTER_RADIUS_M,
    FLOOR_PLACE_XY_M,
    FRONT_VIA_M,
    PROBE_GRASP_HEIGHT_M,
    PROBE_HANDLE_RADIUS_M,
    PROBE_TRAVEL_HEIGHT_M,
    TRAVEL_HEIGHT_M,
    place_free_body,
    start_arm_near_home,
    start_holding,
)

#: Lift that counts as "off the surface" [m].
LIFT_M = 0.03
#: Largest tilt of an object that counts as standing [rad].
UPRIGHT_TILT_RAD = math.radians(15.0)
#: How far off place_floor's place point (FLOOR_PLACE_XY_M, jittered) the canister still counts [m].
PLACE_TOLERANCE_M = 0.05
#: post_out's target on the port tray: the canister's centre at the port mouth [m].
PORT_MOUTH_XY_M = (0.50, 0.0)
#: The port mouth's stand-off: plans come to and leave the port tray this far inside the box
#: along -x, at travel height, as an operator does [m].
PORT_SETBACK_M = 0.05
#: Hold of the lifted object that ends post_in and grasp_sensor, before the task is done [s].
POST_IN_HOLD_S = 0.5
GRASP_SENSOR_HOLD_S = 0.3
#: The probe lowered into its holder this much above its seat [m].
PROBE_INSERT_CLEARANCE_M = 0.004
#: place_floor: TCP height after letting go (and the approach from the scene) [m]; a person comes
#: down to the lower one first.
PLACE_FLOOR_RETREAT_Z_M = 0.28
PLACE_FLOOR_LOW_APPROACH_Z_M = 0.25
#: TCP height above the floor for coming down onto the canister on the floor: a person's approach
#: in post_out, and the re-grasp of a canister dropped in place_floor [m].
FLOOR_APPROACH_Z_M = 0.30
#: post_out: TCP height the canister is lifted to off the floor (and approached from the scene) [m].
POST_OUT_LIFT_Z_M = 0.36
#: return_sensor: the held probe is first raised to this TCP height when lower, clear of the
#: canister it surveyed [m].
PROBE_CLEAR_Z_M = 0.30
#: Closer than this (horizontally) to the holder, the probe goes straight there; from further
#: away it goes through the front via, as straight across the elbow meets the back wall [m].
HOLDER_DIRECT_RADIUS_M = 0.12


def _body_position(physics: GloveboxPhysics, name: str) -> Vec3:
    x, y, z = physics.body_pose_views(name)[0].tolist()
    return (x, y, z)


def _tilt_rad(physics: GloveboxPhysics, name: str) -> float:
    z_axis_z = float(physics.body_pose_views(name)[1][8])
    return math.acos(max(-1.0, min(1.0, z_axis_z)))


def _canister_bottom_z_m(physics: GloveboxPhysics) -> float:
    """The height the canister is lifted by: its base's, or where it lies tilted (a side grasp), its lowest point's [m]."""
    position, rotation = physics.body_pose_views("canister")
    if _tilt_rad(physics, "canister") <= SIDE_GRASP_FROM_TILT_RAD:
        return float(position[2])
    axis_z = float(rotation[8])
    middle_z = float(position[2]) + 0.5 * CANISTER_HEIGHT_M * axis_z
    return middle_z - 0.5 * CANISTER_HEIGHT_M * abs(axis_z) - CANISTER_RADIUS_M * math.sqrt(max(0.0, 1.0 - axis_z**2))


#: A canister stood up in the grip slides in it by up to a centimetre or two as it turns and
#: touches down, so it is let go from this high above the surface, planned from its hold before
#: the turn, and the TCP counts as there within a looser tolerance: the person lowers it until it
#: touches, then lets go [m].
STOOD_SET_DOWN_CLEARANCE_M = 0.015
STOOD_SET_DOWN_TOLERANCE_M = 0.045


class _SetDown(NamedTuple):
    xy_m: tuple[float, float]
    z_m: float
    quat_world: Quat
    tolerance_m: float


def _set_down_held_canister(turn: CanisterTurn | None, base_xy_m: tuple[float, float], surface_z_m: float) -> _SetDown:
    """Where the TCP sets the held canister's base down at ``base_xy_m`` on a surface [m], the tool's orientation, the tolerance [m].

    Held upright (``turn`` None) from the top grasp; held lying, once stood up by ``turn``, a
    little higher and more loosely (:data:`STOOD_SET_DOWN_CLEARANCE_M`).
    """
    if turn is None:
        z_m = surface_z_m + CANISTER_GRASP_HEIGHT_M + CANISTER_SET_DOWN_CLEARANCE_M
        return _SetDown(base_xy_m, z_m, TOOL_DOWN_QUAT, CONTACT_TOLERANCE_M)
    bx, by, bz = turn.base_from_tcp_m
    xy = (base_xy_m[0] - bx, base_xy_m[1] - by)
    return _SetDown(xy, surface_z_m - bz + STOOD_SET_DOWN_CLEARANCE_M, turn.quat_world, STOOD_SET_DOWN_TOLERANCE_M)


def _resting_on(physics: GloveboxPhysics, name: str, surface_z_m: float, held: str | None) -> bool:
    z = _body_position(physics, name)[2]
    return held != name and abs(z - surface_z_m) < 0.01 and _tilt_rad(physics, name) < UPRIGHT_TILT_RAD


class PostInTask(GloveboxTask):
    """1. Reach the posting port and grasp the canister presented there (grasped and lifted)."""

    name = "post_in"
    label = 1

    def initialize_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:
        physics.reset_to_home()
        self.continue_episode(physics, rng)
        position = (0.49 + rng.uniform(-0.015, 0.015), rng.uniform(-0.03, 0.03), self.scene.tray_top_z_m)
        place_free_body(physics, "canister", position, yaw_rad=rng.uniform(-math.pi, math.pi))
        start_arm_near_home(physics, rng)

    def phase(self, physics: GloveboxPhysics, held: str | None) -> tuple[str, Vec3]:
        x, y, z = _body_position(physics, "canister")
        grasp = (x, y, z + CANISTER_GRASP_HEIGHT_M)
        if held != "canister":
            return "reach", grasp
        return "lift", (x, y, self.scene.tray_top_z_m + CANISTER_GRASP_HEIGHT_M + LIFT_M)

    def succeeded(self, physics: GloveboxPhysics, held: str | None) -> bool:
        return held == "canister" and _canister_bottom_z_m(physics) >= self.scene.tray_top_z_m + LIFT_M

    @staticmethod
    def plan(scene: PlanScene, style: PlanStyle) -> list[Waypoint]:
        """Grasp the canister on the port tray and lift it to travel height."""
        return pick_up(
            scene,
            style,
            "canister",
            grasp_height_m=CANISTER_GRASP_HEIGHT_M,
            travel_z_m=TRAVEL_HEIGHT_M,
            hold_s=POST_IN_HOLD_S,
            setback_x_m=PORT_SETBACK_M if style.port_setback else 0.0,
        )


class PlaceFloorTask(GloveboxTask):
    """2. Place the held canister upright on the floor near the place point, and let go."""

    name = "place_floor"
    label = 2
    start_held = "canister"

    def continue_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:
        super().continue_episode(physics, rng)
        self.place_xy = (FLOOR_PLACE_XY_M[0] + rng.uniform(-0.03, 0.03), FLOOR_PLACE_XY_M[1] + rng.uniform(-0.03, 0.03))

    def initialize_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:
        physics.reset_to_home()
        self.continue_episode(physics, rng)
        tcp = (0.45 + rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), TRAVEL_HEIGHT_M)
        start_holding(
            physics,
            body="canister",
            tcp_position_world_m=tcp,
            grasp_height_m=CANISTER_GRASP_HEIGHT_M,
            half_width_m=CANISTER_RADIUS_M,
        )

    def phase(self, physics: GloveboxPhysics, held: str | None) -> tuple[str, Vec3]:
        px, py = self.place_xy
        if held == "canister":
            return "carry", (px, py, CANISTER_GRASP_HEIGHT_M)
        return "release", (px, py, PLACE_FLOOR_RETREAT_Z_M)

    def succeeded(self, physics: GloveboxPhysics, held: str | None) -> bool:
        x, y, _ = _body_position(physics, "canister")
        near = math.hypot(x - self.place_xy[0], y - self.place_xy[1]) < PLACE_TOLERANCE_M
        return near and _resting_on(physics, "canister", 0.0, held)

    def display(self) -> TaskDisplay:
        return TaskDisplay(place_xy_m=self.place_xy)

    @staticmethod
    def plan(scene: PlanScene, style: PlanStyle) -> list[Waypoint]:
        """Set the canister down upright at the place point and let go (from the scene: re-grasping it if dropped).

        A canister held lying (or, from the scene, lying, to be grasped from its side) is stood up
        in the air on the way and set down with the tool pointing sideways.
        """
        regrasp: list[Waypoint] = []
        turn = held_canister_turn(scene)
        if style.from_scene and scene.held != "canister":
            regrasp = canister_grasp(scene, style, approach_z_m=FLOOR_APPROACH_Z_M, lift_z_m=FLOOR_APPROACH_Z_M)
            turn = lying_canister_turn(scene)
        elif turn is not None and not turn.stands_clear:
            regrasp, turn = lay_down_and_regrip(scene, style, down_xy_m=scene.place_xy_m, clear_z_m=FLOOR_APPROACH_Z_M)
        down = _set_down_held_canister(turn, scene.place_xy_m, 0.0)
        set_down_there = place(
            style,
            down.xy_m,
            place_z_m=down.z_m,
            retreat_z_m=PLACE_FLOOR_RETREAT_Z_M,
            approach_z_m=PLACE_FLOOR_LOW_APPROACH_Z_M if style.low_approach else PLACE_FLOOR_RETREAT_Z_M,
            approach_dwell_s=style.pause_s,
            tolerance_m=down.tolerance_m,
            start_m=None if regrasp else scene.tcp_position_world_m,
            quat_world=down.quat_world,
        )
        return regrasp + set_down_there


class GraspSensorTask(GloveboxTask):
    """3. Grasp the radiation probe in its holder and lift it out of the cup."""

    name = "grasp_sensor"
    label = 3

    def initialize_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:
        physics.reset_to_home()
        self.continue_episode(physics, rng)
        place_free_body(physics, "probe", self.scene.holder_slot_m, yaw_rad=rng.uniform(-math.pi, math.pi))
        start_arm_near_home(physics, rng)

    def phase(self, physics: GloveboxPhysics, held: str | None) -> tuple[str, Vec3]:
        x, y, z = _body_position(physics, "probe")
        if held != "probe":
            return "reach", (x, y, z + PROBE_GRASP_HEIGHT_M)
        hx, hy, hz = self.scene.holder_slot_m
        return "lift", (hx, hy, hz + PROBE_GRASP_HEIGHT_M + 0.08)

    def succeeded(self, physics: GloveboxPhysics, held: str | None) -> bool:
        # The head (0.05 m) is clear of the cup once the probe is up by more than its depth.
        return held == "probe" and _body_position(physics, "probe")[2] > self.scene.holder_slot_m[2] + 0.07

    @staticmethod
    def plan(scene: PlanScene, style: PlanStyle) -> list[Waypoint]:
        """Grasp the probe in its holder and lift it out of the cup."""
        return pick_up(
            scene,
            style,
            "probe",
            grasp_height_m=PROBE_GRASP_HEIGHT_M,
            travel_z_m=PROBE_TRAVEL_HEIGHT_M,
            hold_s=GRASP_SENSOR_HOLD_S,
        )


class ReturnSensorTask(GloveboxTask):
    """5. Put the held probe back into its holder's cup and let go."""

    name = "return_sensor"
    label = 5
    start_held = "probe"

    def initialize_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:
        physics.reset_to_home()
        self.continue_episode(physics, rng)
        place_free_body(
            physics,
            "canister",
            (FLOOR_PLACE_XY_M[0] + rng.uniform(-0.03, 0.03), FLOOR_PLACE_XY_M[1] + rng.uniform(-0.03, 0.03), 0.0),
        )
        tcp = (-0.25 + rng.uniform(-0.03, 0.03), 0.0 + rng.uniform(-0.03, 0.03), 0.42)
        start_holding(
            physics,
            body="probe",
            tcp_position_world_m=tcp,
            grasp_height_m=PROBE_GRASP_HEIGHT_M,
            half_width_m=PROBE_HANDLE_RADIUS_M,
        )

    def phase(self, physics: GloveboxPhysics, held: str | None) -> tuple[str, Vec3]:
        hx, hy, hz = self.scene.holder_slot_m
        if held == "probe":
            return "insert", (hx, hy, hz + PROBE_GRASP_HEIGHT_M)
        return "release", (hx, hy, PROBE_TRAVEL_HEIGHT_M)

    def succeeded(self, physics: GloveboxPhysics, held: str | None) -> bool:
        x, y, _ = _body_position(physics, "probe")
        hx, hy, hz = self.scene.holder_slot_m
        seated = math.hypot(x - hx, y - hy) < 0.015
        return seated and _resting_on(physics, "probe", hz, held)

    @staticmethod
    def plan(scene: PlanScene, style: PlanStyle) -> list[Waypoint]:
        """Bring the held probe to the holder, lower it into the cup, let go, rise (re-grasping a dropped one)."""
        hx, hy, hz = scene.facts.holder_slot_m
        plan: list[Waypoint] = []
        # From the start the probe is held at the far side of the box: always through the via.
        from_xy: Vec3 | None = None
        if style.from_scene and scene.held != "probe":
            plan = grasp(
                scene,
                style,
                scene.probe_position_world_m,
                grasp_height_m=PROBE_GRASP_HEIGHT_M,
                approach_z_m=PROBE_TRAVEL_HEIGHT_M,
                lift_z_m=PROBE_TRAVEL_HEIGHT_M,
            )
            from_xy = scene.probe_position_world_m
        elif style.from_scene:
            plan = rise_to(scene, PROBE_CLEAR_Z_M, 1.0)
            from_xy = scene.tcp_position_world_m
        if from_xy is None or math.hypot(from_xy[0] - hx, from_xy[1] - hy) > HOLDER_DIRECT_RADIUS_M:
            plan.append(via(FRONT_VIA_M, 1.0))
        insert = place(
            style,
            (hx, hy),
            place_z_m=hz + PROBE_GRASP_HEIGHT_M + PROBE_INSERT_CLEARANCE_M,
            retreat_z_m=PROBE_TRAVEL_HEIGHT_M,
            approach_dwell_s=style.align_s,
            tolerance_m=style.insert_tolerance_m,
            start_m=None if plan else scene.tcp_position_world_m,
        )
        return plan + insert


class PostOutTask(GloveboxTask):
    """6. Grasp the canister from the floor and set it on the port tray at the port mouth."""

    name = "post_out"
    label = 6

    def initialize_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:
        physics.reset_to_home()
        self.continue_episode(physics, rng)
        position = (FLOOR_PLACE_XY_M[0] + rng.uniform(-0.03, 0.03), FLOOR_PLACE_XY_M[1] + rng.uniform(-0.03, 0.03), 0.0)
        place_free_body(physics, "canister", position, yaw_rad=rng.uniform(-math.pi, math.pi))
        start_arm_near_home(physics, rng)

    def phase(self, physics: GloveboxPhysics, held: str | None) -> tuple[str, Vec3]:
        x, y, z = _body_position(physics, "canister")
        if held != "canister" and z < 0.01:
            return "reach", (x, y, z + CANISTER_GRASP_HEIGHT_M)
        mx, my = PORT_MOUTH_XY_M
        return "post", (mx, my, self.scene.tray_top_z_m + CANISTER_GRASP_HEIGHT_M)

    def succeeded(self, physics: GloveboxPhysics, held: str | None) -> bool:
        x, y, _ = _body_position(physics, "canister")
        at_mouth = math.hypot(x - PORT_MOUTH_XY_M[0], y - PORT_MOUTH_XY_M[1]) < 0.03
        return at_mouth and _resting_on(physics, "canister", self.scene.tray_top_z_m, held)

    @staticmethod
    def plan(scene: PlanScene, style: PlanStyle) -> list[Waypoint]:
        """Pick the canister up (from the scene: unless held), carry it to the port mouth, set it on the tray."""
        plan: list[Waypoint] = []
        turn = held_canister_turn(scene)
        if not (style.from_scene and scene.held == "canister"):
            plan = canister_grasp(
                scene,
                style,
                approach_z_m=FLOOR_APPROACH_Z_M if style.low_approach else POST_OUT_LIFT_Z_M,
                lift_z_m=POST_OUT_LIFT_Z_M,
            )
            turn = lying_canister_turn(scene)
        elif turn is not None and not turn.stands_clear:
            # Held lying near its base: laid down on the floor and grasped again across its middle.
            plan, turn = lay_down_and_regrip(scene, style, down_xy_m=FLOOR_PLACE_XY_M, clear_z_m=POST_OUT_LIFT_Z_M)
        down = _set_down_held_canister(turn, PORT_MOUTH_XY_M, scene.facts.tray_top_z_m)
        # The last approach and retreat keep to the port mouth's stand-off, as an operator does.
        standoff = (down.xy_m[0] - PORT_SETBACK_M, down.xy_m[1], TRAVEL_HEIGHT_M)
        return [
            *plan,
            *turned([tool_down(standoff, 1.0, dwell_s=style.pause_s)], down.quat_world),
            *set_down(down.xy_m, down.z_m, tolerance_m=down.tolerance_m, quat_world=down.quat_world),
            *turned([tool_down(standoff, 0.0, dwell_s=style.pause_s)], down.quat_world),
        ]

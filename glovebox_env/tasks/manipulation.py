"""The glovebox's pick-and-place tasks: post in, place, grasp and return the probe, post out.

Each samples a start state, reports its phase and goal point, tests success on the physics,
and derives its nominal plan (tool-down top grasps) from the scene as it is.
"""

from __future__ import annotations

import math

import numpy as np

from glovebox_env.sim.physics import GloveboxPhysics
from glovebox_env.sim.spatial import Vec3
from glovebox_env.tasks.base import GloveboxTask
from glovebox_env.tasks.plans import TOOL_DOWN_QUAT, Waypoint
from glovebox_env.tasks.scene import (
    CANISTER_GRASP_HEIGHT_M,
    CANISTER_RADIUS_M,
    FRONT_VIA_M,
    PROBE_GRASP_HEIGHT_M,
    PROBE_HANDLE_RADIUS_M,
    REORIENT_POINT_M,
    TRAVEL_HEIGHT_M,
    place_free_body,
    start_arm_near_home,
    start_holding,
)

#: Lift that counts as "off the surface" [m].
LIFT_M = 0.03
#: Largest tilt of an object that counts as standing [rad].
UPRIGHT_TILT_RAD = math.radians(15.0)
#: Where place_floor puts the canister (centre, world [m]) and how far off still counts.
FLOOR_PLACE_XY_M = (0.20, -0.03)
PLACE_TOLERANCE_M = 0.05
#: post_out's target on the port tray: the canister's centre at the port mouth [m].
PORT_MOUTH_XY_M = (0.50, 0.0)


def _down(position: Vec3, closure: float, **kwargs: float) -> Waypoint:
    return Waypoint(position, TOOL_DOWN_QUAT, closure, **kwargs)


def _body_position(physics: GloveboxPhysics, name: str) -> Vec3:
    x, y, z = physics.body_pose_views(name)[0].tolist()
    return (x, y, z)


def _tilt_rad(physics: GloveboxPhysics, name: str) -> float:
    z_axis_z = float(physics.body_pose_views(name)[1][8])
    return math.acos(max(-1.0, min(1.0, z_axis_z)))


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
        return held == "canister" and _body_position(physics, "canister")[2] >= self.scene.tray_top_z_m + LIFT_M

    def nominal_plan(self, physics: GloveboxPhysics) -> list[Waypoint]:
        x, y, z = _body_position(physics, "canister")
        grasp_z = z + CANISTER_GRASP_HEIGHT_M
        return [
            _down(REORIENT_POINT_M, 0.0, dwell_s=0.2, tolerance_m=0.02),
            _down((x - 0.05, y, TRAVEL_HEIGHT_M), 0.0, dwell_s=0.2),
            _down((x, y, grasp_z), 0.0, dwell_s=0.3, tolerance_m=0.005),
            _down((x, y, grasp_z), 1.0, dwell_s=0.8),
            _down((x, y, TRAVEL_HEIGHT_M), 1.0, dwell_s=0.5),
        ]


class PlaceFloorTask(GloveboxTask):
    """2. Place the held canister upright on the floor near the place point, and let go."""

    name = "place_floor"
    label = 2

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
        return "release", (px, py, 0.28)

    def succeeded(self, physics: GloveboxPhysics, held: str | None) -> bool:
        x, y, _ = _body_position(physics, "canister")
        near = math.hypot(x - self.place_xy[0], y - self.place_xy[1]) < PLACE_TOLERANCE_M
        return near and _resting_on(physics, "canister", 0.0, held)

    def nominal_plan(self, physics: GloveboxPhysics) -> list[Waypoint]:
        px, py = self.place_xy
        return [
            _down((px, py, 0.25), 1.0, dwell_s=0.2),
            _down((px, py, CANISTER_GRASP_HEIGHT_M + 0.005), 1.0, dwell_s=0.3, tolerance_m=0.005),
            _down((px, py, CANISTER_GRASP_HEIGHT_M + 0.005), 0.0, dwell_s=0.6),
            _down((px, py, 0.28), 0.0, dwell_s=0.2),
        ]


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

    def nominal_plan(self, physics: GloveboxPhysics) -> list[Waypoint]:
        x, y, z = _body_position(physics, "probe")
        grasp_z = z + PROBE_GRASP_HEIGHT_M
        return [
            _down(REORIENT_POINT_M, 0.0, dwell_s=0.2, tolerance_m=0.02),
            _down((x, y, 0.44), 0.0, dwell_s=0.2),
            _down((x, y, grasp_z), 0.0, dwell_s=0.3, tolerance_m=0.005),
            _down((x, y, grasp_z), 1.0, dwell_s=0.8),
            _down((x, y, 0.44), 1.0, dwell_s=0.3),
        ]


class ReturnSensorTask(GloveboxTask):
    """5. Put the held probe back into its holder's cup and let go."""

    name = "return_sensor"
    label = 5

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
        return "release", (hx, hy, 0.44)

    def succeeded(self, physics: GloveboxPhysics, held: str | None) -> bool:
        x, y, _ = _body_position(physics, "probe")
        hx, hy, hz = self.scene.holder_slot_m
        seated = math.hypot(x - hx, y - hy) < 0.015
        return seated and _resting_on(physics, "probe", hz, held)

    def nominal_plan(self, physics: GloveboxPhysics) -> list[Waypoint]:
        hx, hy, hz = self.scene.holder_slot_m
        insert_z = hz + PROBE_GRASP_HEIGHT_M + 0.004
        return [
            _down(FRONT_VIA_M, 1.0, dwell_s=0.0, tolerance_m=0.03),
            _down((hx, hy, 0.44), 1.0, dwell_s=0.3),
            _down((hx, hy, insert_z), 1.0, dwell_s=0.3, tolerance_m=0.004),
            _down((hx, hy, insert_z), 0.0, dwell_s=0.6),
            _down((hx, hy, 0.44), 0.0, dwell_s=0.2),
        ]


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

    def nominal_plan(self, physics: GloveboxPhysics) -> list[Waypoint]:
        x, y, z = _body_position(physics, "canister")
        grasp_z = z + CANISTER_GRASP_HEIGHT_M
        mx, my = PORT_MOUTH_XY_M
        place_z = self.scene.tray_top_z_m + CANISTER_GRASP_HEIGHT_M + 0.005
        return [
            _down(REORIENT_POINT_M, 0.0, dwell_s=0.2, tolerance_m=0.02),
            _down((x, y, 0.30), 0.0, dwell_s=0.2),
            _down((x, y, grasp_z), 0.0, dwell_s=0.3, tolerance_m=0.005),
            _down((x, y, grasp_z), 1.0, dwell_s=0.8),
            _down((x, y, 0.36), 1.0, dwell_s=0.2),
            _down((mx - 0.05, my, TRAVEL_HEIGHT_M), 1.0, dwell_s=0.2),
            _down((mx, my, place_z), 1.0, dwell_s=0.3, tolerance_m=0.005),
            _down((mx, my, place_z), 0.0, dwell_s=0.6),
            _down((mx - 0.05, my, TRAVEL_HEIGHT_M), 0.0, dwell_s=0.2),
        ]

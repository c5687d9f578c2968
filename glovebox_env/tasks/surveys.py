"""The survey tasks: the canister's surface, and the floor grid for a hidden hotspot.

Both start with the probe in the gripper and score what the probe's detector (the bottom of its
head) has passed over: patches of the canister's surface within a stand-off distance, and grid
cells at survey height.
"""

from __future__ import annotations

import math

import numpy as np

from glovebox_env.radiation.field import PointSource
from glovebox_env.radiation.survey import CylinderSurfaceCoverage, GridSurvey
from glovebox_env.sim.physics import GloveboxPhysics
from glovebox_env.sim.spatial import Vec3, vec3
from glovebox_env.tasks.base import GloveboxTask
from glovebox_env.tasks.manipulation import FLOOR_PLACE_XY_M
from glovebox_env.tasks.plans import TOOL_DOWN_QUAT, Waypoint
from glovebox_env.tasks.scene import (
    CANISTER_HEIGHT_M,
    CANISTER_RADIUS_M,
    FRONT_VIA_M,
    PROBE_DETECTOR_DEPTH_M,
    PROBE_GRASP_HEIGHT_M,
    PROBE_HANDLE_RADIUS_M,
    place_free_body,
    start_holding,
)

#: TCP above the probe's detector when the probe is held [m].
DETECTOR_BELOW_TCP_M = PROBE_GRASP_HEIGHT_M + PROBE_DETECTOR_DEPTH_M
#: Coverage that completes a survey.
SURVEY_COVERAGE = 0.9
#: A canister patch counts as surveyed with the detector within this of it [m].
COVERAGE_STANDOFF_M = 0.065
GRID_COVERAGE = 0.95
#: Detector height above the floor for the grid survey [m], and the cells.
GRID_SURVEY_HEIGHT_M = 0.06
GRID_CELLS = (6, 4)


def _detector(physics: GloveboxPhysics) -> Vec3:
    x, y, z = physics.probe_detector_view.tolist()
    return (x, y, z)


def _tcp_over(detector: Vec3, offset: Vec3 = (0.0, 0.0, DETECTOR_BELOW_TCP_M)) -> Vec3:
    """Where the TCP goes to put the detector at ``detector``, given the TCP-minus-detector offset."""
    x, y, z = detector
    dx, dy, dz = offset
    return (x + dx, y + dy, z + dz)


def _detector_offset(physics: GloveboxPhysics) -> Vec3:
    """TCP minus detector as the probe hangs in the gripper now [m] (the grasp varies)."""
    tx, ty, tz = physics.tcp_position_view.tolist()
    dx, dy, dz = _detector(physics)
    return (tx - dx, ty - dy, tz - dz)


def _hold_probe(physics: GloveboxPhysics, tcp: Vec3) -> None:
    start_holding(
        physics,
        body="probe",
        tcp_position_world_m=tcp,
        grasp_height_m=PROBE_GRASP_HEIGHT_M,
        half_width_m=PROBE_HANDLE_RADIUS_M,
    )


class RadiationSurveyTask(GloveboxTask):
    """4. Survey the canister with the probe: cover 90 % of its surface within 6.5 cm."""

    name = "radiation_survey"
    label = 4
    STANDOFF_M = 0.055  # planned detector distance from the canister's side

    def initialize_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:
        physics.reset_to_home()
        position = (FLOOR_PLACE_XY_M[0] + rng.uniform(-0.03, 0.03), FLOOR_PLACE_XY_M[1] + rng.uniform(-0.03, 0.03), 0.0)
        place_free_body(physics, "canister", position, yaw_rad=rng.uniform(-math.pi, math.pi))
        _hold_probe(physics, (-0.20 + rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), 0.42))
        self.continue_episode(physics, rng)

    def continue_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:
        super().continue_episode(physics, rng)
        self.coverage = CylinderSurfaceCoverage(
            radius_m=CANISTER_RADIUS_M, height_m=CANISTER_HEIGHT_M, standoff_m=COVERAGE_STANDOFF_M
        )

    def observe(self, physics: GloveboxPhysics, held: str | None) -> None:
        if held != "probe":
            return
        position, rotation = physics.body_pose_views("canister")
        offset = physics.probe_detector_view - position
        self.coverage.record(rotation.reshape(3, 3).T @ offset)

    def extra_info(self) -> dict[str, object]:
        return {"survey_coverage": self.coverage.coverage}

    def phase(self, physics: GloveboxPhysics, held: str | None) -> tuple[str, Vec3]:
        x, y, _ = physics.body_pose_views("canister")[0].tolist()
        return "survey", _tcp_over((x, y, CANISTER_HEIGHT_M + self.STANDOFF_M))

    def succeeded(self, physics: GloveboxPhysics, held: str | None) -> bool:
        return self.coverage.coverage >= SURVEY_COVERAGE

    def nominal_plan(self, physics: GloveboxPhysics) -> list[Waypoint]:
        x, y, _ = vec3(physics.data.body("canister").xpos)
        ring = CANISTER_RADIUS_M + self.STANDOFF_M
        offset = _detector_offset(physics)
        plan = [
            Waypoint(FRONT_VIA_M, TOOL_DOWN_QUAT, 1.0, dwell_s=0.0, tolerance_m=0.03),
            Waypoint(
                _tcp_over((x, y, CANISTER_HEIGHT_M + 0.06), offset), TOOL_DOWN_QUAT, 1.0, dwell_s=0.1, tolerance_m=0.015
            ),
        ]
        # Out to the ring above the canister's top, then down: never across its rim.
        plan.append(
            Waypoint(_tcp_over((x + ring, y, CANISTER_HEIGHT_M + 0.06), offset), TOOL_DOWN_QUAT, 1.0, dwell_s=0.0)
        )
        for level, height in enumerate((0.10, 0.065, 0.03)):
            angles = np.linspace(0.0, 2.0 * math.pi, 9)
            for angle in angles if level % 2 == 0 else angles[::-1]:
                detector = (x + ring * math.cos(angle), y + ring * math.sin(angle), height)
                plan.append(Waypoint(_tcp_over(detector, offset), TOOL_DOWN_QUAT, 1.0, dwell_s=0.0, tolerance_m=0.012))
        plan.append(
            Waypoint(_tcp_over((x + ring, y, CANISTER_HEIGHT_M + 0.06), offset), TOOL_DOWN_QUAT, 1.0, dwell_s=0.0)
        )
        plan.append(Waypoint(_tcp_over((x, y, CANISTER_HEIGHT_M + 0.04), offset), TOOL_DOWN_QUAT, 1.0, dwell_s=0.3))
        return plan


class GridSurveyTask(GloveboxTask):
    """7. Scan the floor grid at survey height with the probe: cover 95 % of the cells.

    A hotspot hides under a random spot of the grid (``hotspot_position_world_m``); the env's
    radiation field carries it, and the survey's dose map and hotspot fit come from the
    probe's readings (``record_reading``).
    """

    name = "grid_survey"
    label = 7
    HOTSPOT_DEPTH_M = -0.05
    HOTSPOT_STRENGTH_CPS_AT_1M = 40.0
    FLOOR_TRANSMISSION = 0.5

    def initialize_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:
        physics.reset_to_home()
        self.continue_episode(physics, rng)
        (x0, x1), (y0, y1) = self.scene.grid_x_range_m, self.scene.grid_y_range_m
        self.survey = GridSurvey(
            x_range_m=(x0, x1),
            y_range_m=(y0, y1),
            cells=GRID_CELLS,
            survey_height_m=GRID_SURVEY_HEIGHT_M,
            source_depth_m=self.HOTSPOT_DEPTH_M,
        )
        margin = 0.05
        self.hotspot_position_world_m = (
            float(rng.uniform(x0 + margin, x1 - margin)),
            float(rng.uniform(y0 + margin, y1 - margin)),
            self.HOTSPOT_DEPTH_M,
        )
        self._hotspot_error_m: float | None = math.nan
        place_free_body(physics, "canister", (0.49, 0.0, self.scene.tray_top_z_m))
        _hold_probe(physics, (-0.10 + rng.uniform(-0.03, 0.03), -0.05 + rng.uniform(-0.03, 0.03), 0.35))

    def observe(self, physics: GloveboxPhysics, held: str | None) -> None:
        if held == "probe":
            cell = self.survey.cell_of(_detector(physics))
            if cell is not None:
                self.survey.visit(cell)

    def radiation_sources(self) -> list[PointSource]:
        return [
            PointSource(
                position_world_m=self.hotspot_position_world_m,
                strength_cps_at_1m=self.HOTSPOT_STRENGTH_CPS_AT_1M,
                transmission=self.FLOOR_TRANSMISSION,
                name="hotspot",
            )
        ]

    def record_reading(self, detector_position_world_m: Vec3, rate_cps: float) -> None:
        """Add a probe reading to the dose map (the env calls this as readings come in)."""
        if self.survey.record(detector_position_world_m, rate_cps):
            self._hotspot_error_m = None  # refit on demand

    def extra_info(self) -> dict[str, object]:
        if self._hotspot_error_m is None:
            estimate = self.survey.estimate_hotspot()
            self._hotspot_error_m = math.nan if estimate is None else estimate.error_m(self.hotspot_position_world_m)
        return {"survey_coverage": self.survey.coverage, "hotspot_error_m": self._hotspot_error_m}

    def phase(self, physics: GloveboxPhysics, held: str | None) -> tuple[str, Vec3]:
        return "scan", _tcp_over((*self.survey.first_unvisited_center_m(), GRID_SURVEY_HEIGHT_M))

    def succeeded(self, physics: GloveboxPhysics, held: str | None) -> bool:
        return self.survey.coverage >= GRID_COVERAGE

    def nominal_plan(self, physics: GloveboxPhysics) -> list[Waypoint]:
        _, ys = self.survey.cell_centers_m()
        (x0, x1) = self.scene.grid_x_range_m
        offset = _detector_offset(physics)
        plan = []
        for row, y in enumerate(ys):
            ends = (x0 + 0.02, x1 - 0.02) if row % 2 == 0 else (x1 - 0.02, x0 + 0.02)
            for x in ends:
                plan.append(
                    Waypoint(
                        _tcp_over((x, float(y), GRID_SURVEY_HEIGHT_M), offset),
                        TOOL_DOWN_QUAT,
                        1.0,
                        dwell_s=0.0,
                        tolerance_m=0.012,
                    )
                )
        return plan

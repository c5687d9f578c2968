"""The survey tasks: the canister's surface, and the floor grid for a hidden hotspot.

Both start with the probe in the gripper and score what the probe's detector (the bottom of its
head) has passed over: patches of the canister's surface within a stand-off distance, and grid
cells at survey height. Their plans place the detector, with the TCP where the probe as it hangs
puts the detector there (:meth:`~glovebox_env.tasks.plan_scene.PlanScene.tcp_for_detector`).
"""

from __future__ import annotations

import math

import numpy as np

from glovebox_env.errors import ConfigurationError
from glovebox_env.radiation.field import PointSource
from glovebox_env.radiation.survey import CylinderSurfaceCoverage, GridSurvey
from glovebox_env.sim.physics import GloveboxPhysics
from glovebox_env.sim.spatial import Vec3
from glovebox_env.tasks.base import GloveboxTask
from glovebox_env.tasks.plan_parts import rise_to, via
from glovebox_env.tasks.plan_scene import PlanScene, TaskDisplay
from glovebox_env.tasks.plan_style import PlanStyle
from glovebox_env.tasks.plans import Waypoint, tool_down
from glovebox_env.tasks.scene import (
    CANISTER_HEIGHT_M,
    CANISTER_RADIUS_M,
    FLOOR_PLACE_XY_M,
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
#: Canister survey: rings at these detector heights [m], this many stations a ring.
SURVEY_RING_HEIGHTS_M = (0.10, 0.065, 0.03)
SURVEY_STATIONS = 8
#: Detector height above the canister's top for moving over it, and for parking there after [m].
OVER_TOP_M = 0.06
PARK_OVER_TOP_M = 0.04
#: Arrival tolerance at each survey station and grid point [m].
STATION_TOLERANCE_M = 0.012
#: A person's look over the canister's centre before the rings: its hold [s] and tolerance [m];
#: the hold when parked there after [s].
LOOK_DWELL_S = 0.1
LOOK_TOLERANCE_M = 0.015
PARK_DWELL_S = 0.3
#: Coming from the holder's side (TCP more than this behind the front via along -x), the probe
#: crosses in front of the base through the via [m].
VIA_CROSSING_M = 0.05
#: A row's sweep ends this far inside the grid's x edges [m].
ROW_END_INSET_M = 0.02
#: Dwell over each grid cell when stopping there: longer than the probe's 0.1 s counting
#: window, so every cell gets a full reading for the dose map [s].
CELL_DWELL_S = 0.15


def _detector(physics: GloveboxPhysics) -> Vec3:
    x, y, z = physics.probe_detector_view.tolist()
    return (x, y, z)


def _tcp_over(detector: Vec3) -> Vec3:
    """Where the TCP goes to put the detector at ``detector`` with the probe held as planned [m]."""
    x, y, z = detector
    return (x, y, z + DETECTOR_BELOW_TCP_M)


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
    start_held = "probe"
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

    @staticmethod
    def plan(scene: PlanScene, style: PlanStyle) -> list[Waypoint]:
        """Ring the canister with the probe's detector at three heights, at its stand-off.

        Out to the ring above the canister's top, then down beside it, never across its rim;
        the rings alternate direction and end back above the station they started at.
        """
        x, y, _ = scene.canister_position_world_m
        ring = CANISTER_RADIUS_M + RadiationSurveyTask.STANDOFF_M
        over_top = CANISTER_HEIGHT_M + OVER_TOP_M
        tx, ty, _ = scene.tcp_position_world_m
        plan: list[Waypoint] = []
        if style.from_scene:
            plan += rise_to(scene, scene.tcp_for_detector((x, y, over_top))[2], 1.0)
        if not style.from_scene or tx < FRONT_VIA_M[0] - VIA_CROSSING_M:
            # From the holder's side (where every survey starts): across in front of the base.
            plan.append(via(FRONT_VIA_M, 1.0))
        if style.survey_over_centre:
            centre = scene.tcp_for_detector((x, y, over_top))
            plan.append(tool_down(centre, 1.0, dwell_s=LOOK_DWELL_S, tolerance_m=LOOK_TOLERANCE_M))
        # From the scene the rings start at the station nearest the probe, else at +x.
        start = math.atan2(ty - y, tx - x) if style.from_scene else 0.0
        plan.append(
            tool_down(scene.tcp_for_detector((x + ring * math.cos(start), y + ring * math.sin(start), over_top)), 1.0)
        )
        angles = start + style.ring_direction * np.linspace(0.0, 2.0 * math.pi, SURVEY_STATIONS + 1)
        heights = SURVEY_RING_HEIGHTS_M[::-1] if style.rings_bottom_up else SURVEY_RING_HEIGHTS_M
        for level, ring_height in enumerate(heights):
            height = ring_height + style.ring_lift_m
            for angle in angles if level % 2 == 0 else angles[::-1]:
                detector = (x + ring * math.cos(angle), y + ring * math.sin(angle), height)
                plan.append(tool_down(scene.tcp_for_detector(detector), 1.0, tolerance_m=STATION_TOLERANCE_M))
        # Back up above the last station, a full turn from the first; the nominal plan names the
        # first's angle (the same point to rounding), as its recorded trials have it.
        last = float(angles[-1] if len(SURVEY_RING_HEIGHTS_M) % 2 else angles[0]) if style.from_scene else start
        plan.append(
            tool_down(scene.tcp_for_detector((x + ring * math.cos(last), y + ring * math.sin(last), over_top)), 1.0)
        )
        if style.survey_over_centre:
            park = scene.tcp_for_detector((x, y, CANISTER_HEIGHT_M + PARK_OVER_TOP_M))
            plan.append(tool_down(park, 1.0, dwell_s=PARK_DWELL_S))
        return plan


class GridSurveyTask(GloveboxTask):
    """7. Scan the floor grid at survey height with the probe: cover 95 % of the cells.

    A hotspot hides under a random spot of the grid (``hotspot_position_world_m``); the env's
    radiation field carries it, and the survey's dose map and hotspot fit come from the
    probe's readings (``record_reading``).
    """

    name = "grid_survey"
    label = 7
    start_held = "probe"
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

    def display(self) -> TaskDisplay:
        return TaskDisplay(
            place_xy_m=FLOOR_PLACE_XY_M,
            grid_cell_centers_m=self.survey.cell_centers_m(),
            grid_visited=self.survey.visited_cells().astype(bool),
        )

    @staticmethod
    def plan(scene: PlanScene, style: PlanStyle) -> list[Waypoint]:
        """Raster the grid's rows at survey height in boustrophedon order.

        Each row is swept from end to end (``style.sweep_grid_rows``) or stopped over cell by cell
        for a reading; each begins at the end nearer where the last ended. From the scene only the
        rows not yet covered, from the end row and row end nearer the detector; else every row,
        from the first row's low-x end.
        """
        if scene.grid_cell_centers_m is None or scene.grid_visited is None:
            raise ConfigurationError("the grid survey plan needs the survey grid (grid_survey task)")
        xs, ys = scene.grid_cell_centers_m
        x0, x1 = scene.facts.grid_x_range_m
        row_points = [x0 + ROW_END_INSET_M, x1 - ROW_END_INSET_M] if style.sweep_grid_rows else [float(x) for x in xs]
        dwell = 0.0 if style.sweep_grid_rows else CELL_DWELL_S
        rows = list(range(len(ys)))
        x_now = row_points[0]
        if style.from_scene:
            tx, ty, _ = scene.tcp_position_world_m
            ox, oy, _ = scene.detector_offset_m
            detector_y, x_now = ty - oy, tx - ox
            rows = [row for row in rows if not scene.grid_visited[row].all()]
            if rows and abs(float(ys[rows[-1]]) - detector_y) < abs(float(ys[rows[0]]) - detector_y):
                rows.reverse()
        plan: list[Waypoint] = []
        for row in rows:
            points = row_points[::-1] if abs(row_points[-1] - x_now) < abs(row_points[0] - x_now) else row_points
            for x in points:
                detector = (x, float(ys[row]), GRID_SURVEY_HEIGHT_M)
                plan.append(
                    tool_down(scene.tcp_for_detector(detector), 1.0, dwell_s=dwell, tolerance_m=STATION_TOLERANCE_M)
                )
            x_now = points[-1]
        return plan

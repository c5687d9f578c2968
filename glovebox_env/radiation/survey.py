"""Scoring radiation surveys: grid coverage, dose map and hotspot estimate; object coverage.

A grid survey divides the floor's survey region into cells; a reading counts for a cell when the
detector is over it within a height band about the survey height. The dose map holds each
cell's mean count rate; the hotspot estimate fits one buried point source (known depth) plus
background to the readings by Gauss-Newton on the inverse-square model.

An object survey (the canister) divides its cylindrical surface into patches; a patch is
covered when the detector passes within a stand-off distance of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from glovebox_env.errors import ConfigurationError
from glovebox_env.radiation.field import DETECTOR_RADIUS_M
from glovebox_env.sim.spatial import FloatArray, VectorLike


@dataclass(frozen=True)
class HotspotEstimate:
    """A fitted buried source.

    Attributes:
        position_world_m: estimated source position [m] (its depth is the assumed one).
        strength_cps_at_1m: estimated strength as seen through the floor [counts/s at 1 m].
        background_cps: estimated background [counts/s].
        readings: how many readings the fit used.
    """

    position_world_m: tuple[float, float, float]
    strength_cps_at_1m: float
    background_cps: float
    readings: int

    def error_m(self, true_position_world_m: VectorLike) -> float:
        """Horizontal distance to the true source [m]."""
        x, y, _ = self.position_world_m
        tx, ty, _ = true_position_world_m
        return math.hypot(x - tx, y - ty)


class GridSurvey:
    """Coverage and dose map of a rectangular floor region surveyed at a fixed height.

    Args:
        x_range_m: (min, max) of the region along x [m].
        y_range_m: (min, max) along y [m].
        cells: (nx, ny) cells.
        survey_height_m: detector height the survey is flown at [m].
        height_tolerance_m: readings within this of the survey height count [m].
        source_depth_m: assumed z of buried sources for the hotspot fit [m] (below the floor: < 0).
    """

    def __init__(
        self,
        *,
        x_range_m: tuple[float, float],
        y_range_m: tuple[float, float],
        cells: tuple[int, int],
        survey_height_m: float,
        height_tolerance_m: float = 0.03,
        source_depth_m: float = -0.05,
    ) -> None:
        (x0, x1), (y0, y1) = x_range_m, y_range_m
        nx, ny = cells
        if not (x1 > x0 and y1 > y0):
            raise ConfigurationError(f"empty survey region x {x_range_m}, y {y_range_m}")
        if nx < 1 or ny < 1:
            raise ConfigurationError(f"cells must be at least (1, 1), got {cells}")
        if not height_tolerance_m > 0.0:
            raise ConfigurationError(f"height_tolerance_m must be positive, got {height_tolerance_m}")
        self.x_range_m = (float(x0), float(x1))
        self.y_range_m = (float(y0), float(y1))
        self.cells = (int(nx), int(ny))
        self.survey_height_m = float(survey_height_m)
        self.height_tolerance_m = float(height_tolerance_m)
        self.source_depth_m = float(source_depth_m)
        self.reset()

    def reset(self) -> None:
        """Forget all readings and visits."""
        nx, ny = self.cells
        self._sum = np.zeros((ny, nx))
        self._count = np.zeros((ny, nx), dtype=int)
        self._visited = np.zeros((ny, nx), dtype=bool)
        # Kept with the visits: the task asks for both every step.
        self._visited_count = 0
        self._first_unvisited_center_m = self._center_m(0)
        # Readings as rows (x, y, z [m], rate [counts/s]) of a buffer that doubles when full:
        # the hotspot is refitted after every reading, and rebuilding an array of them each
        # time would cost more than the compiled fit.
        self._readings = np.empty((64, 4))
        self._reading_count = 0

    def visit(self, cell: tuple[int, int]) -> None:
        """Mark a (column, row) cell as passed over at survey height, with or without a reading."""
        column, row = cell
        self._mark_visited(row, column)

    def _mark_visited(self, row: int, column: int) -> None:
        if self._visited[row, column]:
            return
        self._visited[row, column] = True
        self._visited_count += 1
        unvisited = np.flatnonzero(~self._visited)
        nx, ny = self.cells
        self._first_unvisited_center_m = self._center_m(int(unvisited[0]) if unvisited.size else nx * ny - 1)

    def _center_m(self, index: int) -> tuple[float, float]:
        """(x, y) centre [m] of the cell with row-major ``index``."""
        nx, ny = self.cells
        row, column = divmod(index, nx)
        (x0, x1), (y0, y1) = self.x_range_m, self.y_range_m
        return x0 + (column + 0.5) * (x1 - x0) / nx, y0 + (row + 0.5) * (y1 - y0) / ny

    def visited_cells(self) -> FloatArray:
        """Boolean (ny, nx): cells passed over at survey height."""
        return self._visited.copy()

    def cell_of(self, position_world_m: VectorLike) -> tuple[int, int] | None:
        """(column, row) of the cell under a detector position, or None if it does not count."""
        x, y, z = position_world_m
        if abs(z - self.survey_height_m) > self.height_tolerance_m:
            return None
        (x0, x1), (y0, y1) = self.x_range_m, self.y_range_m
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            return None
        nx, ny = self.cells
        column = min(int((x - x0) / (x1 - x0) * nx), nx - 1)
        row = min(int((y - y0) / (y1 - y0) * ny), ny - 1)
        return column, row

    def record(self, position_world_m: VectorLike, rate_cps: float) -> bool:
        """Add a reading [counts/s] taken at a detector position [m]; whether it counted."""
        if not math.isfinite(rate_cps) or rate_cps < 0.0:
            raise ValueError(f"rate_cps must be finite and >= 0, got {rate_cps!r}")
        cell = self.cell_of(position_world_m)
        if cell is None:
            return False
        column, row = cell
        self._sum[row, column] += rate_cps
        self._count[row, column] += 1
        self._mark_visited(row, column)
        if self._reading_count == len(self._readings):
            self._readings = np.concatenate((self._readings, np.empty_like(self._readings)))
        self._readings[self._reading_count] = (*position_world_m, rate_cps)
        self._reading_count += 1
        return True

    @property
    def coverage(self) -> float:
        """Fraction of cells passed over at survey height (visited or read), 0 to 1."""
        return self._visited_count / self._visited.size

    def dose_map(self) -> FloatArray:
        """Mean count rate per cell [counts/s], shape (ny, nx); NaN where not surveyed."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self._count > 0, self._sum / np.maximum(self._count, 1), np.nan)

    def cell_centers_m(self) -> tuple[FloatArray, FloatArray]:
        """X centres (nx,) and y centres (ny,) of the cells [m]."""
        (x0, x1), (y0, y1) = self.x_range_m, self.y_range_m
        nx, ny = self.cells
        return x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx, y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny

    def first_unvisited_center_m(self) -> tuple[float, float]:
        """(x, y) centre [m] of the first cell not yet passed over, row by row; the last cell's when all are."""
        return self._first_unvisited_center_m

    def estimate_hotspot(self, *, iterations: int = 50) -> HotspotEstimate | None:
        """Fit one buried source plus background to the readings (None with fewer than 4).

        Model: rate = B + S / ((x - xs)^2 + (y - ys)^2 + (z - zd)^2) with zd the assumed
        source depth; (xs, ys, S, B) by damped Gauss-Newton from the hottest reading (see
        :func:`fit_buried_source`).
        """
        count = self._reading_count
        if count < 4:
            return None
        x, y, strength, background = fit_buried_source(
            self._readings[:count], self.source_depth_m, iterations, DETECTOR_RADIUS_M**2
        )
        return HotspotEstimate(
            position_world_m=(float(x), float(y), self.source_depth_m),
            strength_cps_at_1m=float(strength),
            background_cps=float(background),
            readings=count,
        )


@numba.njit(cache=True)
def _scaled_residuals(
    readings: FloatArray, params: FloatArray, depth_m: float, min_distance_sq_m2: float, scale: float
) -> FloatArray:
    """(model - reading) / scale for each reading, (n,)."""
    residuals = np.empty(readings.shape[0])
    for i in range(readings.shape[0]):
        dx, dy, dz = readings[i, 0] - params[0], readings[i, 1] - params[1], readings[i, 2] - depth_m
        distance_sq = max(dx * dx + dy * dy + dz * dz, min_distance_sq_m2)
        residuals[i] = (params[3] + params[2] / distance_sq - readings[i, 3]) / scale
    return residuals


@numba.njit(cache=True)
def _solve_in_place(matrix: FloatArray, rhs: FloatArray) -> None:
    """Solve ``matrix @ x = rhs`` for a small square system by Gaussian elimination with partial pivoting.

    ``rhs`` becomes x; ``matrix`` is overwritten. For the fit's 4 x 4 normal equations a LAPACK
    call's set-up costs more than the elimination.
    """
    n = rhs.shape[0]
    for column in range(n):
        pivot = column
        for candidate in range(column + 1, n):
            if abs(matrix[candidate, column]) > abs(matrix[pivot, column]):
                pivot = candidate
        if pivot != column:
            for k in range(n):
                matrix[column, k], matrix[pivot, k] = matrix[pivot, k], matrix[column, k]
            rhs[column], rhs[pivot] = rhs[pivot], rhs[column]
        for below in range(column + 1, n):
            factor = matrix[below, column] / matrix[column, column]
            for k in range(column, n):
                matrix[below, k] -= factor * matrix[column, k]
            rhs[below] -= factor * rhs[column]
    for column in range(n - 1, -1, -1):
        total = rhs[column]
        for k in range(column + 1, n):
            total -= matrix[column, k] * rhs[k]
        rhs[column] = total / matrix[column, column]


@numba.njit(cache=True)
def fit_buried_source(
    readings: FloatArray, depth_m: float, iterations: int, min_distance_sq_m2: float
) -> tuple[float, float, float, float]:
    """Damped Gauss-Newton fit of one point source at a known depth plus background.

    Compiled: the grid survey refits after every reading (ten a second), on up to a few hundred
    readings.

    Args:
        readings: detector x, y, z [m] and count rate [counts/s] per reading, (n, 4), n >= 4.
        depth_m: the source's assumed z [m].
        iterations: most Gauss-Newton steps (tried ones, accepted or not).
        min_distance_sq_m2: the model's distances are floored at this (the detector's size).

    Returns:
        (source x [m], source y [m], strength [counts/s at 1 m], background [counts/s]),
        started from the hottest reading and the 10th percentile of the rates.
    """
    rate = readings[:, 3]
    hottest = int(np.argmax(rate))
    background = np.percentile(rate, 10.0)
    distance_sq = (readings[hottest, 2] - depth_m) ** 2
    params = np.array(
        [readings[hottest, 0], readings[hottest, 1], max(rate[hottest] - background, 1e-6) * distance_sq, background]
    )
    damping = 1e-3
    scale = max(np.max(rate), 1.0)
    # The residuals of the current parameters are kept from the step that accepted them.
    residuals = _scaled_residuals(readings, params, depth_m, min_distance_sq_m2, scale)
    cost = np.dot(residuals, residuals)
    normal = np.empty((4, 4))
    gradient = np.empty(4)
    row = np.empty(4)
    damped = np.empty((4, 4))
    step = np.empty(4)
    for _ in range(iterations):
        normal[:] = 0.0
        gradient[:] = 0.0
        for i in range(readings.shape[0]):
            dx, dy, dz = readings[i, 0] - params[0], readings[i, 1] - params[1], readings[i, 2] - depth_m
            d2 = max(dx * dx + dy * dy + dz * dz, min_distance_sq_m2)
            row[0] = 2.0 * params[2] * dx / (d2 * d2) / scale
            row[1] = 2.0 * params[2] * dy / (d2 * d2) / scale
            row[2] = 1.0 / d2 / scale
            row[3] = 1.0 / scale
            for a in range(4):
                gradient[a] += row[a] * residuals[i]
                for b in range(a, 4):  # the upper triangle; J^T J is symmetric
                    normal[a, b] += row[a] * row[b]
        for a in range(4):
            for b in range(a):
                normal[a, b] = normal[b, a]
        damped[:] = normal
        for a in range(4):
            damped[a, a] += damping * (normal[a, a] + 1e-12)
            step[a] = -gradient[a]
        _solve_in_place(damped, step)
        candidate = params + step
        candidate_residuals = _scaled_residuals(readings, candidate, depth_m, min_distance_sq_m2, scale)
        candidate_cost = np.dot(candidate_residuals, candidate_residuals)
        if candidate_cost < cost:
            params, cost, residuals = candidate, candidate_cost, candidate_residuals
            damping = max(damping / 3.0, 1e-9)
            if math.sqrt(step[0] * step[0] + step[1] * step[1]) < 1e-6:
                break
        else:
            damping *= 4.0
    return params[0], params[1], params[2], params[3]


class CylinderSurfaceCoverage:
    """Coverage of a cylinder's side and top by a detector passing within a stand-off distance.

    Positions are in the cylinder's own frame: axis along +z from its base (z = 0) to its top.

    Args:
        radius_m: cylinder radius [m].
        height_m: cylinder height [m].
        patches_around: patches around the side.
        patches_along: patch rows along the axis.
        top_patches: patches on the top cap (sectors).
        standoff_m: largest detector-to-surface distance that covers a patch [m].
    """

    def __init__(
        self,
        *,
        radius_m: float,
        height_m: float,
        patches_around: int = 12,
        patches_along: int = 3,
        top_patches: int = 4,
        standoff_m: float = 0.06,
    ) -> None:
        if not (radius_m > 0.0 and height_m > 0.0 and standoff_m > 0.0):
            raise ConfigurationError("radius_m, height_m and standoff_m must be positive")
        angles = (np.arange(patches_around) + 0.5) * 2.0 * np.pi / patches_around
        heights = (np.arange(patches_along) + 0.5) * height_m / patches_along
        side = np.array([(radius_m * np.cos(a), radius_m * np.sin(a), h) for h in heights for a in angles])
        top_angles = (np.arange(top_patches) + 0.5) * 2.0 * np.pi / top_patches
        top = np.array([(0.5 * radius_m * np.cos(a), 0.5 * radius_m * np.sin(a), height_m) for a in top_angles])
        self.patch_centers_m = np.vstack((side, top))
        self.standoff_m = float(standoff_m)
        self.covered = np.zeros(len(self.patch_centers_m), dtype=bool)

    def reset(self) -> None:
        """Forget what was covered."""
        self.covered[:] = False

    def record(self, detector_position_m: VectorLike) -> int:
        """Mark patches within the stand-off of a detector position (cylinder frame); how many new."""
        point = np.asarray(detector_position_m, dtype=float)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise ValueError(f"detector position must be 3 finite numbers, got {detector_position_m!r}")
        near = np.linalg.norm(self.patch_centers_m - point, axis=1) <= self.standoff_m
        new = int(np.count_nonzero(near & ~self.covered))
        self.covered |= near
        return new

    @property
    def coverage(self) -> float:
        """Fraction of patches covered, 0 to 1."""
        return float(np.count_nonzero(self.covered)) / len(self.covered)

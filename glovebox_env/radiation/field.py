"""Radiation field and the handheld probe's counting.

Point sources of given strength, an inverse-square field with a uniform background, simple
shielding as a transmission factor per source (e.g. the floor plate over a hidden hotspot),
and Poisson counting noise over the probe's integration time.

Strength is expressed as the count rate the probe would read at 1 m from the unshielded source
[counts/s at 1 m], so readings need no detector efficiency model: expected rate at a point p is

    rate(p) = background + sum_i transmission_i * strength_i / max(|p - s_i|, r_min)^2

with ``r_min`` the detector's own radius (inside it the inverse square is meaningless).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from glovebox_env.errors import ConfigurationError
from glovebox_env.sim.spatial import FloatArray, VectorLike, vec3

#: Radius of the probe's detector head [m] (the holder's cup fits a 0.028 m head).
DETECTOR_RADIUS_M = 0.028


@dataclass(frozen=True)
class PointSource:
    """A point source.

    Attributes:
        position_world_m: where it is, world frame [m].
        strength_cps_at_1m: count rate it gives the probe at 1 m, unshielded [counts/s].
        transmission: fraction that passes the shielding between source and probe, (0, 1].
        name: label for reports.
    """

    position_world_m: tuple[float, float, float]
    strength_cps_at_1m: float
    transmission: float = 1.0
    name: str = "source"

    def __post_init__(self) -> None:
        position = vec3(self.position_world_m)
        if not all(math.isfinite(value) for value in position):
            raise ConfigurationError(f"PointSource {self.name!r}: position must be finite, got {position}")
        object.__setattr__(self, "position_world_m", position)
        if not (math.isfinite(self.strength_cps_at_1m) and self.strength_cps_at_1m >= 0.0):
            raise ConfigurationError(
                f"PointSource {self.name!r}: strength_cps_at_1m must be >= 0, got {self.strength_cps_at_1m!r}"
            )
        if not (0.0 < self.transmission <= 1.0):
            raise ConfigurationError(
                f"PointSource {self.name!r}: transmission must lie in (0, 1], got {self.transmission!r}"
            )


class RadiationField:
    """Expected count rates and noisy probe readings from a set of point sources.

    Args:
        sources: the point sources.
        background_cps: uniform background count rate [counts/s].
        detector_radius_m: closest distance the inverse square is evaluated at [m].
    """

    def __init__(
        self,
        *,
        sources: Sequence[PointSource],
        background_cps: float = 2.0,
        detector_radius_m: float = DETECTOR_RADIUS_M,
    ) -> None:
        if not (math.isfinite(background_cps) and background_cps >= 0.0):
            raise ConfigurationError(f"background_cps must be >= 0, got {background_cps!r}")
        if not detector_radius_m > 0.0:
            raise ConfigurationError(f"detector_radius_m must be positive, got {detector_radius_m!r}")
        self.sources = tuple(sources)
        self.background_cps = float(background_cps)
        self.detector_radius_m = float(detector_radius_m)
        self._positions = np.array([source.position_world_m for source in self.sources]).reshape(-1, 3)
        self._effective_strength = np.array(
            [source.strength_cps_at_1m * source.transmission for source in self.sources]
        )
        self._strengths: list[float] = self._effective_strength.tolist()

    def expected_rate_cps(
        self, position_world_m: VectorLike, *, source_positions_world_m: FloatArray | None = None
    ) -> float:
        """Noise-free count rate at a point [counts/s] (sources moved as in expected_rates_cps).

        The env asks this of the held probe every step: one point, a handful of sources, so
        plain floats beat the broadcasting of :meth:`expected_rates_cps` (same arithmetic).
        """
        point = np.asarray(position_world_m, dtype=float).ravel().tolist()
        if len(point) != 3:
            raise ValueError(f"a position has 3 coordinates, got {len(point)}")
        x, y, z = point
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            raise ValueError("positions contain NaN or inf")
        sources = self._positions if source_positions_world_m is None else np.asarray(source_positions_world_m, float)
        if sources.shape != self._positions.shape:
            raise ValueError(f"source positions must have shape {self._positions.shape}, got {sources.shape}")
        return self.rate_at_cps(x, y, z, sources.tolist())

    def rate_at_cps(self, x: float, y: float, z: float, source_positions_world_m: list[list[float]]) -> float:
        """:meth:`expected_rate_cps` at (x, y, z) [m] with the sources at the given rows, unchecked.

        For the env's per-step probe reading, whose inputs come from the simulation: a finite
        point and one row per source, in this field's order.
        """
        floor_sq = self.detector_radius_m**2
        total = 0.0
        for (sx, sy, sz), strength in zip(source_positions_world_m, self._strengths, strict=True):
            dx, dy, dz = x - sx, y - sy, z - sz
            total += strength / max(dx * dx + dy * dy + dz * dz, floor_sq)
        return self.background_cps + total

    def expected_rates_cps(
        self, positions_world_m: FloatArray, *, source_positions_world_m: FloatArray | None = None
    ) -> FloatArray:
        """Noise-free count rates at many points [counts/s], positions (N, 3) -> (N,).

        ``source_positions_world_m`` (K, 3) moves the sources (e.g. with the canister carrying
        them); default: where they were defined.
        """
        points = np.asarray(positions_world_m, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3:
            raise ValueError(f"positions must have shape (N, 3), got {points.shape}")
        if not np.all(np.isfinite(points)):
            raise ValueError("positions contain NaN or inf")
        if not self.sources:
            return np.full(points.shape[0], self.background_cps)
        sources = self._positions if source_positions_world_m is None else np.asarray(source_positions_world_m, float)
        if sources.shape != self._positions.shape:
            raise ValueError(f"source positions must have shape {self._positions.shape}, got {sources.shape}")
        offsets = points[:, None, :] - sources[None, :, :]
        distance_sq = np.maximum(np.sum(offsets**2, axis=2), self.detector_radius_m**2)
        return self.background_cps + (self._effective_strength[None, :] / distance_sq).sum(axis=1)

    def read_counts(self, position_world_m: VectorLike, *, integration_time_s: float, rng: np.random.Generator) -> int:
        """Counts the probe registers at a point over ``integration_time_s`` [s] (Poisson)."""
        if not integration_time_s > 0.0:
            raise ValueError(f"integration_time_s must be positive, got {integration_time_s!r}")
        return int(rng.poisson(self.expected_rate_cps(position_world_m) * integration_time_s))

    def read_rate_cps(
        self, position_world_m: VectorLike, *, integration_time_s: float, rng: np.random.Generator
    ) -> float:
        """The probe's count-rate reading [counts/s]: counts over the integration time."""
        counts = self.read_counts(position_world_m, integration_time_s=integration_time_s, rng=rng)
        return counts / integration_time_s


class ProbeCounter:
    """The probe's readout: counts integrated over a window, reported as a rate when it closes.

    Each :meth:`advance` adds ``expected_rate * dt`` to the window's expected counts; when the
    window reaches ``integration_time_s`` the counts are drawn (Poisson) and the reading
    becomes counts / integration time, held until the next window closes. Before the first
    reading, and while the probe is not held, the reading is None.
    """

    def __init__(self, *, integration_time_s: float = 0.1, step_s: float) -> None:
        if not (integration_time_s > 0.0 and step_s > 0.0):
            raise ConfigurationError("integration_time_s and step_s must be positive")
        steps = integration_time_s / step_s
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            raise ConfigurationError(
                f"integration_time_s={integration_time_s} is not a whole number of {step_s} s steps"
            )
        self.integration_time_s = float(integration_time_s)
        self.step_s = float(step_s)
        self._steps_per_window = round(steps)
        self.reset()

    def reset(self) -> None:
        """Clear the window and the reading."""
        self._expected_counts = 0.0
        self._steps = 0
        self.reading_cps: float | None = None
        #: Whether the last advance closed a window (a fresh reading).
        self.fresh = False

    def advance(self, expected_rate_cps: float | None, rng: np.random.Generator) -> float | None:
        """One env step at ``expected_rate_cps`` (None: probe not held); the current reading."""
        if expected_rate_cps is None:
            self.reset()
            return self.reading_cps
        self._expected_counts += expected_rate_cps * self.step_s
        self._steps += 1
        self.fresh = self._steps >= self._steps_per_window
        if self.fresh:
            self.reading_cps = int(rng.poisson(self._expected_counts)) / self.integration_time_s
            self._expected_counts = 0.0
            self._steps = 0
        return self.reading_cps

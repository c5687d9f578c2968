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
from glovebox_env.spatial import FloatArray, VectorLike, vec3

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

    def expected_rate_cps(self, position_world_m: VectorLike) -> float:
        """Noise-free count rate at a point [counts/s]."""
        return float(self.expected_rates_cps(np.asarray(position_world_m, float).reshape(1, 3))[0])

    def expected_rates_cps(self, positions_world_m: FloatArray) -> FloatArray:
        """Noise-free count rates at many points [counts/s], positions (N, 3) -> (N,)."""
        points = np.asarray(positions_world_m, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3:
            raise ValueError(f"positions must have shape (N, 3), got {points.shape}")
        if not np.all(np.isfinite(points)):
            raise ValueError("positions contain NaN or inf")
        if not self.sources:
            return np.full(points.shape[0], self.background_cps)
        offsets = points[:, None, :] - self._positions[None, :, :]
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

"""The slave's reachable target region: an axis-aligned box intersected with a reach sphere."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from glovebox_env.sim.compiled import jitable
from glovebox_env.sim.spatial import FloatArray, Vec3, VectorLike, vec3


class WorkspaceBounds(NamedTuple):
    """The workspace as plain floats, world frame [m] (what :func:`clamp_to_workspace` needs)."""

    box_low: Vec3
    box_high: Vec3
    reach_center: Vec3
    reach_radius_m: float
    reach_radius_sq: float


@jitable
def clamp_to_workspace(position_world_m: VectorLike, bounds: WorkspaceBounds) -> Vec3:
    """The point of ``bounds`` nearest ``position_world_m`` [m]: box first, then the sphere.

    The sphere's centre lies inside the box, so pulling a box point towards it stays in both.
    """
    x, y, z = position_world_m
    x_low, y_low, z_low = bounds.box_low
    x_high, y_high, z_high = bounds.box_high
    x = x_low if x < x_low else x_high if x > x_high else x
    y = y_low if y < y_low else y_high if y > y_high else y
    z = z_low if z < z_low else z_high if z > z_high else z
    cx, cy, cz = bounds.reach_center
    dx, dy, dz = x - cx, y - cy, z - cz
    distance_sq = dx * dx + dy * dy + dz * dz
    if distance_sq > bounds.reach_radius_sq:
        factor = bounds.reach_radius_m / math.sqrt(distance_sq)
        return (cx + dx * factor, cy + dy * factor, cz + dz * factor)
    return (float(x), float(y), float(z))


class SlaveWorkspace:
    """Clamp for commanded TCP targets, world frame [m].

    The box is the glovebox interior less a margin (plus the posting-port sleeve); the sphere is
    centred on the shoulder (joint 2) with the arm's reach to the TCP less a margin that keeps
    the arm out of its straight, singular pose. The sphere centre must lie inside the box, which
    makes clamping to the box and then pulling towards the centre land inside both.
    """

    def __init__(
        self,
        *,
        box_center_world_m: FloatArray,
        box_half_extent_m: FloatArray,
        reach_center_world_m: FloatArray,
        reach_radius_m: float,
    ) -> None:
        center = np.asarray(box_center_world_m, float)
        half = np.asarray(box_half_extent_m, float)
        self.box_low = vec3(center - half)
        self.box_high = vec3(center + half)
        self.reach_center = vec3(reach_center_world_m)
        self.reach_radius_m = float(reach_radius_m)
        self._reach_radius_sq = self.reach_radius_m**2
        if not all(low < c < high for low, c, high in zip(self.box_low, self.reach_center, self.box_high, strict=True)):
            raise ValueError("the reach sphere's centre must lie inside the workspace box")
        if not self.reach_radius_m > 0.0:
            raise ValueError(f"reach_radius_m must be positive, got {reach_radius_m}")
        self.bounds = WorkspaceBounds(
            box_low=self.box_low,
            box_high=self.box_high,
            reach_center=self.reach_center,
            reach_radius_m=self.reach_radius_m,
            reach_radius_sq=self._reach_radius_sq,
        )

    def clamp(self, position_world_m: VectorLike) -> Vec3:
        """The workspace point nearest ``position_world_m`` [m] (exact for the box)."""
        return clamp_to_workspace(position_world_m, self.bounds)

    def contains(self, position_world_m: VectorLike, *, tolerance_m: float = 1e-9) -> bool:
        """Whether ``position_world_m`` lies in the workspace (within ``tolerance_m``)."""
        x, y, z = position_world_m
        in_box = all(
            low - tolerance_m <= value <= high + tolerance_m
            for low, value, high in zip(self.box_low, (x, y, z), self.box_high, strict=True)
        )
        cx, cy, cz = self.reach_center
        distance = math.sqrt((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2)
        return in_box and distance <= self.reach_radius_m + tolerance_m

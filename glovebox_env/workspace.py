"""The slave's reachable target region: an axis-aligned box intersected with a reach sphere."""

from __future__ import annotations

import math

import numpy as np

from glovebox_env.spatial import FloatArray, norm_sq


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
        self.box_low = np.asarray(box_center_world_m, float) - np.asarray(box_half_extent_m, float)
        self.box_high = np.asarray(box_center_world_m, float) + np.asarray(box_half_extent_m, float)
        self.reach_center = np.asarray(reach_center_world_m, float).copy()
        self.reach_radius_m = float(reach_radius_m)
        self._reach_radius_sq = self.reach_radius_m**2
        self._box_bounds = (tuple(self.box_low.tolist()), tuple(self.box_high.tolist()))
        self._reach_center_floats = tuple(self.reach_center.tolist())
        if not (np.all(self.box_low < self.reach_center) and np.all(self.reach_center < self.box_high)):
            raise ValueError("the reach sphere's centre must lie inside the workspace box")
        if not self.reach_radius_m > 0.0:
            raise ValueError(f"reach_radius_m must be positive, got {reach_radius_m}")

    def clamp(self, position_world_m: FloatArray) -> FloatArray:
        """The workspace point nearest ``position_world_m`` (exact for the box).

        Returns the argument itself (the same object) when it already lies inside.
        """
        x, y, z = position_world_m.tolist()
        (x_low, y_low, z_low), (x_high, y_high, z_high) = self._box_bounds
        cx, cy, cz = self._reach_center_floats
        inside_box = x_low <= x <= x_high and y_low <= y <= y_high and z_low <= z <= z_high
        if inside_box and (x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2 <= self._reach_radius_sq:
            return position_world_m
        clamped = position_world_m
        if not inside_box:
            clamped = np.minimum(np.maximum(position_world_m, self.box_low), self.box_high)
        offset = clamped - self.reach_center
        distance_sq = norm_sq(offset)
        if distance_sq > self._reach_radius_sq:
            clamped = self.reach_center + offset * (self.reach_radius_m / math.sqrt(distance_sq))
        return clamped

    def contains(self, position_world_m: FloatArray, *, tolerance_m: float = 1e-9) -> bool:
        """Whether ``position_world_m`` lies in the workspace (within ``tolerance_m``)."""
        in_box = bool(
            np.all(position_world_m >= self.box_low - tolerance_m)
            and np.all(position_world_m <= self.box_high + tolerance_m)
        )
        offset = position_world_m - self.reach_center
        return in_box and math.sqrt(float(offset @ offset)) <= self.reach_radius_m + tolerance_m

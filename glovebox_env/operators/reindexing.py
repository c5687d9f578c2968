"""When and how a person re-indexes the master: the clutch habit shared by the operators.

The vectors are 3-sequences of floats (tuples, or numpy rows); the checks run every env step,
so they use plain float arithmetic.
"""

from __future__ import annotations

import math

from glovebox_env.haptics.master_params import MasterParams
from glovebox_env.sim.compiled import jitable
from glovebox_env.sim.spatial import Vec3, VectorLike


def heading_out(
    *,
    handle_position_m: VectorLike,
    handle_rotation_rad: VectorLike,
    velocity_m_s: VectorLike,
    rate_rad_s: VectorLike,
    threshold: float,
    params: MasterParams,
) -> bool:
    """Whether the next motion would take the handle past ``threshold`` of its range.

    ``threshold`` is a fraction of the workspace half-extent (per axis) and of the rotation
    range; only motion that goes further out counts.
    """
    x, y, z = handle_position_m
    rx, ry, rz = handle_rotation_rad
    vx, vy, vz = velocity_m_s
    wx, wy, wz = rate_rad_s
    return motion_heads_out(
        (x, y, z),
        (rx, ry, rz),
        (vx, vy, vz),
        (wx, wy, wz),
        threshold * params.workspace_half_extent_m,
        threshold * params.rotation_range_rad,
    )


@jitable
def motion_heads_out(
    handle_position_m: Vec3,
    handle_rotation_rad: Vec3,
    velocity_m_s: Vec3,
    rate_rad_s: Vec3,
    edge_m: float,
    turn_rad: float,
) -> bool:
    """:func:`heading_out` with the threshold applied: past ``edge_m`` on an axis, or ``turn_rad``."""
    for axis in range(3):
        position = handle_position_m[axis]
        velocity = velocity_m_s[axis]
        # Further out along an axis already past the edge (a zero velocity is not moving out).
        if abs(position) > edge_m and (velocity > 0.0 if position > 0.0 else velocity < 0.0):
            return True
    rx, ry, rz = handle_rotation_rad
    wx, wy, wz = rate_rad_s
    turned = math.sqrt(rx * rx + ry * ry + rz * rz)
    return turned > turn_rad and wx * rx + wy * ry + wz * rz > 0.0


def recentred(
    *, handle_position_m: VectorLike, handle_rotation_rad: VectorLike, fraction: float, params: MasterParams
) -> bool:
    """Whether the hand is back within ``fraction`` of the centre and of the neutral rotation."""
    x, y, z = handle_position_m
    rx, ry, rz = handle_rotation_rad
    return bool(
        max(abs(x), abs(y), abs(z)) < fraction * params.workspace_half_extent_m
        and math.sqrt(rx * rx + ry * ry + rz * rz) < fraction * params.rotation_range_rad
    )

"""When and how a person re-indexes the master: the clutch habit shared by the operators."""

from __future__ import annotations

import numpy as np

from glovebox_env.master_params import MasterParams
from glovebox_env.spatial import FloatArray, norm


def heading_out(
    *,
    handle_position_m: FloatArray,
    handle_rotation_rad: FloatArray,
    velocity_m_s: FloatArray,
    rate_rad_s: FloatArray,
    threshold: float,
    params: MasterParams,
) -> bool:
    """Whether the next motion would take the handle past ``threshold`` of its range.

    ``threshold`` is a fraction of the workspace half-extent (per axis) and of the rotation
    range; only motion that goes further out counts.
    """
    half = params.workspace_half_extent_m
    moving_out = (np.abs(handle_position_m) > threshold * half) & (np.sign(velocity_m_s) == np.sign(handle_position_m))
    turning_out = bool(
        norm(handle_rotation_rad) > threshold * params.rotation_range_rad
        and float(rate_rad_s @ handle_rotation_rad) > 0.0
    )
    return bool(moving_out.any()) or turning_out


def recentred(
    *, handle_position_m: FloatArray, handle_rotation_rad: FloatArray, fraction: float, params: MasterParams
) -> bool:
    """Whether the hand is back within ``fraction`` of the centre and of the neutral rotation."""
    return bool(
        float(np.max(np.abs(handle_position_m))) < fraction * params.workspace_half_extent_m
        and norm(handle_rotation_rad) < fraction * params.rotation_range_rad
    )

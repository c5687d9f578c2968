"""A fixed-length delay line for the master-to-slave command channel."""

from __future__ import annotations

import numpy as np

from glovebox_env.sim.compiled import jitable
from glovebox_env.sim.spatial import FloatArray, Quat, Vec3, vec3
from glovebox_env.sim.spatial import quat as as_quat


@jitable
def delay_push(buffer: FloatArray, head: int, position_m: Vec3, quat: Quat) -> tuple[Vec3, Quat, int]:
    """Put a pose into the ring ``buffer`` (delay, 7) at ``head``; returns the pose that leaves.

    Returns (position, quaternion, the next head).
    """
    row = buffer[head]
    leaving_position = (row[0], row[1], row[2])
    leaving_quat = (row[3], row[4], row[5], row[6])
    row[0], row[1], row[2] = position_m
    row[3], row[4], row[5], row[6] = quat
    return leaving_position, leaving_quat, (head + 1) % buffer.shape[0]


@jitable
def delay_fill(buffer: FloatArray, position_m: Vec3, quat: Quat) -> None:
    """Fill the ring ``buffer`` (delay, 7) with one pose: position [m] then quaternion."""
    for row in range(buffer.shape[0]):
        buffer[row, 0], buffer[row, 1], buffer[row, 2] = position_m
        buffer[row, 3], buffer[row, 4], buffer[row, 5], buffer[row, 6] = quat


class CommandDelay:
    """Returns the pose pushed ``delay_ticks`` pushes ago (the initial pose until then)."""

    def __init__(self, *, delay_ticks: int) -> None:
        if delay_ticks < 0:
            raise ValueError(f"delay_ticks must be >= 0, got {delay_ticks}")
        self.delay_ticks = delay_ticks
        #: The poses in flight, position [m] then quaternion, one row per tick of delay.
        self.buffer = np.zeros((max(1, delay_ticks), 7))
        #: The row the next push replaces (the oldest pose).
        self.head = 0

    def reset(self, position_m: Vec3, quat: Quat) -> None:
        """Fill the line with one pose."""
        delay_fill(self.buffer, position_m, quat)
        self.head = 0

    def push(self, position_m: Vec3, quat: Quat) -> tuple[Vec3, Quat]:
        """Insert a pose and return the one that leaves the line now."""
        if self.delay_ticks == 0:
            return position_m, quat
        leaving_position, leaving_quat, self.head = delay_push(self.buffer, self.head, position_m, quat)
        return vec3(leaving_position), as_quat(leaving_quat)

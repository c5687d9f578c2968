"""The slave-side assist channel: what an assist policy may command, and how it is blended."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from glovebox_env.errors import InvalidActionError
from glovebox_env.sim.spatial import FloatArray


def _finite_vector(value: object, size: int, name: str) -> FloatArray:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (size,):
        raise InvalidActionError(f"AssistCommand.{name} must have shape ({size},), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidActionError(f"AssistCommand.{name} contains NaN or inf: {array}")
    return array


@dataclass(frozen=True)
class AssistCommand:
    """A command on the slave side, blended with the operator's.

    Give either a pose target or a twist (or neither, to blend only the gripper).

    Attributes:
        blend_weight: share of the assist in the commanded target, 0 (operator) to 1 (assist).
        target_position_world_m: TCP target position, world frame [m], (3,).
        target_quat_world: TCP target orientation, unit quaternion (w, x, y, z), (4,). A pose
            target that gives only a position (or only an orientation) leaves the other to the
            operator.
        twist_world: TCP velocity [m/s, rad/s], world frame, (6,), integrated from the commanded
            target when the command starts.
        gripper_closure: gripper command 0 (open) to 1 (closed), blended by ``blend_weight``;
            None leaves the gripper to the operator.
    """

    blend_weight: float
    target_position_world_m: FloatArray | None = None
    target_quat_world: FloatArray | None = None
    twist_world: FloatArray | None = None
    gripper_closure: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.blend_weight) and 0.0 <= self.blend_weight <= 1.0):
            raise InvalidActionError(f"AssistCommand.blend_weight must lie in [0, 1], got {self.blend_weight!r}")
        pose_given = self.target_position_world_m is not None or self.target_quat_world is not None
        if pose_given and self.twist_world is not None:
            raise InvalidActionError("AssistCommand takes a pose target or a twist, not both")
        if self.target_position_world_m is not None:
            object.__setattr__(
                self,
                "target_position_world_m",
                _finite_vector(self.target_position_world_m, 3, "target_position_world_m"),
            )
        if self.target_quat_world is not None:
            quat = _finite_vector(self.target_quat_world, 4, "target_quat_world")
            norm = float(np.linalg.norm(quat))
            if not abs(norm - 1.0) < 1e-3:
                raise InvalidActionError(f"AssistCommand.target_quat_world must be a unit quaternion, norm {norm:.6g}")
            object.__setattr__(self, "target_quat_world", quat / norm)
        if self.twist_world is not None:
            object.__setattr__(self, "twist_world", _finite_vector(self.twist_world, 6, "twist_world"))
        if self.gripper_closure is not None and not (
            math.isfinite(self.gripper_closure) and 0.0 <= self.gripper_closure <= 1.0
        ):
            raise InvalidActionError(f"AssistCommand.gripper_closure must lie in [0, 1], got {self.gripper_closure!r}")

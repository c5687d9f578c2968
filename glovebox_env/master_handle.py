"""The master handle held by a compliant human hand.

The operator's action moves the *hand*; the handle follows the hand through the hand's
stiffness, so the rendered feedback wrench pushes the handle away from where the hand would
put it by ``force / stiffness`` (reached with a first-order lag, time constant
``time_constant_s``, which avoids an algebraic loop with the renderer). Hand and handle both stay inside the device's mechanical range: a workspace cube of
half side ``workspace_half_extent_m`` and a rotation cone of ``rotation_range_rad`` about the
neutral orientation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from glovebox_env.errors import ConfigurationError
from glovebox_env.master_params import MasterParams
from glovebox_env.spatial import (
    IDENTITY_QUAT,
    FloatArray,
    clamp_norm,
    norm6_sq,
    norm_sq,
    quat_from_rotvec,
    quat_multiply,
    rotate_world,
    rotvec_from_quat,
)


@dataclass(frozen=True)
class HandParams:
    """Mechanical impedance of the operator's grip on the handle.

    Attributes:
        stiffness_n_per_m: translational hand stiffness [N/m] (relaxed grip: a few hundred).
        rot_stiffness_nm_per_rad: rotational hand stiffness [N m/rad].
        time_constant_s: lag of the handle's deflection behind the force [s].

    """

    stiffness_n_per_m: float = 300.0
    rot_stiffness_nm_per_rad: float = 5.0
    time_constant_s: float = 0.03

    def __post_init__(self) -> None:
        for name in ("stiffness_n_per_m", "rot_stiffness_nm_per_rad", "time_constant_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigurationError(f"HandParams.{name} must be positive, got {value!r}")


_ZERO6 = np.zeros(6)
_ZERO6.flags.writeable = False
#: Deflections below 1e-9 m (or rad) are dropped.
_NEGLIGIBLE_SQ = 1e-18


def _clamp_rotation(quat: FloatArray, limit_rad: float) -> FloatArray:
    # The rotation angle is 2 acos(|w|): within the limit iff |w| >= cos(limit / 2).
    if abs(float(quat[0])) >= math.cos(0.5 * limit_rad):
        return quat
    return quat_from_rotvec(clamp_norm(rotvec_from_quat(quat), limit_rad))


class MasterHandle:
    """Hand pose (what the operator intends) and handle pose (where the device is), master frame.

    Per env step call :meth:`begin_step` with the hand's velocity, then :meth:`tick` once per
    haptic tick with the wrench the device renders.
    """

    def __init__(self, *, master_params: MasterParams, hand_params: HandParams, tick_s: float) -> None:
        self.master_params = master_params
        self.hand_params = hand_params
        self.tick_s = tick_s
        alpha = min(1.0, tick_s / hand_params.time_constant_s)
        compliance = np.array(
            [1.0 / hand_params.stiffness_n_per_m] * 3 + [1.0 / hand_params.rot_stiffness_nm_per_rad] * 3
        )
        self._keep = 1.0 - alpha
        self._gain = alpha * compliance
        self._half = master_params.workspace_half_extent_m
        self._rotation_limit = master_params.rotation_range_rad
        self._displacement_m = np.zeros(3)
        self._turn_quat: FloatArray | None = None
        self.reset()

    def reset(self, *, position_m: FloatArray | None = None, quat: FloatArray | None = None) -> None:
        """Put hand and handle at ``position_m`` / ``quat`` (default: workspace centre, neutral)."""
        self.hand_position_m = np.zeros(3) if position_m is None else np.array(position_m, float)
        self.hand_quat = IDENTITY_QUAT.copy() if quat is None else np.array(quat, float)
        self.deflection = _ZERO6
        self.handle_position_m = self.hand_position_m.copy()
        self.handle_quat = self.hand_quat.copy()
        self._displacement_m = np.zeros(3)
        self._turn_quat = None

    def begin_step(self, *, velocity_m_s: FloatArray, rate_rad_s: FloatArray) -> None:
        """Hold the hand's velocity [m/s] and angular velocity [rad/s], master frame, (3,) each."""
        self._displacement_m = velocity_m_s * self.tick_s
        self._turn_quat = quat_from_rotvec(rate_rad_s * self.tick_s) if norm_sq(rate_rad_s) > 0.0 else None

    def tick(self, feedback_wrench_master: FloatArray) -> None:
        """Advance one haptic tick under the rendered force [N] and torque [N m], (6,)."""
        half = self._half
        position = self.hand_position_m + self._displacement_m
        x, y, z = position.tolist()
        if x > half or x < -half or y > half or y < -half or z > half or z < -half:
            position = np.minimum(np.maximum(position, -half), half)
        self.hand_position_m = position
        hand_quat = self.hand_quat
        if self._turn_quat is not None:
            hand_quat = _clamp_rotation(quat_multiply(self._turn_quat, hand_quat), self._rotation_limit)
            self.hand_quat = hand_quat

        deflection = self.deflection
        if deflection is _ZERO6 and norm6_sq(feedback_wrench_master) == 0.0:
            self.handle_position_m = position
            self.handle_quat = hand_quat
            return
        # First-order approach to wrench / stiffness: d <- (1 - a) d + a C w.
        deflection = deflection * self._keep + self._gain * feedback_wrench_master
        if norm6_sq(deflection) < _NEGLIGIBLE_SQ:
            # A deflection that has died away is dropped, so free motion skips this work.
            self.deflection = _ZERO6
            self.handle_position_m = position
            self.handle_quat = hand_quat
            return
        self.deflection = deflection
        handle = position + deflection[:3]
        x, y, z = handle.tolist()
        if x > half or x < -half or y > half or y < -half or z > half or z < -half:
            handle = np.minimum(np.maximum(handle, -half), half)
        self.handle_position_m = handle
        rotation = deflection[3:]
        if norm_sq(rotation) < _NEGLIGIBLE_SQ:
            self.handle_quat = hand_quat
        else:
            self.handle_quat = _clamp_rotation(rotate_world(hand_quat, rotation), self._rotation_limit)

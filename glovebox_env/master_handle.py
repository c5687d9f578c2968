"""The master handle held by a compliant human hand.

The operator's action moves the *hand*; the handle follows the hand through the hand's
stiffness, so the rendered feedback wrench pushes the handle away from where the hand would
put it by ``force / stiffness`` (reached with a first-order lag, time constant
``time_constant_s``, which avoids an algebraic loop with the renderer). Hand and handle both
stay inside the device's mechanical range: a workspace cube of half side
``workspace_half_extent_m`` and a rotation cone of ``rotation_range_rad`` about the neutral
orientation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from glovebox_env.master_params import MasterParams
from glovebox_env.spatial import (
    IDENTITY_QUAT,
    ZERO3,
    Quat,
    Vec3,
    VectorLike,
    clamp_norm,
    quat,
    quat_from_rotvec,
    quat_multiply,
    rotate_world,
    rotvec_from_quat,
    vec3,
)
from glovebox_env.validation import require_positive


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
        require_positive(self)


#: Deflections below 1e-9 m (or rad) are dropped.
_NEGLIGIBLE_SQ = 1e-18
_NO_DEFLECTION = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _clamp_rotation(orientation: Quat, limit_rad: float, cos_half_limit: float) -> Quat:
    # The rotation angle is 2 acos(|w|): within the limit iff |w| >= cos(limit / 2).
    if abs(orientation[0]) >= cos_half_limit:
        return orientation
    return quat_from_rotvec(clamp_norm(rotvec_from_quat(orientation), limit_rad))


def _clamp_cube(x: float, y: float, z: float, half: float) -> Vec3:
    return (
        -half if x < -half else half if x > half else x,
        -half if y < -half else half if y > half else y,
        -half if z < -half else half if z > half else z,
    )


class MasterHandle:
    """Hand pose (what the operator intends) and handle pose (where the device is), master frame.

    Per env step call :meth:`begin_step` with the hand's velocity, then :meth:`tick` once per
    haptic tick with the wrench the device renders. Positions are ``Vec3`` [m], orientations
    ``Quat`` tuples.
    """

    def __init__(self, *, master_params: MasterParams, hand_params: HandParams, tick_s: float) -> None:
        self.master_params = master_params
        self.hand_params = hand_params
        self.tick_s = tick_s
        alpha = min(1.0, tick_s / hand_params.time_constant_s)
        self._keep = 1.0 - alpha
        self._gain_force = alpha / hand_params.stiffness_n_per_m
        self._gain_torque = alpha / hand_params.rot_stiffness_nm_per_rad
        self._half = master_params.workspace_half_extent_m
        self._rotation_limit = master_params.rotation_range_rad
        self._cos_half_limit = math.cos(0.5 * master_params.rotation_range_rad)
        self._displacement_m: Vec3 = ZERO3
        self._turn_quat: Quat | None = None
        self.reset()

    def reset(self, *, position_m: VectorLike | None = None, orientation: VectorLike | None = None) -> None:
        """Put hand and handle at ``position_m`` / ``orientation`` (default: centre, neutral)."""
        self.hand_position_m: Vec3 = ZERO3 if position_m is None else vec3(position_m)
        self.hand_quat: Quat = IDENTITY_QUAT if orientation is None else quat(orientation)
        #: Handle minus hand: translation [m] then rotation vector [rad].
        self.deflection: tuple[float, ...] = _NO_DEFLECTION
        self.handle_position_m: Vec3 = self.hand_position_m
        self.handle_quat: Quat = self.hand_quat
        self._displacement_m = ZERO3
        self._turn_quat = None

    def begin_step(self, *, velocity_m_s: VectorLike, rate_rad_s: VectorLike) -> None:
        """Hold the hand's velocity [m/s] and angular velocity [rad/s], master frame, for a step."""
        dt = self.tick_s
        vx, vy, vz = velocity_m_s
        self._displacement_m = (vx * dt, vy * dt, vz * dt)
        wx, wy, wz = rate_rad_s
        turning = wx != 0.0 or wy != 0.0 or wz != 0.0
        self._turn_quat = quat_from_rotvec((wx * dt, wy * dt, wz * dt)) if turning else None

    def tick(self, feedback_wrench_master: VectorLike) -> None:
        """Advance one haptic tick under the rendered force [N] and torque [N m], (6,)."""
        half = self._half
        hx, hy, hz = self.hand_position_m
        dx, dy, dz = self._displacement_m
        position = _clamp_cube(hx + dx, hy + dy, hz + dz, half)
        self.hand_position_m = position
        hand_quat = self.hand_quat
        if self._turn_quat is not None:
            hand_quat = _clamp_rotation(
                quat_multiply(self._turn_quat, hand_quat), self._rotation_limit, self._cos_half_limit
            )
            self.hand_quat = hand_quat

        fx, fy, fz, tx, ty, tz = feedback_wrench_master
        deflection = self.deflection
        if deflection is _NO_DEFLECTION and not (fx or fy or fz or tx or ty or tz):
            self.handle_position_m = position
            self.handle_quat = hand_quat
            return
        # First-order approach to wrench / stiffness: d <- (1 - a) d + a w / k.
        keep, gain_force, gain_torque = self._keep, self._gain_force, self._gain_torque
        px, py, pz, rx, ry, rz = deflection
        px, py, pz = keep * px + gain_force * fx, keep * py + gain_force * fy, keep * pz + gain_force * fz
        rx, ry, rz = keep * rx + gain_torque * tx, keep * ry + gain_torque * ty, keep * rz + gain_torque * tz
        translation_sq = px * px + py * py + pz * pz
        rotation_sq = rx * rx + ry * ry + rz * rz
        if translation_sq + rotation_sq < _NEGLIGIBLE_SQ:
            # A deflection that has died away is dropped, so free motion skips this work.
            self.deflection = _NO_DEFLECTION
            self.handle_position_m = position
            self.handle_quat = hand_quat
            return
        self.deflection = (px, py, pz, rx, ry, rz)
        self.handle_position_m = _clamp_cube(position[0] + px, position[1] + py, position[2] + pz, half)
        if rotation_sq < _NEGLIGIBLE_SQ:
            self.handle_quat = hand_quat
        else:
            self.handle_quat = _clamp_rotation(
                rotate_world(hand_quat, (rx, ry, rz)), self._rotation_limit, self._cos_half_limit
            )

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
from typing import NamedTuple

from glovebox_env.haptics.master_params import MasterParams
from glovebox_env.sim.compiled import jitable
from glovebox_env.sim.spatial import (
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
Deflection = tuple[float, float, float, float, float, float]


class HandleConstants(NamedTuple):
    """The handle's settings as plain floats (what :func:`advance_handle` needs)."""

    #: Share of the deflection kept per tick (1 - tick / time constant).
    keep: float
    #: Deflection approached per tick per newton [m/N] and per newton metre [rad/(N m)].
    force_gain_m_per_n: float
    torque_gain_rad_per_nm: float
    half_extent_m: float
    rotation_limit_rad: float
    rotation_limit_cos_half: float


@jitable
def _clamp_rotation(orientation: Quat, limit_rad: float, cos_half_limit: float) -> Quat:
    # The rotation angle is 2 acos(|w|): within the limit iff |w| >= cos(limit / 2).
    if abs(orientation[0]) >= cos_half_limit:
        return orientation
    return quat_from_rotvec(clamp_norm(rotvec_from_quat(orientation), limit_rad))


@jitable
def _clamp_cube(x: float, y: float, z: float, half: float) -> Vec3:
    return (
        -half if x < -half else half if x > half else x,
        -half if y < -half else half if y > half else y,
        -half if z < -half else half if z > half else z,
    )


@jitable
def advance_handle(
    hand_position_m: Vec3,
    hand_quat: Quat,
    deflection: Deflection,
    displacement_m: Vec3,
    turn_quat: Quat,
    turning: bool,
    feedback_wrench_master: VectorLike,
    constants: HandleConstants,
) -> tuple[Vec3, Quat, Deflection, Vec3, Quat]:
    """One haptic tick: (hand position, hand quat, deflection, handle position, handle quat).

    The hand moves by ``displacement_m`` [m] and, when ``turning``, turns by ``turn_quat``;
    the handle's deflection from it approaches the rendered wrench [N, N m] over the stiffness.
    """
    half = constants.half_extent_m
    hx, hy, hz = hand_position_m
    dx, dy, dz = displacement_m
    position = _clamp_cube(hx + dx, hy + dy, hz + dz, half)
    if turning:
        hand_quat = _clamp_rotation(
            quat_multiply(turn_quat, hand_quat), constants.rotation_limit_rad, constants.rotation_limit_cos_half
        )
    fx, fy, fz, tx, ty, tz = feedback_wrench_master
    if deflection == _NO_DEFLECTION and not (fx or fy or fz or tx or ty or tz):
        return position, hand_quat, _NO_DEFLECTION, position, hand_quat
    # First-order approach to wrench / stiffness: d <- (1 - a) d + a w / k.
    keep, gain_force, gain_torque = constants.keep, constants.force_gain_m_per_n, constants.torque_gain_rad_per_nm
    px, py, pz, rx, ry, rz = deflection
    px, py, pz = keep * px + gain_force * fx, keep * py + gain_force * fy, keep * pz + gain_force * fz
    rx, ry, rz = keep * rx + gain_torque * tx, keep * ry + gain_torque * ty, keep * rz + gain_torque * tz
    translation_sq = px * px + py * py + pz * pz
    rotation_sq = rx * rx + ry * ry + rz * rz
    if translation_sq + rotation_sq < _NEGLIGIBLE_SQ:
        # A deflection that has died away is dropped, so free motion skips this work.
        return position, hand_quat, _NO_DEFLECTION, position, hand_quat
    handle_position = _clamp_cube(position[0] + px, position[1] + py, position[2] + pz, half)
    handle_quat = hand_quat
    if rotation_sq >= _NEGLIGIBLE_SQ:
        handle_quat = _clamp_rotation(
            rotate_world(hand_quat, (rx, ry, rz)), constants.rotation_limit_rad, constants.rotation_limit_cos_half
        )
    return position, hand_quat, (px, py, pz, rx, ry, rz), handle_position, handle_quat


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
        self.constants = HandleConstants(
            keep=1.0 - alpha,
            force_gain_m_per_n=alpha / hand_params.stiffness_n_per_m,
            torque_gain_rad_per_nm=alpha / hand_params.rot_stiffness_nm_per_rad,
            half_extent_m=float(master_params.workspace_half_extent_m),
            rotation_limit_rad=float(master_params.rotation_range_rad),
            rotation_limit_cos_half=math.cos(0.5 * master_params.rotation_range_rad),
        )
        #: The hand's motion per tick during this env step: translation [m] and, while
        #: ``step_turning``, rotation (a unit quaternion).
        self.step_displacement_m: Vec3 = ZERO3
        self.step_turn_quat: Quat = IDENTITY_QUAT
        self.step_turning = False
        self.reset()

    def reset(self, *, position_m: VectorLike | None = None, orientation: VectorLike | None = None) -> None:
        """Put hand and handle at ``position_m`` / ``orientation`` (default: centre, neutral)."""
        self.hand_position_m: Vec3 = ZERO3 if position_m is None else vec3(position_m)
        self.hand_quat: Quat = IDENTITY_QUAT if orientation is None else quat(orientation)
        #: Handle minus hand: translation [m] then rotation vector [rad].
        self.deflection: Deflection = _NO_DEFLECTION
        self.handle_position_m: Vec3 = self.hand_position_m
        self.handle_quat: Quat = self.hand_quat
        self.step_displacement_m = ZERO3
        self.step_turn_quat = IDENTITY_QUAT
        self.step_turning = False

    def begin_step(self, *, velocity_m_s: VectorLike, rate_rad_s: VectorLike) -> None:
        """Hold the hand's velocity [m/s] and angular velocity [rad/s], master frame, for a step."""
        dt = self.tick_s
        vx, vy, vz = velocity_m_s
        self.step_displacement_m = (vx * dt, vy * dt, vz * dt)
        wx, wy, wz = rate_rad_s
        self.step_turning = wx != 0.0 or wy != 0.0 or wz != 0.0
        self.step_turn_quat = quat_from_rotvec((wx * dt, wy * dt, wz * dt)) if self.step_turning else IDENTITY_QUAT

    def tick(self, feedback_wrench_master: VectorLike) -> None:
        """Advance one haptic tick under the rendered force [N] and torque [N m], (6,)."""
        (
            self.hand_position_m,
            self.hand_quat,
            self.deflection,
            self.handle_position_m,
            self.handle_quat,
        ) = advance_handle(
            self.hand_position_m,
            self.hand_quat,
            self.deflection,
            self.step_displacement_m,
            self.step_turn_quat,
            self.step_turning,
            tuple(feedback_wrench_master),
            self.constants,
        )

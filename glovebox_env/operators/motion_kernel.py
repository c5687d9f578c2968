"""The simulated operator's per-step reach arithmetic, compiled.

On each env step of a reach the operator follows its minimum-jerk profile with a proportional
correction, adds motor noise and tremor, yields to the force feedback, checks whether the motion
would take the handle past its clutch threshold and scales the result into the action. That is a
few hundred float operations on 3-vectors and quaternions; interpreted, they cost as much as the
rest of the env step's bookkeeping. :func:`reach_motion` does them in one compiled call. Its
pieces are :func:`~glovebox_env.sim.compiled.jitable`, so the interpreted paths (the clutch habit in
:mod:`~glovebox_env.operators.reindexing`, the scripted master) share the same functions. The
random draws stay with the caller's generator, so a seeded operator keeps its random stream.
"""

from __future__ import annotations

import math
import sys
from typing import NamedTuple

import numba

from glovebox_env.operators import reindexing
from glovebox_env.operators.reindexing import motion_heads_out
from glovebox_env.sim import compiled, spatial
from glovebox_env.sim.compiled import drop_stale_cache, jitable
from glovebox_env.sim.spatial import Quat, Vec3, quat_error_world, rotate_world, rotvec_from_quat

Motion6 = tuple[float, float, float, float, float, float]


class MotionConstants(NamedTuple):
    """What one operator's reach arithmetic reads that stays fixed (see :class:`~glovebox_env.operators.persona.Persona`)."""

    #: Proportional correction towards the profile's reference [1/s].
    tracking_gain_per_s: float
    #: The motor noise's low-pass factor per env step [-] and its size per unit speed [-].
    noise_alpha: float
    noise_fraction: float
    tremor_amplitude_m: float
    tremor_frequency_hz: float
    tremor_phase_rad: float
    #: Unit vector the tremor moves along, world frame.
    tremor_axis: Vec3
    #: Per-step adaptation factor to a steady force [-], and the force beyond it that is yielded to [N].
    load_alpha: float
    yield_force_n: float
    #: TCP motion per handle motion [-] and the action's full-scale handle speed [m/s] and rate [rad/s].
    motion_scale: float
    max_handle_speed_m_s: float
    max_handle_rate_rad_s: float
    #: Handle offset [m] and turn [rad] past which the operator re-indexes.
    clutch_edge_m: float
    clutch_turn_rad: float


@jitable
def unit_clip(value: float) -> float:
    """``value`` clipped to [-1, 1]."""
    return -1.0 if value < -1.0 else 1.0 if value > 1.0 else value


@jitable
def tracking_velocity(
    start: Vec3, goal: Vec3, tcp: Vec3, fraction: float, rate_fraction: float, duration_s: float, gain_per_s: float
) -> Vec3:
    """Velocity [m/s] along the minimum-jerk profile plus the correction towards its reference."""
    sx, sy, sz = start
    gx, gy, gz = goal
    px, py, pz = tcp
    rx, ry, rz = sx + (gx - sx) * fraction, sy + (gy - sy) * fraction, sz + (gz - sz) * fraction
    return (
        (gx - sx) * rate_fraction / duration_s + gain_per_s * (rx - px),
        (gy - sy) * rate_fraction / duration_s + gain_per_s * (ry - py),
        (gz - sz) * rate_fraction / duration_s + gain_per_s * (rz - pz),
    )


@jitable
def humanised(
    velocity: Vec3, rate: Vec3, noise: Motion6, draw: Motion6, time_s: float, constants: MotionConstants
) -> tuple[Vec3, Vec3, Motion6]:
    """``velocity`` [m/s] and ``rate`` [rad/s] with low-passed motor noise and tremor; the new noise.

    The noise's standard deviation is proportional to the speed asked for (``draw``: six
    standard normal numbers); the tremor is a sinusoid along a fixed axis.
    """
    vx, vy, vz = velocity
    wx, wy, wz = rate
    alpha = constants.noise_alpha
    root_alpha = math.sqrt(alpha)
    linear_scale = math.sqrt(vx * vx + vy * vy + vz * vz) * constants.noise_fraction / root_alpha
    angular_scale = math.sqrt(wx * wx + wy * wy + wz * wz) * constants.noise_fraction / root_alpha
    n0, n1, n2, n3, n4, n5 = noise
    d0, d1, d2, d3, d4, d5 = draw
    n0 += alpha * (d0 * linear_scale - n0)
    n1 += alpha * (d1 * linear_scale - n1)
    n2 += alpha * (d2 * linear_scale - n2)
    n3 += alpha * (d3 * angular_scale - n3)
    n4 += alpha * (d4 * angular_scale - n4)
    n5 += alpha * (d5 * angular_scale - n5)
    omega = 2.0 * math.pi * constants.tremor_frequency_hz
    tremor = constants.tremor_amplitude_m * omega * math.cos(omega * time_s + constants.tremor_phase_rad)
    tx, ty, tz = constants.tremor_axis
    return (
        (vx + n0 + tremor * tx, vy + n1 + tremor * ty, vz + n2 + tremor * tz),
        (wx + n3, wy + n4, wz + n5),
        (n0, n1, n2, n3, n4, n5),
    )


@jitable
def yielded(velocity: Vec3, force_n: Vec3, expected_force_n: Vec3, constants: MotionConstants) -> tuple[Vec3, Vec3]:
    """``velocity`` [m/s] less what pushes into an unexpected force, and the new expected force [N].

    A steady load (a carried object's weight) is held, not yielded to: the person reacts to the
    force beyond what it has got used to (``expected_force_n``, a low-passed force).
    """
    alpha = constants.load_alpha
    ex, ey, ez = expected_force_n
    fx, fy, fz = force_n
    ex, ey, ez = ex + alpha * (fx - ex), ey + alpha * (fy - ey), ez + alpha * (fz - ez)
    dx, dy, dz = fx - ex, fy - ey, fz - ez
    magnitude = math.sqrt(dx * dx + dy * dy + dz * dz)
    if magnitude <= constants.yield_force_n:
        return velocity, (ex, ey, ez)
    dx, dy, dz = dx / magnitude, dy / magnitude, dz / magnitude
    vx, vy, vz = velocity
    pushing = vx * dx + vy * dy + vz * dz
    if pushing >= 0.0:
        return velocity, (ex, ey, ez)
    return (vx - pushing * dx, vy - pushing * dy, vz - pushing * dz), (ex, ey, ez)


@jitable
def motion_action(velocity_m_s: Vec3, rate_rad_s: Vec3, constants: MotionConstants) -> Motion6:
    """The action's six motion entries for a handle velocity [m/s] and rate [rad/s], clipped to [-1, 1]."""
    speed = constants.max_handle_speed_m_s
    turn = constants.max_handle_rate_rad_s
    vx, vy, vz = velocity_m_s
    wx, wy, wz = rate_rad_s
    return (
        unit_clip(vx / speed),
        unit_clip(vy / speed),
        unit_clip(vz / speed),
        unit_clip(wx / turn),
        unit_clip(wy / turn),
        unit_clip(wz / turn),
    )


@numba.njit(cache=True)
def reach_motion(
    start_m: Vec3,
    goal_m: Vec3,
    start_quat: Quat,
    rotation_rad: Vec3,
    duration_s: float,
    fraction: float,
    rate_fraction: float,
    ee_pose: tuple[float, float, float, float, float, float, float],
    master_pose: tuple[float, float, float, float, float, float, float],
    feedback_force_master_n: Vec3,
    noise: Motion6,
    expected_force_n: Vec3,
    draw: Motion6,
    time_s: float,
    constants: MotionConstants,
) -> tuple[Motion6, bool, Motion6, Vec3]:
    """One env step of a reach: the motion entries of the action, whether to clutch, the new state.

    ``fraction`` and ``rate_fraction`` are the minimum-jerk profile's position fraction and its
    derivative per unit duration now; ``ee_pose`` is the observed TCP pose (position [m],
    quaternion), ``master_pose`` the handle's, ``feedback_force_master_n`` the force felt.
    Returns ``(motion, clutch, noise, expected_force_n)``: with ``clutch`` set the operator
    presses the clutch instead of moving (the motion is then unused).
    """
    tcp = (ee_pose[0], ee_pose[1], ee_pose[2])
    tcp_quat = (ee_pose[3], ee_pose[4], ee_pose[5], ee_pose[6])
    gain = constants.tracking_gain_per_s
    velocity = tracking_velocity(start_m, goal_m, tcp, fraction, rate_fraction, duration_s, gain)
    rx, ry, rz = rotation_rad
    reference_quat = rotate_world(start_quat, (rx * fraction, ry * fraction, rz * fraction))
    ex, ey, ez = quat_error_world(reference_quat, tcp_quat)
    rate = (
        rx * rate_fraction / duration_s + gain * ex,
        ry * rate_fraction / duration_s + gain * ey,
        rz * rate_fraction / duration_s + gain * ez,
    )
    velocity, rate, noise = humanised(velocity, rate, noise, draw, time_s, constants)
    velocity, expected_force_n = yielded(velocity, feedback_force_master_n, expected_force_n, constants)
    scale = constants.motion_scale
    hand_velocity = (velocity[0] / scale, velocity[1] / scale, velocity[2] / scale)
    handle_position = (master_pose[0], master_pose[1], master_pose[2])
    handle_rotation = rotvec_from_quat((master_pose[3], master_pose[4], master_pose[5], master_pose[6]))
    clutch = motion_heads_out(
        handle_position, handle_rotation, hand_velocity, rate, constants.clutch_edge_m, constants.clutch_turn_rad
    )
    return motion_action(hand_velocity, rate, constants), clutch, noise, expected_force_n


drop_stale_cache(reach_motion, sources=[sys.modules[__name__], compiled, reindexing, spatial])

"""Small vector and rotation helpers for the haptic loop.

Vectors are ``Vec3`` tuples of floats and orientations unit quaternions ``Quat = (w, x, y, z)``;
rotation vectors are axis * angle [rad] in the frame the caller names. The functions also take
numpy arrays, but the haptic loop passes tuples: on 3- and 4-vectors plain float arithmetic is
several times faster than numpy's per-call overhead, and these run a few thousand times per
simulated second. The helpers marked :func:`~glovebox_env.sim.compiled.jitable` also run inside
the compiled haptic loop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import NDArray

from glovebox_env.sim.compiled import jitable

FloatArray = NDArray[np.float64]
Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
#: What the helpers accept: a tuple, list or numpy array of floats.
VectorLike = Sequence[float] | FloatArray

ZERO3: Vec3 = (0.0, 0.0, 0.0)
IDENTITY_QUAT: Quat = (1.0, 0.0, 0.0, 0.0)


def vec3(values: VectorLike) -> Vec3:
    """A ``Vec3`` from any 3-sequence (e.g. a numpy row)."""
    x, y, z = values
    return (float(x), float(y), float(z))


def quat(values: VectorLike) -> Quat:
    """A ``Quat`` from any 4-sequence."""
    w, x, y, z = values
    return (float(w), float(x), float(y), float(z))


@jitable
def norm_sq(vector: VectorLike) -> float:
    """Squared Euclidean norm of a 3-vector."""
    x, y, z = vector
    return x * x + y * y + z * z


def norm(vector: FloatArray) -> float:
    """Euclidean norm of a 1-D array, as ``np.linalg.norm`` computes it, at a fraction of its cost."""
    return math.sqrt(float(vector @ vector))


@jitable
def clamp_norm(vector: VectorLike, limit: float) -> Vec3:
    """``vector`` scaled down so that its Euclidean norm is at most ``limit``."""
    x, y, z = vector
    norm = math.sqrt(x * x + y * y + z * z)
    if norm <= limit:
        return (x, y, z)
    factor = limit / norm
    return (x * factor, y * factor, z * factor)


@jitable
def quat_multiply(quat_a: VectorLike, quat_b: VectorLike) -> Quat:
    """Hamilton product ``a * b`` (apply ``b`` first, then ``a``)."""
    a0, a1, a2, a3 = quat_a
    b0, b1, b2, b3 = quat_b
    return (
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    )


@jitable
def quat_conjugate(quaternion: VectorLike) -> Quat:
    """Inverse of a unit quaternion."""
    w, x, y, z = quaternion
    return (w, -x, -y, -z)


@jitable
def quat_dot(quat_a: VectorLike, quat_b: VectorLike) -> float:
    """Dot product: ``cos(angle / 2)`` of the rotation between the two, up to sign."""
    a0, a1, a2, a3 = quat_a
    b0, b1, b2, b3 = quat_b
    return a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3


@jitable
def quat_from_rotvec(rotvec_rad: VectorLike) -> Quat:
    """Unit quaternion of the rotation vector ``axis * angle`` [rad]."""
    x, y, z = rotvec_rad
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return IDENTITY_QUAT
    factor = math.sin(0.5 * angle) / angle
    return (math.cos(0.5 * angle), x * factor, y * factor, z * factor)


@jitable
def rotvec_from_quat(quaternion: VectorLike) -> Vec3:
    """Rotation vector ``axis * angle`` [rad] of a unit quaternion, angle in [0, pi]."""
    w, x, y, z = quaternion
    if w < 0.0:  # the shorter way round
        w, x, y, z = -w, -x, -y, -z
    sine = math.sqrt(x * x + y * y + z * z)
    if sine < 1e-12:
        return (2.0 * x, 2.0 * y, 2.0 * z)
    factor = 2.0 * math.atan2(sine, w) / sine
    return (x * factor, y * factor, z * factor)


@jitable
def quat_error_world(quat_target: VectorLike, quat_current: VectorLike) -> Vec3:
    """Rotation vector [rad], world frame, that turns ``quat_current`` into ``quat_target``.

    Both quaternions map their body frame to the world frame.
    """
    return rotvec_from_quat(quat_multiply(quat_target, quat_conjugate(quat_current)))


@jitable
def rotate_world(quaternion: VectorLike, omega_world_rad: VectorLike) -> Quat:
    """Apply the world-frame rotation vector ``omega_world_rad`` [rad] to ``quaternion``."""
    return quat_multiply(quat_from_rotvec(omega_world_rad), quaternion)


@jitable
def quat_slerp(quat_a: VectorLike, quat_b: VectorLike, fraction: float) -> Quat:
    """Spherical interpolation: ``fraction`` 0 gives ``a``, 1 gives ``b``."""
    x, y, z = quat_error_world(quat_b, quat_a)
    return rotate_world(quat_a, (fraction * x, fraction * y, fraction * z))


def quat_angle_rad(quat_a: FloatArray, quat_b: FloatArray) -> float:
    """Angle of the rotation between two unit quaternions (w, x, y, z), arrays (4,) [rad], in [0, pi]."""
    return 2.0 * math.acos(min(1.0, abs(float(quat_a @ quat_b))))


def quat_to_matrix(quaternion: VectorLike) -> FloatArray:
    """3 x 3 rotation matrix of a unit quaternion."""
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, np.asarray(quaternion, dtype=np.float64))
    return out.reshape(3, 3)


def matrix_to_quat(matrix: FloatArray) -> Quat:
    """Unit quaternion (w >= 0) of a 3 x 3 rotation matrix."""
    out = np.empty(4)
    mujoco.mju_mat2Quat(out, np.ascontiguousarray(matrix, dtype=np.float64).reshape(9))
    return quat(out if out[0] >= 0.0 else -out)

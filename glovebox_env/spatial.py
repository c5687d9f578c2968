"""Small rotation helpers on unit quaternions ``(w, x, y, z)``, backed by MuJoCo's ``mju_*``.

All functions take and return ``float64`` numpy arrays; rotation vectors are axis * angle
[rad] expressed in the frame named by the caller.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])


def quat_multiply(quat_a: FloatArray, quat_b: FloatArray) -> FloatArray:
    """Hamilton product ``a * b`` (apply ``b`` first, then ``a``)."""
    out = np.empty(4)
    mujoco.mju_mulQuat(out, quat_a, quat_b)
    return out


def quat_conjugate(quat: FloatArray) -> FloatArray:
    """Inverse of a unit quaternion."""
    out = np.empty(4)
    mujoco.mju_negQuat(out, quat)
    return out


def quat_from_rotvec(rotvec_rad: FloatArray) -> FloatArray:
    """Unit quaternion of the rotation vector ``axis * angle`` [rad]."""
    x, y, z = rotvec_rad.tolist()
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return IDENTITY_QUAT.copy()
    factor = math.sin(0.5 * angle) / angle
    return np.array([math.cos(0.5 * angle), x * factor, y * factor, z * factor])


def rotvec_from_quat(quat: FloatArray) -> FloatArray:
    """Rotation vector ``axis * angle`` [rad] of a unit quaternion, angle in [0, pi]."""
    out = np.empty(3)
    mujoco.mju_quat2Vel(out, quat, 1.0)
    return out


def quat_error_world(quat_target: FloatArray, quat_current: FloatArray) -> FloatArray:
    """Rotation vector [rad], world frame, that turns ``quat_current`` into ``quat_target``.

    Both quaternions map their body frame to the world frame.
    """
    delta = quat_multiply(quat_target, quat_conjugate(quat_current))
    if delta[0] < 0.0:
        delta = -delta
    return rotvec_from_quat(delta)


def rotate_world(quat: FloatArray, omega_world_rad: FloatArray) -> FloatArray:
    """Apply the world-frame rotation vector ``omega_world_rad`` [rad] to ``quat``."""
    return quat_multiply(quat_from_rotvec(omega_world_rad), quat)


def quat_slerp(quat_a: FloatArray, quat_b: FloatArray, fraction: float) -> FloatArray:
    """Spherical interpolation: ``fraction`` 0 gives ``a``, 1 gives ``b``."""
    return rotate_world(quat_a, fraction * quat_error_world(quat_b, quat_a))


def quat_to_matrix(quat: FloatArray) -> FloatArray:
    """3 x 3 rotation matrix of a unit quaternion."""
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, quat)
    return out.reshape(3, 3)


def matrix_to_quat(matrix: FloatArray) -> FloatArray:
    """Unit quaternion (w >= 0) of a 3 x 3 rotation matrix."""
    out = np.empty(4)
    mujoco.mju_mat2Quat(out, np.ascontiguousarray(matrix, dtype=np.float64).reshape(9))
    return out if out[0] >= 0.0 else -out


def clamp_norm(vector: FloatArray, limit: float) -> FloatArray:
    """``vector`` scaled down so that its Euclidean norm is at most ``limit``."""
    norm = math.sqrt(norm_sq(vector))
    if norm <= limit:
        return vector
    return vector * (limit / norm)


# Scalar helpers for the haptic loop: on 3- and 4-vectors, going through Python floats is a few
# times faster than numpy's reductions.
def norm_sq(vector: FloatArray) -> float:
    """Squared Euclidean norm of a 3-vector."""
    x, y, z = vector.tolist()
    return x * x + y * y + z * z


def norm6_sq(vector: FloatArray) -> float:
    """Squared Euclidean norm of a 6-vector (a wrench or twist)."""
    a, b, c, d, e, f = vector.tolist()
    return a * a + b * b + c * c + d * d + e * e + f * f


def quat_dot(quat_a: FloatArray, quat_b: FloatArray) -> float:
    """Dot product of two quaternions: ``cos(angle / 2)`` of the rotation between them, up to sign."""
    a0, a1, a2, a3 = quat_a.tolist()
    b0, b1, b2, b3 = quat_b.tolist()
    return a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3


def solve_spd(matrix: FloatArray, rhs: FloatArray) -> FloatArray:
    """Solve ``matrix @ x = rhs`` for a small symmetric positive-definite ``matrix`` (n, n).

    Cholesky through MuJoCo's ``mju_cholFactor`` / ``mju_cholSolve``: several times faster than
    ``numpy.linalg.solve`` at these sizes. ``matrix`` is left untouched.
    """
    factor = np.array(matrix, dtype=np.float64)
    mujoco.mju_cholFactor(factor, 0.0)
    out = np.empty(rhs.shape[0])
    mujoco.mju_cholSolve(out, factor, np.ascontiguousarray(rhs, dtype=np.float64))
    return out

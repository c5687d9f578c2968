"""Position-and-orientation inverse kinematics of the TCP on the MuJoCo model.

Damped least squares with joint limits, from several starts; used to check that task poses
are reachable and to place the arm at a start pose. (The assist of ``agents`` has its own
Pinocchio kinematics; this one needs nothing beyond MuJoCo.)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

from glovebox_env.sim.physics import GEN3_HOME_QPOS_RAD, GloveboxPhysics
from glovebox_env.sim.spatial import FloatArray, quat_error_world


class IkResult(NamedTuple):
    """Outcome of :func:`solve_tcp_ik`.

    Attributes:
        joint_position_rad: arm joints (7,).
        position_error_m: remaining TCP position error [m].
        rotation_error_rad: remaining TCP orientation error [rad].
        success: both errors within tolerance.
    """

    joint_position_rad: FloatArray
    position_error_m: float
    rotation_error_rad: float
    success: bool


#: Largest joint step per IK iteration [rad].
MAX_STEP_RAD = 0.1


def solve_tcp_ik(
    physics: GloveboxPhysics,
    *,
    target_position_world_m: FloatArray,
    target_quat_world: FloatArray,
    initial_rad: FloatArray | None = None,
    restarts: int = 8,
    iterations: int = 200,
    damping: float = 0.05,
    position_tolerance_m: float = 1e-3,
    rotation_tolerance_rad: float = 1e-2,
    seed: int = 0,
) -> IkResult:
    """Joint positions that put the TCP at the target pose, within joint limits.

    Works on a scratch ``MjData``: the physics' own state is not touched. Starts from
    ``initial_rad`` (default: the Gen3 home pose), then from random draws within the limits.
    """
    model = physics.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, physics.home_key)
    rng = np.random.default_rng(seed)
    lower = np.where(physics.arm_joint_limited, physics.arm_lower_rad, -math.pi)
    upper = np.where(physics.arm_joint_limited, physics.arm_upper_rad, math.pi)
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    start = GEN3_HOME_QPOS_RAD if initial_rad is None else np.asarray(initial_rad, float)
    best: IkResult | None = None
    for attempt in range(restarts + 1):
        q = start.copy() if attempt == 0 else rng.uniform(lower, upper)
        for _ in range(iterations):
            data.qpos[:7] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            position_error = target_position_world_m - data.site_xpos[physics.tcp_site]
            rotation_error = quat_error_world(target_quat_world, data.xquat[physics.gripper_body])
            if (
                np.linalg.norm(position_error) < 0.1 * position_tolerance_m
                and np.linalg.norm(rotation_error) < 0.1 * rotation_tolerance_rad
            ):
                break
            mujoco.mj_jacSite(model, data, jacp, jacr, physics.tcp_site)
            jacobian = np.vstack((jacp[:, :7], jacr[:, :7]))
            error = np.concatenate((position_error, rotation_error))
            step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damping**2 * np.eye(6), error)
            # Small steps follow the solution branch continuous with the start posture; a full
            # Newton step from far away lands on an arbitrary branch (wrist flipped, joints
            # wound by a turn), and start states would differ in posture from seed to seed.
            step_norm = float(np.linalg.norm(step))
            if step_norm > MAX_STEP_RAD:
                step *= MAX_STEP_RAD / step_norm
            q = np.clip(q + step, lower - 10.0 * ~physics.arm_joint_limited, upper + 10.0 * ~physics.arm_joint_limited)
        data.qpos[:7] = q
        mujoco.mj_kinematics(model, data)
        pos_err = float(np.linalg.norm(target_position_world_m - data.site_xpos[physics.tcp_site]))
        rot_err = float(np.linalg.norm(quat_error_world(target_quat_world, data.xquat[physics.gripper_body])))
        result = IkResult(
            joint_position_rad=q.copy(),
            position_error_m=pos_err,
            rotation_error_rad=rot_err,
            success=pos_err <= position_tolerance_m and rot_err <= rotation_tolerance_rad,
        )
        if result.success:
            return result
        if best is None or pos_err + 0.1 * rot_err < best.position_error_m + 0.1 * best.rotation_error_rad:
            best = result
    assert best is not None
    return best

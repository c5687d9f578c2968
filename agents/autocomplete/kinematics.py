"""The assist's own kinematic model of the Gen3: Pinocchio, built from the MJCF the physics uses.

One source of truth: the model is read from the compiled MuJoCo model of the glovebox (body
placements relative to their parents, joint axes and ranges, link inertias), never from a
second description. Pinocchio's own MJCF parser does not take the glovebox file (its keyframe
covers the free bodies and the gripper too), so the arm's chain is copied body by body.

The kinematic chain: world -> base_link -> joint_1 .. joint_7 (revolute about their body's +z)
-> gripper_base (rigid, with the fingers as payload) -> the ``tcp`` frame at the TCP site, whose
orientation is the gripper body's, as :meth:`GloveboxPhysics.tcp_quat_world` reports.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from glovebox_env.sim.physics import ARM_JOINT_NAMES, GEN3_JOINT_SPEED_LIMIT_RAD_S, GloveboxPhysics
from glovebox_env.sim.spatial import quat_to_matrix

TCP_FRAME = "tcp"
#: Bodies carried rigidly by joint_7 (their inertia joins the last link).
PAYLOAD_BODIES = ("gripper_base", "left_finger", "right_finger")


def _placement(rotation: NDArray[np.float64], translation: NDArray[np.float64]) -> pin.SE3:
    return pin.SE3(np.asarray(rotation, dtype=float), np.asarray(translation, dtype=float))


def _body_placement(model: mujoco.MjModel, body: int) -> pin.SE3:
    """Body frame relative to its parent body's frame (as compiled)."""
    return _placement(quat_to_matrix(model.body_quat[body]), model.body_pos[body])


def _body_inertia(model: mujoco.MjModel, body: int) -> pin.Inertia:
    """Spatial inertia of a body in its own frame."""
    rotation = quat_to_matrix(model.body_iquat[body])
    inertia = rotation @ np.diag(model.body_inertia[body]) @ rotation.T
    return pin.Inertia(float(model.body_mass[body]), np.array(model.body_ipos[body]), inertia)


@dataclass(frozen=True)
class TcpState:
    """The TCP after forward kinematics.

    Attributes:
        position_world_m: TCP position, world frame [m], (3,).
        rotation_world: TCP-to-world rotation matrix, (3, 3).
        jacobian_world: rows linear [m/rad] then angular [rad/rad], world-aligned at the TCP, (6, 7).
    """

    position_world_m: NDArray[np.float64]
    rotation_world: NDArray[np.float64]
    jacobian_world: NDArray[np.float64]


class ArmKinematics:
    """Pinocchio model of the Gen3 arm: forward kinematics and the TCP Jacobian.

    Args:
        physics: the glovebox physics whose compiled model is copied (a fresh one if None).
    """

    def __init__(self, physics: GloveboxPhysics | None = None) -> None:
        physics = physics or GloveboxPhysics()
        mj = physics.model
        self.model = pin.Model()
        self.model.name = "gen3"
        joints = [int(mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name)) for name in ARM_JOINT_NAMES]
        bodies = [int(mj.jnt_bodyid[j]) for j in joints]
        # Placement of joint_1's body in the world: the chain of fixed bodies above it.
        above = _body_placement(mj, bodies[0])
        parent = int(mj.body_parentid[bodies[0]])
        while parent != 0:
            above = _body_placement(mj, parent) * above
            parent = int(mj.body_parentid[parent])
        parent_joint = 0
        for index, (joint, body) in enumerate(zip(joints, bodies, strict=True)):
            if not np.allclose(mj.jnt_axis[joint], (0.0, 0.0, 1.0)) or not np.allclose(mj.jnt_pos[joint], 0.0):
                raise ValueError(
                    f"{ARM_JOINT_NAMES[index]}: expected a revolute joint about its body's +z at its origin"
                )
            placement = above if index == 0 else _body_placement(mj, body)
            limited = bool(mj.jnt_limited[joint])
            low, high = mj.jnt_range[joint] if limited else (-np.inf, np.inf)
            parent_joint = self.model.addJoint(
                parent_joint,
                pin.JointModelRZ(),
                placement,
                ARM_JOINT_NAMES[index],
                np.array([float(mj.jnt_actfrcrange[joint][1]) if mj.jnt_actfrclimited[joint] else np.inf]),
                np.array([float(GEN3_JOINT_SPEED_LIMIT_RAD_S[index])]),
                np.array([low]),
                np.array([high]),
            )
            self.model.appendBodyToJoint(parent_joint, _body_inertia(mj, body), pin.SE3.Identity())
        # Payload: the gripper and fingers (at their compiled, open placement) ride on joint_7.
        last_body = bodies[-1]
        for name in PAYLOAD_BODIES:
            body = int(mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, name))
            self.model.appendBodyToJoint(parent_joint, _body_inertia(mj, body), self._relative(mj, body, last_body))
        site = int(mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, "tcp"))
        gripper = int(mj.site_bodyid[site])
        # The TCP: the site's position with the gripper body's orientation.
        tcp_in_gripper = _placement(np.eye(3), mj.site_pos[site])
        tcp = self._relative(mj, gripper, last_body) * tcp_in_gripper
        self.model.addFrame(pin.Frame(TCP_FRAME, parent_joint, 0, tcp, pin.FrameType.OP_FRAME))
        self.model.gravity = pin.Motion(np.array([*mj.opt.gravity, 0.0, 0.0, 0.0]))
        self.data = self.model.createData()
        self.tcp_frame_id = self.model.getFrameId(TCP_FRAME)

    @staticmethod
    def _relative(mj: mujoco.MjModel, body: int, ancestor: int) -> pin.SE3:
        placement = pin.SE3.Identity()
        while body != ancestor:
            if body == 0:
                raise ValueError(f"body {ancestor} is not an ancestor")
            placement = _body_placement(mj, body) * placement
            body = int(mj.body_parentid[body])
        return placement

    @property
    def lower_rad(self) -> NDArray[np.float64]:
        """Joint position lower limits [rad] (-inf for the continuous joints), (7,)."""
        return np.array(self.model.lowerPositionLimit)

    @property
    def upper_rad(self) -> NDArray[np.float64]:
        """Joint position upper limits [rad] (+inf for the continuous joints), (7,)."""
        return np.array(self.model.upperPositionLimit)

    @property
    def speed_limit_rad_s(self) -> NDArray[np.float64]:
        """Gen3 joint speed limits [rad/s], (7,)."""
        return np.array(self.model.velocityLimit)

    def tcp(self, joint_position_rad: NDArray[np.floating]) -> TcpState:
        """Forward kinematics and Jacobian of the TCP at a configuration (7,) [rad]."""
        q = np.asarray(joint_position_rad, dtype=float)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise ValueError(f"joint positions must be 7 finite angles [rad], got {joint_position_rad!r}")
        jacobian = pin.computeFrameJacobian(self.model, self.data, q, self.tcp_frame_id, pin.LOCAL_WORLD_ALIGNED)
        pin.updateFramePlacement(self.model, self.data, self.tcp_frame_id)
        placement = self.data.oMf[self.tcp_frame_id]
        return TcpState(np.array(placement.translation), np.array(placement.rotation), np.array(jacobian))

"""Scene facts the tasks share, and helpers that set up start states in the physics."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from glovebox_env.sim.physics import GEN3_HOME_QPOS_RAD, GloveboxPhysics
from glovebox_env.sim.spatial import Vec3, quat_from_rotvec, vec3
from glovebox_env.tasks.inverse_kinematics import solve_tcp_ik
from glovebox_env.tasks.plans import TOOL_DOWN_QUAT

CANISTER_RADIUS_M = 0.035
CANISTER_HEIGHT_M = 0.12
#: TCP above the canister's base for a top grasp [m] (palm clear of its top).
CANISTER_GRASP_HEIGHT_M = 0.10
PROBE_HANDLE_RADIUS_M = 0.016
#: TCP above the probe's origin (top of its head) for a grasp on the handle [m].
PROBE_GRASP_HEIGHT_M = 0.075
#: The detector (bottom of the probe head) below the probe's origin [m].
PROBE_DETECTOR_DEPTH_M = 0.05
#: Safe height for moving about with the tool down [m].
TRAVEL_HEIGHT_M = 0.40
#: TCP height for moving the probe in and out of its holder: its head clears the cup [m].
PROBE_TRAVEL_HEIGHT_M = 0.44
#: Where place_floor puts the canister (centre, world [m]); the other floor starts scatter round it.
FLOOR_PLACE_XY_M = (0.20, -0.03)
#: Where the arm turns its tool down first, clear of the back wall and the gloves [m].
REORIENT_POINT_M: Vec3 = (0.15, -0.15, 0.40)
#: A via point in front of the base for crossing the box: going straight across past the base
#: swings the elbow into the back wall [m].
FRONT_VIA_M: Vec3 = (-0.05, -0.15, 0.40)


@dataclass(frozen=True)
class SceneFacts:
    """Positions read off the model (world frame [m])."""

    tray_top_z_m: float
    holder_slot_m: Vec3
    grid_x_range_m: tuple[float, float]
    grid_y_range_m: tuple[float, float]

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> SceneFacts:
        """Read the facts from the compiled MJCF."""
        tray = model.geom("port_tray")
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        grid = model.site("grid_region")
        cx, cy, _ = data.site("grid_region").xpos
        hx, hy, _ = grid.size
        return cls(
            tray_top_z_m=float(tray.pos[2] + tray.size[2]),
            holder_slot_m=vec3(data.site("holder_slot").xpos),
            grid_x_range_m=(float(cx - hx), float(cx + hx)),
            grid_y_range_m=(float(cy - hy), float(cy + hy)),
        )


def place_free_body(physics: GloveboxPhysics, name: str, position_world_m: Vec3, *, yaw_rad: float = 0.0) -> None:
    """Put a free body (canister, probe) at rest at a position with a yaw about z."""
    joint = physics.model.body(name).jntadr[0]
    address = physics.model.jnt_qposadr[joint]
    dof = physics.model.jnt_dofadr[joint]
    physics.data.qpos[address : address + 3] = position_world_m
    physics.data.qpos[address + 3 : address + 7] = quat_from_rotvec((0.0, 0.0, yaw_rad))
    physics.data.qvel[dof : dof + 6] = 0.0


def start_arm_near_home(physics: GloveboxPhysics, rng: np.random.Generator, *, joint_noise_rad: float = 0.02) -> None:
    """The Gen3 home pose with each joint perturbed by a normal draw [rad]."""
    physics.set_arm_qpos(GEN3_HOME_QPOS_RAD + rng.normal(0.0, joint_noise_rad, size=7))


def tool_down_posture(physics: GloveboxPhysics) -> np.ndarray:
    """The arm's posture with the tool turned down at the reorientation point, reached from home.

    Holding starts are solved from here, so every seed starts on the same branch an operator's
    arm is on after turning the tool down (7,) [rad].
    """
    result = solve_tcp_ik(
        physics,
        target_position_world_m=np.asarray(REORIENT_POINT_M),
        target_quat_world=np.asarray(TOOL_DOWN_QUAT),
        restarts=0,
    )
    return result.joint_position_rad


def start_holding(
    physics: GloveboxPhysics,
    *,
    body: str,
    tcp_position_world_m: Vec3,
    grasp_height_m: float,
    half_width_m: float,
    settle_s: float = 0.15,
) -> None:
    """Start with ``body`` held in a top grasp, the TCP at a position, tool down.

    The arm is placed by inverse kinematics, the object under the TCP by ``grasp_height_m``,
    the fingers on its sides (``half_width_m``) with the gripper commanded shut, and the
    physics settles for ``settle_s`` so the grip takes the load.
    """
    result = solve_tcp_ik(
        physics,
        target_position_world_m=np.asarray(tcp_position_world_m),
        target_quat_world=np.asarray(TOOL_DOWN_QUAT),
        initial_rad=tool_down_posture(physics),
    )
    if not result.success:
        raise RuntimeError(f"no arm pose holds the {body} at {tcp_position_world_m}: {result}")
    physics.set_arm_qpos(result.joint_position_rad)
    mujoco.mj_kinematics(physics.model, physics.data)
    tcp = physics.tcp_position_world_m()
    place_free_body(physics, body, (float(tcp[0]), float(tcp[1]), float(tcp[2]) - grasp_height_m))
    opening = max(0.0, half_width_m - 0.0005)
    physics.data.qpos[physics.gripper_qpos_index] = opening
    right = physics.model.jnt_qposadr[physics.model.joint("finger_right").id]
    physics.data.qpos[right] = opening
    physics.set_gripper_opening(0.0)
    physics.forward()
    physics.set_tcp_target(physics.tcp_position_view.tolist(), physics.tcp_quat_view.tolist())
    physics.step(max(1, math.ceil(settle_s / physics.model.opt.timestep)))

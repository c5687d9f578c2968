"""The MuJoCo model of the glovebox with named read-outs (the dm_control "Physics" role)."""

from __future__ import annotations

import copy
import functools
from importlib import resources
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from glovebox_env.sim.compiled import jitable
from glovebox_env.sim.spatial import FloatArray, VectorLike

ARM_JOINT_NAMES: tuple[str, ...] = tuple(f"joint_{i}" for i in range(1, 8))
GRIPPER_JOINT_NAME = "finger_left"
#: The eight recorded joints: the arm's seven and the gripper.
RECORDED_JOINT_NAMES: tuple[str, ...] = (*ARM_JOINT_NAMES, "gripper")
#: The 24 recorded channels, in observation order: 8 positions, 8 velocities, 8 efforts.
JOINT_STATE_CHANNELS: tuple[str, ...] = tuple(
    f"{joint}_{quantity}" for quantity in ("position", "velocity", "effort") for joint in RECORDED_JOINT_NAMES
)
#: Per-finger opening of the gripper at full stroke [m] (85 mm between the pads).
GRIPPER_OPENING_MAX_M = 0.0425
GEN3_HOME_QPOS_RAD = np.array([0.0, 0.2618, np.pi, -2.2689, 0.0, 0.9599, np.pi / 2])
#: Joint speed limits [rad/s] (Kinova Gen3 user guide).
GEN3_JOINT_SPEED_LIMIT_RAD_S = np.array([1.3963] * 4 + [1.2218] * 3)

_ASSETS = resources.files("glovebox_env") / "assets"


@jitable
def tared_wrist_wrench(
    ft_rotation_flat: VectorLike,
    ft_reading: VectorLike,
    gripper_com_world_m: VectorLike,
    ft_site_world_m: VectorLike,
    support_z_n: float,
) -> tuple[float, float, float, float, float, float]:
    """External wrench on gripper and payload about the force-torque site, world axes [N, N m].

    Args:
        ft_rotation_flat: the site's rotation matrix, row-major, (9,).
        ft_reading: the force then torque sensors' reading, site frame, (6,).
        gripper_com_world_m: the gripper's centre of mass [m], (3,).
        ft_site_world_m: the site's position [m], (3,).
        support_z_n: the gripper's weight [N], which the tare removes.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = ft_rotation_flat
    fx, fy, fz, tx, ty, tz = ft_reading
    com_x, com_y, _ = gripper_com_world_m
    site_x, site_y, _ = ft_site_world_m
    # The sensor reads what the wrist applies to the gripper (site frame); at rest that is
    # the gripper's weight, upwards, and its moment about the site (support is along z).
    return (
        -(r00 * fx + r01 * fy + r02 * fz),
        -(r10 * fx + r11 * fy + r12 * fz),
        support_z_n - (r20 * fx + r21 * fy + r22 * fz),
        (com_y - site_y) * support_z_n - (r00 * tx + r01 * ty + r02 * tz),
        -(com_x - site_x) * support_z_n - (r10 * tx + r11 * ty + r12 * tz),
        -(r20 * tx + r21 * ty + r22 * tz),
    )


def glovebox_model_path() -> Path:
    """Path of the glovebox MJCF inside the installed package."""
    return Path(str(_ASSETS / "glovebox.xml"))


@functools.lru_cache(maxsize=8)
def _compiled_model(path: str, modified_ns: int, size: int) -> mujoco.MjModel:
    # One XML parse and compile per file version and process: dataset workers build an env per
    # trial, and for data 1's 4-5 s trials the parse (about 9 ms) is a tenth of the wall time.
    return mujoco.MjModel.from_xml_path(path)


def _load_model(path: Path) -> mujoco.MjModel:
    """A private copy of the compiled model at ``path`` (its options may then be changed)."""
    status = path.stat()
    return copy.deepcopy(_compiled_model(str(path), status.st_mtime_ns, status.st_size))


@jitable
def arm_jacobian(jacp: FloatArray, jacr: FloatArray, out: FloatArray) -> None:
    """The arm's columns of mj_jacSite's (3, nv) halves into ``out`` (6, 7): linear then angular."""
    out[:3] = jacp[:, :7]
    out[3:] = jacr[:, :7]


@jitable
def arm_inertia(unit_solution: FloatArray, out: FloatArray) -> None:
    """1 / (M^-1)_ii for the arm joints into ``out`` (7,), from mj_solveM on the first 7 unit dofs."""
    for joint in range(7):
        out[joint] = 1.0 / unit_solution[joint, joint]


#: Where :func:`write_readout` puts each read-out in its buffer of :data:`READOUT_SIZE` floats.
READOUT_JOINT_STATE = slice(0, 24)
READOUT_EE_POSE = slice(24, 31)
READOUT_WRIST_WRENCH = slice(31, 37)
READOUT_JOINT_LIMIT_MARGIN = slice(37, 44)
READOUT_SIZE = 44


class ReadoutArrays(NamedTuple):
    """What :func:`write_readout` reads (views into MjData, the arm's limits) and where it writes."""

    qpos: FloatArray
    qvel: FloatArray
    qfrc_actuator: FloatArray
    actuator_force: FloatArray
    tcp_position: FloatArray
    tcp_quat: FloatArray
    ft_rotation_flat: FloatArray
    ft_reading: FloatArray
    gripper_com: FloatArray
    ft_position: FloatArray
    #: The arm joints' limits [rad], -inf / inf for continuous joints, (7,) each.
    arm_lower_rad: FloatArray
    arm_upper_rad: FloatArray
    gripper_qpos: int
    gripper_dof: int
    gripper_actuator: int
    gripper_support_n: float
    #: The read-outs, (READOUT_SIZE,), laid out as the READOUT_* slices say.
    out: FloatArray


@jitable
def write_readout(arrays: ReadoutArrays) -> None:
    """Fill ``arrays.out`` with the env's per-step read-outs of the current MjData.

    The 24 joint-state channels (see :meth:`GloveboxPhysics.joint_state`), the TCP pose, the
    tared wrist wrench in the force-torque site's frame and the arm joints' limit margins. The
    compiled haptic loop calls this after its last physics step, so the env reads them without
    a round of per-array copies in Python.
    """
    out = arrays.out
    qpos = arrays.qpos
    qvel = arrays.qvel
    for joint in range(7):
        out[joint] = qpos[joint]
        out[8 + joint] = qvel[joint]
        out[16 + joint] = arrays.qfrc_actuator[joint]
        out[37 + joint] = min(qpos[joint] - arrays.arm_lower_rad[joint], arrays.arm_upper_rad[joint] - qpos[joint])
    out[7] = qpos[arrays.gripper_qpos]
    out[15] = qvel[arrays.gripper_dof]
    out[23] = arrays.actuator_force[arrays.gripper_actuator]
    for axis in range(3):
        out[24 + axis] = arrays.tcp_position[axis]
    for axis in range(4):
        out[27 + axis] = arrays.tcp_quat[axis]
    r = arrays.ft_rotation_flat
    fx, fy, fz, tx, ty, tz = tared_wrist_wrench(
        r, arrays.ft_reading, arrays.gripper_com, arrays.ft_position, arrays.gripper_support_n
    )
    # R^T v for each half (R: site to world, row-major).
    out[31] = r[0] * fx + r[3] * fy + r[6] * fz
    out[32] = r[1] * fx + r[4] * fy + r[7] * fz
    out[33] = r[2] * fx + r[5] * fy + r[8] * fz
    out[34] = r[0] * tx + r[3] * ty + r[6] * tz
    out[35] = r[1] * tx + r[4] * ty + r[7] * tz
    out[36] = r[2] * tx + r[5] * ty + r[8] * tz


class GloveboxPhysics:
    """Owns ``MjModel`` / ``MjData`` and reads them out under names with units.

    Read-outs reflect the last call to :meth:`step` or :meth:`forward`.
    """

    def __init__(
        self, *, timestep_s: float | None = None, model_path: Path | None = None, sleep_resting_bodies: bool = False
    ) -> None:
        """Load the model; ``timestep_s`` overrides its timestep [s].

        ``sleep_resting_bodies`` enables MuJoCo's sleeping islands: free bodies at rest stop
        being simulated until an awake body touches them (MuJoCo never lets actuated trees, the
        arm, sleep on their own).
        """
        path = glovebox_model_path() if model_path is None else model_path
        self.model = _load_model(path)
        if timestep_s is not None:
            self.model.opt.timestep = timestep_s
        if sleep_resting_bodies:
            self.model.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        self.data = mujoco.MjData(self.model)
        model = self.model

        def joint(name: str) -> int:
            return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name))

        arm_joints = [joint(name) for name in ARM_JOINT_NAMES]
        self.arm_qpos_index = np.array([model.jnt_qposadr[j] for j in arm_joints])
        self.arm_dof_index = np.array([model.jnt_dofadr[j] for j in arm_joints])
        if not np.array_equal(self.arm_dof_index, np.arange(7)):
            raise RuntimeError("the arm's dofs must come first in the model")
        gripper_joint = joint(GRIPPER_JOINT_NAME)
        self.gripper_qpos_index = int(model.jnt_qposadr[gripper_joint])
        self.gripper_dof_index = int(model.jnt_dofadr[gripper_joint])
        self.posture_actuator_index = np.array(
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"posture_{i}") for i in range(1, 8)]
        )
        self.gripper_actuator_index = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "actuator_gripper"))
        self.arm_joint_limited = np.array([bool(model.jnt_limited[j]) for j in arm_joints])
        ranges = np.array([model.jnt_range[j] for j in arm_joints])
        self.arm_lower_rad = np.where(self.arm_joint_limited, ranges[:, 0], -np.inf)
        self.arm_upper_rad = np.where(self.arm_joint_limited, ranges[:, 1], np.inf)

        self.tcp_site = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tcp"))
        self.ft_site = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "ft_site"))
        self.gripper_body = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "gripper_base"))
        self.gripper_subtree_mass_kg = float(model.body_subtreemass[self.gripper_body])
        self.tcp_target_mocap = int(model.body("tcp_target").mocapid[0])
        force_sensor = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, "ft_force"))
        torque_sensor = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, "ft_torque"))
        self._force_adr = int(model.sensor_adr[force_sensor])
        self._torque_adr = int(model.sensor_adr[torque_sensor])
        self.home_key = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home"))
        # Row views into MjData (its buffers live as long as it does) keep the haptic loop lean.
        data = self.data
        self.qpos_view = data.qpos
        self.qvel_view = data.qvel
        self.tcp_position_view = data.site_xpos[self.tcp_site]
        self.tcp_quat_view = data.xquat[self.gripper_body]
        self.ft_rotation_flat_view = data.site_xmat[self.ft_site]
        self.ft_position_view = data.site_xpos[self.ft_site]
        self.gripper_com_view = data.subtree_com[self.gripper_body]
        probe_detector = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "probe_detector"))
        self.probe_detector_view = data.site_xpos[probe_detector]
        self._body_views: dict[str, tuple[FloatArray, FloatArray]] = {}
        if self._torque_adr != self._force_adr + 3:
            raise RuntimeError("the ft_force and ft_torque sensors must be adjacent")
        self.ft_reading_view = data.sensordata[self._force_adr : self._force_adr + 6]
        self._mocap_position_view = data.mocap_pos[self.tcp_target_mocap]
        self._mocap_quat_view = data.mocap_quat[self.tcp_target_mocap]
        # Scratch for the Jacobian and the joint inertia (the compiled haptic loop uses it too).
        self.unit_dofs = np.eye(7, model.nv)
        self.unit_solution_scratch = np.zeros((7, model.nv))
        self.jacp_scratch = np.zeros((3, model.nv))
        self.jacr_scratch = np.zeros((3, model.nv))
        if np.any(model.opt.gravity[:2] != 0.0):
            raise RuntimeError("the wrist tare assumes vertical gravity")
        self.gripper_support_n = -self.gripper_subtree_mass_kg * float(model.opt.gravity[2])
        self.readout_arrays = ReadoutArrays(
            qpos=data.qpos,
            qvel=data.qvel,
            qfrc_actuator=data.qfrc_actuator,
            actuator_force=data.actuator_force,
            tcp_position=self.tcp_position_view,
            tcp_quat=self.tcp_quat_view,
            ft_rotation_flat=self.ft_rotation_flat_view,
            ft_reading=self.ft_reading_view,
            gripper_com=self.gripper_com_view,
            ft_position=self.ft_position_view,
            arm_lower_rad=np.ascontiguousarray(self.arm_lower_rad, dtype=np.float64),
            arm_upper_rad=np.ascontiguousarray(self.arm_upper_rad, dtype=np.float64),
            gripper_qpos=self.gripper_qpos_index,
            gripper_dof=self.gripper_dof_index,
            gripper_actuator=self.gripper_actuator_index,
            gripper_support_n=self.gripper_support_n,
            out=np.zeros(READOUT_SIZE),
        )

    # ------------------------------------------------------------------ state changes
    def reset_to_home(self) -> None:
        """Load the ``home`` keyframe (no forward pass)."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.home_key)

    def set_arm_qpos(self, joint_position_rad: FloatArray) -> None:
        """Place the arm at rest at ``joint_position_rad`` [rad], (7,).

        The slave controller's reset then holds the TCP and this posture there.
        """
        self.data.qpos[self.arm_qpos_index] = joint_position_rad
        self.data.qvel[self.arm_dof_index] = 0.0
        self.data.ctrl[self.posture_actuator_index] = 0.0

    def set_posture_torque(self, torque_nm: FloatArray) -> None:
        """Set the arm's extra joint torques [N m], (7,) (clamped to +-20 N m by the model)."""
        self.data.ctrl[self.posture_actuator_index] = torque_nm

    def forward(self) -> None:
        """Recompute all derived quantities for the current state."""
        mujoco.mj_forward(self.model, self.data)

    def step(self, nstep: int = 1) -> None:
        """Advance the physics by ``nstep`` timesteps."""
        mujoco.mj_step(self.model, self.data, nstep)

    def set_tcp_target(self, position_world_m: VectorLike, quat_world: VectorLike) -> None:
        """Move the Cartesian impedance's target (the ``tcp_target`` mocap body)."""
        self._mocap_position_view[:] = position_world_m
        self._mocap_quat_view[:] = quat_world

    def set_gripper_opening(self, opening_m: float) -> None:
        """Command the per-finger opening [m], 0 (closed) to :data:`GRIPPER_OPENING_MAX_M`."""
        self.data.ctrl[self.gripper_actuator_index] = opening_m

    # ------------------------------------------------------------------ read-outs
    @property
    def time_s(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    def arm_qpos(self) -> FloatArray:
        """Arm joint positions [rad], shape (7,)."""
        return self.data.qpos[:7].copy()

    def read_out(self) -> FloatArray:
        """Refresh and return the read-out buffer, (READOUT_SIZE,) (see :func:`write_readout`).

        The env's step finds it filled by the haptic loop; this refreshes it from MjData as it is.
        The array is reused: copy what must outlive the next step.
        """
        write_readout(self.readout_arrays)
        return self.readout_arrays.out

    def joint_state(self) -> FloatArray:
        """The 24 recorded channels (see :data:`JOINT_STATE_CHANNELS`), shape (24,).

        Positions [rad] (gripper: left-finger opening [m]), velocities [rad/s] (gripper [m/s]),
        efforts: the arm's joint actuator torques, gravity compensation included [N m], and
        the gripper actuator's force [N].
        """
        return self.read_out()[READOUT_JOINT_STATE].copy()

    def body_pose_views(self, name: str) -> tuple[FloatArray, FloatArray]:
        """Row views of body ``name``'s position [m] (3,) and rotation matrix, row-major (9,), world frame.

        The tasks score every step from object poses; a view looked up once costs a fraction of
        the bindings' named accessors.
        """
        views = self._body_views.get(name)
        if views is None:
            body = int(mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name))
            if body < 0:
                raise KeyError(f"no body named {name!r} in the model")
            views = (self.data.xpos[body], self.data.xmat[body])
            self._body_views[name] = views
        return views

    def tcp_position_world_m(self) -> FloatArray:
        """TCP (between the finger pads) position, world frame [m], shape (3,)."""
        return self.tcp_position_view.copy()

    def tcp_quat_world(self) -> FloatArray:
        """TCP orientation (TCP-to-world), unit quaternion (w, x, y, z).

        The TCP site has the gripper body's orientation, so this is that body's quaternion.
        """
        return self.tcp_quat_view.copy()

    def ee_pose(self) -> FloatArray:
        """TCP pose, world frame: position [m] then quaternion (w, x, y, z), shape (7,)."""
        return self.read_out()[READOUT_EE_POSE].copy()

    def tcp_jacobian(self) -> FloatArray:
        """TCP Jacobian over the arm joints, world frame, rows (linear [m/rad], angular), (6, 7)."""
        mujoco.mj_jacSite(self.model, self.data, self.jacp_scratch, self.jacr_scratch, self.tcp_site)
        jacobian = np.empty((6, 7))
        arm_jacobian(self.jacp_scratch, self.jacr_scratch, jacobian)
        return jacobian

    def wrist_wrench_world(self) -> FloatArray:
        """External wrench on gripper and payload at the force-torque site, world axes, (6,).

        Force [N] then torque [N m] about the site, the gripper's own weight removed
        (quasi-static tare: its inertial forces during fast motion remain as a small residual).
        A held object's weight appears as a downward force.
        """
        return np.array(
            tared_wrist_wrench(
                self.ft_rotation_flat_view.tolist(),
                self.ft_reading_view.tolist(),
                self.gripper_com_view.tolist(),
                self.ft_position_view.tolist(),
                self.gripper_support_n,
            )
        )

    def wrist_wrench(self) -> FloatArray:
        """:meth:`wrist_wrench_world` in the force-torque site's frame, shape (6,)."""
        return self.read_out()[READOUT_WRIST_WRENCH].copy()

    def arm_joint_inertia(self) -> FloatArray:
        """Inertia each arm joint feels with the others free [kg m^2], (7,): 1 / (M^-1)_ii.

        Armature included; as of the last forward pass.
        """
        mujoco.mj_solveM(self.model, self.data, self.unit_solution_scratch, self.unit_dofs)
        inertia = np.empty(7)
        arm_inertia(self.unit_solution_scratch, inertia)
        return inertia

    def joint_limit_margin_rad(self) -> FloatArray:
        """Distance of each arm joint to its nearer limit [rad], shape (7,); inf if continuous."""
        return self.read_out()[READOUT_JOINT_LIMIT_MARGIN].copy()

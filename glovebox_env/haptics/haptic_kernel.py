"""The haptic loop's ticks, compiled: one call runs an env step of ticks and physics steps.

Each haptic tick renders the feedback from the current physics state, moves the handle under
it, maps the handle through the master's coupling, passes the command through the delay line,
blends it with the assist, rate-limits it into the slave's target and steps MuJoCo. Every
piece of that arithmetic is a :func:`~glovebox_env.sim.compiled.jitable` function of the component
that owns it (renderer, handle, master, delay line, controller), so this module only strings
them together; :class:`~glovebox_env.haptics.teleop.TeleopLoop` packs the components' state into a
:class:`TickState`, calls :func:`run_ticks` and unpacks the result.

MuJoCo is stepped through its C API (``mj_step`` on the addresses of the Python bindings'
``MjModel`` and ``MjData``), so no tick returns to the interpreter. The compiled code is cached
on disk next to this file (or in ``NUMBA_CACHE_DIR``): the first use on a machine compiles it,
in about 15 s, and later processes load it.
"""

from __future__ import annotations

import ctypes
import glob
import os
import sys
from collections.abc import Callable
from typing import Any, NamedTuple

import llvmlite.binding as llvm
import mujoco
import numba
import numpy as np
from numba import types

from glovebox_env.haptics import (
    delay_line,
    force_rendering,
    master_device,
    master_handle,
    slave_controller,
    workspace,
)
from glovebox_env.haptics.delay_line import delay_fill, delay_push
from glovebox_env.haptics.force_rendering import (
    IntArray,
    RenderConstants,
    joint_limit_force,
    render_wrench,
    update_joint_limit_map,
)
from glovebox_env.haptics.master_device import anchor_at, map_handle_position
from glovebox_env.haptics.master_handle import Deflection, HandleConstants, advance_handle
from glovebox_env.haptics.slave_controller import (
    ControllerConstants,
    PostureConstants,
    gripper_opening_m,
    overspeed_brake_torque,
    step_commanded_pose,
    update_posture,
)
from glovebox_env.haptics.workspace import WorkspaceBounds, clamp_to_workspace
from glovebox_env.sim import compiled, spatial
from glovebox_env.sim import physics as physics_module
from glovebox_env.sim.compiled import bind, drop_stale_cache, jitable
from glovebox_env.sim.physics import ReadoutArrays, arm_inertia, arm_jacobian, tared_wrist_wrench, write_readout
from glovebox_env.sim.spatial import ZERO3, FloatArray, Quat, Vec3, clamp_norm, quat_multiply, quat_slerp, rotate_world


def _mujoco_library_path() -> str:
    folder = os.path.dirname(mujoco.__file__)
    candidates = sorted(glob.glob(os.path.join(folder, "libmujoco*")) + glob.glob(os.path.join(folder, "mujoco.dll")))
    if not candidates:
        raise ImportError(f"no MuJoCo shared library next to the mujoco package in {folder}")
    return candidates[0]


# MuJoCo's C functions, pointers passed as integers (the bindings' _address, arrays' data).
_POINTER, _INT = types.intp, types.int32
if numba.config.DISABLE_JIT:
    # NUMBA_DISABLE_JIT=1 runs the loop as plain Python (to debug it): the same C functions
    # through ctypes.
    _library = ctypes.CDLL(_mujoco_library_path())
    _mj_step = _library.mj_step
    _mj_step.argtypes = [ctypes.c_void_p] * 2
    _mj_jac_site = _library.mj_jacSite
    _mj_jac_site.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
    _mj_solve_m = _library.mj_solveM
    _mj_solve_m.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
    for _function in (_mj_step, _mj_jac_site, _mj_solve_m):
        _function.restype = None
else:
    # The bindings' extension modules have loaded this library already; this makes its
    # symbols visible to the compiled code, which calls the functions by name.
    llvm.load_library_permanently(_mujoco_library_path())
    _mj_step = types.ExternalFunction("mj_step", types.void(_POINTER, _POINTER))
    _mj_jac_site = types.ExternalFunction("mj_jacSite", types.void(_POINTER, _POINTER, _POINTER, _POINTER, _INT))
    _mj_solve_m = types.ExternalFunction("mj_solveM", types.void(_POINTER, _POINTER, _POINTER, _POINTER, _INT))

#: What the assist command asks of the arm: nothing (gripper only), a twist or a pose target.
ASSIST_GRIPPER_ONLY, ASSIST_TWIST, ASSIST_POSE = 0, 1, 2


class TickConstants(NamedTuple):
    """Everything the ticks read that stays fixed for the env's life."""

    render: RenderConstants
    handle: HandleConstants
    controller: ControllerConstants
    posture: PostureConstants
    workspace: WorkspaceBounds
    motion_scale: float
    tick_s: float
    physics_steps_per_tick: int
    delay_ticks: int
    #: Guidance spring per metre of (assist - operator target) at full weight [N/m], its cap
    #: [N] and its largest change per tick [N].
    guidance_gain_n_per_m: float
    guidance_cap_n: float
    guidance_step_n: float
    joint_limit_stiffness_nm_per_rad: float
    #: The gripper's weight [N], tared from the wrist reading.
    gripper_support_n: float
    gripper_actuator: int
    tcp_site: int


class StepInput(NamedTuple):
    """What holds for all the ticks of one env step: the operator's input and the assist command."""

    #: The hand's motion per tick [m] and, while ``turning``, its turn per tick.
    displacement_m: Vec3
    turn_quat: Quat
    turning: bool
    #: Which target components follow the handle, and whether the device renders nothing.
    follow_translation: bool
    follow_rotation: bool
    inhibited: bool
    operator_gripper: float
    #: Whether an assist command is set, and its fields (see AssistCommand).
    assist_set: bool
    assist_weight: float
    assist_kind: int
    assist_twist_world: tuple[float, float, float, float, float, float]
    assist_position_given: bool
    assist_position_world_m: Vec3
    assist_quat_given: bool
    assist_quat_world: Quat
    assist_gripper_given: bool
    assist_gripper: float


class TickState(NamedTuple):
    """The haptic loop's state that the ticks change (see the owning components for each)."""

    hand_position_m: Vec3
    hand_quat: Quat
    deflection: Deflection
    handle_position_m: Vec3
    handle_quat: Quat
    offset_position_world_m: Vec3
    offset_quat_world: Quat
    master_position_world_m: Vec3
    master_quat_world: Quat
    workspace_excess_world_m: Vec3
    workspace_clamped: bool
    wrench_master: tuple[float, float, float, float, float, float]
    saturated: bool
    force_heat: float
    torque_heat: float
    delay_head: int
    desired_position_world_m: Vec3
    desired_quat_world: Quat
    operator_position_world_m: Vec3
    assist_position_world_m: Vec3
    assist_quat_world: Quat
    applied_assist_weight: float
    guidance_force_world_n: Vec3
    commanded_position_world_m: Vec3
    commanded_quat_world: Quat
    commanded_gripper: float
    braking: bool
    #: Set at the start of each step by the posture update (see update_posture).
    safe_step_sq_m2: float


class PhysicsArrays(NamedTuple):
    """Views into MjData the ticks read and write, and the arrays they work in.

    The state the ticks read (joints, TCP pose, the force-torque site) comes through
    ``readout``'s views, the ones the per-step read-outs are written from.
    """

    mocap_position: FloatArray
    mocap_quat: FloatArray
    ctrl: FloatArray
    posture_actuators: IntArray
    #: Scratch for mj_jacSite (3, nv) each, and mj_solveM's unit right-hand sides and
    #: solutions (7, nv).
    jacp: FloatArray
    jacr: FloatArray
    unit_dofs: FloatArray
    unit_solution: FloatArray
    #: MjData's views for the ticks and, filled after the last physics step, the env's
    #: per-step read-outs (see write_readout).
    readout: ReadoutArrays


class ControllerArrays(NamedTuple):
    """The slave controller's per-step arrays (see :class:`~glovebox_env.haptics.slave_controller.SlaveController`)."""

    jacobian: FloatArray
    posture_rad: FloatArray
    speed_limits_rad_s: FloatArray
    rate_map: FloatArray
    brake_gain: FloatArray
    posture_torque: FloatArray
    brake_torque: FloatArray


class JointLimitArrays(NamedTuple):
    """The joint-limit resistance's arrays (see :class:`~glovebox_env.haptics.force_rendering.JointLimitResistance`)."""

    joint_index: IntArray
    free_lower_rad: FloatArray
    free_upper_rad: FloatArray
    force_per_torque: FloatArray


@jitable
def slew_guidance(
    guidance_force_world_n: Vec3,
    assist_weight: float,
    assist_position_world_m: Vec3,
    operator_position_world_m: Vec3,
    constants: TickConstants,
) -> Vec3:
    """The guidance force [N] one tick on: towards the spring on (assist - operator) x weight."""
    goal = ZERO3
    if assist_weight > 0.0:
        ax, ay, az = assist_position_world_m
        ox, oy, oz = operator_position_world_m
        k = constants.guidance_gain_n_per_m * assist_weight
        goal = clamp_norm((k * (ax - ox), k * (ay - oy), k * (az - oz)), constants.guidance_cap_n)
    gx, gy, gz = guidance_force_world_n
    dx, dy, dz = clamp_norm((goal[0] - gx, goal[1] - gy, goal[2] - gz), constants.guidance_step_n)
    return (gx + dx, gy + dy, gz + dz)


@numba.njit(cache=True)
def run_ticks(
    model_address: int,
    data_address: int,
    n_ticks: int,
    state: TickState,
    step: StepInput,
    constants: TickConstants,
    physics: PhysicsArrays,
    controller: ControllerArrays,
    joint_limits: JointLimitArrays,
    delay_buffer: FloatArray,
) -> TickState:
    """The once-per-step updates, then ``n_ticks`` haptic ticks each followed by the physics steps.

    Returns the new state; the controller's and the joint-limit map's arrays and the physics
    read-outs (``physics.readout``) are updated in place.
    """
    (
        hand_position,
        hand_quat,
        deflection,
        handle_position,
        handle_quat,
        offset_position,
        offset_quat,
        master_position,
        master_quat,
        excess,
        clamped,
        wrench,
        saturated,
        force_heat,
        torque_heat,
        delay_head,
        desired_position,
        desired_quat,
        operator_position,
        assist_position,
        assist_quat,
        assist_weight,
        guidance,
        commanded_position,
        commanded_quat,
        commanded_gripper,
        braking,
        safe_step_sq_m2,
    ) = state
    views = physics.readout
    qpos = views.qpos
    qvel = views.qvel
    # Once per step: Jacobian, joint inertia, posture torque, rate map, joint-limit map.
    jacp, jacr = physics.jacp, physics.jacr
    _mj_jac_site(model_address, data_address, jacp.ctypes.data, jacr.ctypes.data, constants.tcp_site)
    jacobian = controller.jacobian
    arm_jacobian(jacp, jacr, jacobian)
    unit_solution = physics.unit_solution
    _mj_solve_m(model_address, data_address, unit_solution.ctypes.data, physics.unit_dofs.ctypes.data, 7)
    inertia = np.empty(7)
    arm_inertia(unit_solution, inertia)
    safe_step_sq_m2 = update_posture(
        jacobian,
        inertia,
        qpos[:7].copy(),
        qvel[:7].copy(),
        controller.posture_rad,
        controller.speed_limits_rad_s,
        constants.posture,
        controller.posture_torque,
        controller.brake_gain,
        controller.rate_map,
    )
    for joint in range(7):
        physics.ctrl[physics.posture_actuators[joint]] = controller.posture_torque[joint]
    braking = False
    update_joint_limit_map(jacobian, joint_limits.joint_index, joint_limits.force_per_torque)
    for _ in range(n_ticks):
        # Feedback from the state the last physics step left.
        guiding = assist_weight > 0.0 or guidance != ZERO3
        if guiding:
            guidance = slew_guidance(guidance, assist_weight, assist_position, operator_position, constants)
        contact = tared_wrist_wrench(
            views.ft_rotation_flat,
            views.ft_reading,
            views.gripper_com,
            views.ft_position,
            constants.gripper_support_n,
        )
        _, joint_force = joint_limit_force(
            qpos,
            joint_limits.joint_index,
            joint_limits.free_lower_rad,
            joint_limits.free_upper_rad,
            joint_limits.force_per_torque,
            constants.joint_limit_stiffness_nm_per_rad,
        )
        tcp = views.tcp_position
        tcp_q = views.tcp_quat
        wrench, force_heat, torque_heat, saturated = render_wrench(
            contact,
            excess if clamped else ZERO3,
            desired_position,
            desired_quat,
            (tcp[0], tcp[1], tcp[2]),
            (tcp_q[0], tcp_q[1], tcp_q[2], tcp_q[3]),
            joint_force,
            guidance if guiding else ZERO3,
            step.inhibited,
            force_heat,
            torque_heat,
            constants.render,
        )
        # The hand and the handle under that feedback; the master follows the handle.
        hand_position, hand_quat, deflection, handle_position, handle_quat = advance_handle(
            hand_position,
            hand_quat,
            deflection,
            step.displacement_m,
            step.turn_quat,
            step.turning,
            wrench,
            constants.handle,
        )
        if step.follow_translation:
            master_position, excess, clamped = map_handle_position(
                handle_position, offset_position, constants.motion_scale, constants.workspace
            )
        if step.follow_rotation:
            master_quat = quat_multiply(handle_quat, offset_quat)
        target_position, target_quat = master_position, master_quat
        if constants.delay_ticks > 0:
            target_position, target_quat, delay_head = delay_push(
                delay_buffer, delay_head, target_position, target_quat
            )
        # Blend with the assist.
        gripper = step.operator_gripper
        if not step.assist_set and assist_weight == 0.0:
            desired_position, desired_quat = target_position, target_quat
        else:
            operator_position = target_position
            weight = step.assist_weight if step.assist_set else 0.0
            if weight == 0.0:
                if assist_weight > 0.0:
                    # The assist let go: re-anchor the operator's mapping where the target is now.
                    offset_position, offset_quat, master_position, master_quat = anchor_at(
                        handle_position,
                        handle_quat,
                        desired_position,
                        desired_quat,
                        constants.motion_scale,
                        constants.workspace,
                    )
                    excess, clamped = ZERO3, False
                    delay_fill(delay_buffer, master_position, master_quat)
                    delay_head = 0
                    target_position, target_quat = master_position, master_quat
                assist_weight = 0.0
                desired_position, desired_quat = target_position, target_quat
            else:
                if assist_weight == 0.0:
                    assist_position, assist_quat = commanded_position, commanded_quat
                assist_weight = weight
                if step.assist_kind == ASSIST_TWIST:
                    dt = constants.tick_s
                    vx, vy, vz, wx, wy, wz = step.assist_twist_world
                    px, py, pz = assist_position
                    assist_position = (px + vx * dt, py + vy * dt, pz + vz * dt)
                    assist_quat = rotate_world(assist_quat, (wx * dt, wy * dt, wz * dt))
                elif step.assist_kind == ASSIST_POSE:
                    # A pose target: what it leaves out follows the operator.
                    assist_position = step.assist_position_world_m if step.assist_position_given else target_position
                    assist_quat = step.assist_quat_world if step.assist_quat_given else target_quat
                else:
                    # Gripper only: the arm stays the operator's.
                    assist_position, assist_quat = target_position, target_quat
                assist_position = clamp_to_workspace(assist_position, constants.workspace)
                ox, oy, oz = target_position
                ax, ay, az = assist_position
                desired_position = (ox + weight * (ax - ox), oy + weight * (ay - oy), oz + weight * (az - oz))
                desired_quat = quat_slerp(target_quat, assist_quat, weight)
                if step.assist_gripper_given:
                    gripper = gripper + weight * (step.assist_gripper - gripper)
        # The slave's target, its joint-speed brake and the gripper.
        commanded_position, commanded_quat = step_commanded_pose(
            commanded_position,
            commanded_quat,
            desired_position,
            desired_quat,
            controller.rate_map,
            safe_step_sq_m2,
            constants.controller,
        )
        physics.mocap_position[0], physics.mocap_position[1], physics.mocap_position[2] = commanded_position
        mocap_quat = physics.mocap_quat
        mocap_quat[0], mocap_quat[1], mocap_quat[2], mocap_quat[3] = commanded_quat
        written, braking = overspeed_brake_torque(
            qvel,
            controller.speed_limits_rad_s,
            controller.brake_gain,
            controller.posture_torque,
            braking,
            controller.brake_torque,
        )
        if written:
            for joint in range(7):
                physics.ctrl[physics.posture_actuators[joint]] = controller.brake_torque[joint]
        if gripper != commanded_gripper:
            commanded_gripper = gripper
            physics.ctrl[constants.gripper_actuator] = gripper_opening_m(gripper)
        for _ in range(constants.physics_steps_per_tick):
            _mj_step(model_address, data_address)
    write_readout(physics.readout)
    return TickState(
        hand_position,
        hand_quat,
        deflection,
        handle_position,
        handle_quat,
        offset_position,
        offset_quat,
        master_position,
        master_quat,
        excess,
        clamped,
        wrench,
        saturated,
        force_heat,
        torque_heat,
        delay_head,
        desired_position,
        desired_quat,
        operator_position,
        assist_position,
        assist_quat,
        assist_weight,
        guidance,
        commanded_position,
        commanded_quat,
        commanded_gripper,
        braking,
        safe_step_sq_m2,
    )


drop_stale_cache(
    run_ticks,
    sources=[
        sys.modules[__name__],
        compiled,
        delay_line,
        force_rendering,
        master_device,
        master_handle,
        physics_module,
        slave_controller,
        spatial,
        workspace,
    ],
)


def bind_run_ticks(*args: Any) -> Callable[..., TickState]:
    """:func:`run_ticks` compiled (or loaded) for the types of ``args``, as a direct call (see :func:`~glovebox_env.sim.compiled.bind`).

    The dispatcher's type resolution walks every tuple argument and costs more than the ticks
    themselves.
    """
    return bind(run_ticks, *args)

"""The haptic loop's ticks, compiled: one call runs an env step of ticks and physics steps.

Each haptic tick renders the feedback from the current physics state, moves the handle under
it, maps the handle through the master's coupling, passes the command through the delay line,
blends it with the assist, rate-limits it into the slave's target and steps MuJoCo. Every
piece of that arithmetic is a :func:`~glovebox_env.sim.compiled.jitable` function of the component
that owns it (renderer, handle, master, delay line, controller), so this module only strings
them together; :class:`~glovebox_env.haptics.teleop.TeleopLoop` packs the components' state into a
:class:`TickState`, calls :func:`run_ticks` and unpacks the result.

MuJoCo is stepped through its C API (:mod:`glovebox_env.sim.mujoco_c`: ``mj_step`` on the
addresses of the Python bindings' ``MjModel`` and ``MjData``), so no tick returns to the
interpreter. The compiled code is cached on disk next to this file (or in
``NUMBA_CACHE_DIR``): the first use on a machine compiles it, in about 15 s, and later processes
load it.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

import numba
import numpy as np

from glovebox_env.haptics import (
    delay_line,
    force_rendering,
    master_device,
    master_handle,
    slave_controller,
    tick_state,
    workspace,
)
from glovebox_env.haptics.delay_line import delay_fill, delay_push
from glovebox_env.haptics.force_rendering import joint_limit_force, render_wrench, update_joint_limit_map
from glovebox_env.haptics.master_device import anchor_at, map_handle_position
from glovebox_env.haptics.master_handle import advance_handle
from glovebox_env.haptics.slave_controller import (
    gripper_opening_m,
    overspeed_brake_torque,
    step_commanded_pose,
    update_posture,
)
from glovebox_env.haptics.tick_state import (
    ASSIST_POSE,
    ASSIST_TWIST,
    ControllerArrays,
    JointLimitArrays,
    PhysicsArrays,
    StepInput,
    TickConstants,
    TickState,
)
from glovebox_env.haptics.workspace import clamp_to_workspace
from glovebox_env.sim import compiled, mujoco_c, spatial
from glovebox_env.sim import physics as physics_module
from glovebox_env.sim.compiled import bind, drop_stale_cache, jitable, jitable_inline
from glovebox_env.sim.mujoco_c import mj_jac_site, mj_solve_m, mj_step
from glovebox_env.sim.physics import ReadoutArrays, arm_inertia, arm_jacobian, tared_wrist_wrench, write_readout
from glovebox_env.sim.spatial import ZERO3, FloatArray, Quat, Vec3, clamp_norm, quat_multiply, quat_slerp, rotate_world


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


@jitable_inline
def begin_step(
    model_address: int,
    data_address: int,
    constants: TickConstants,
    physics: PhysicsArrays,
    controller: ControllerArrays,
    joint_limits: JointLimitArrays,
) -> float:
    """Once per env step: Jacobian, joint inertia, posture torque, rate map, joint-limit map.

    Writes the posture torque to the actuators; returns the squared safe TCP step [m^2].
    """
    views = physics.readout
    jacp, jacr = physics.jacp, physics.jacr
    mj_jac_site(model_address, data_address, jacp.ctypes.data, jacr.ctypes.data, constants.tcp_site)
    jacobian = controller.jacobian
    arm_jacobian(jacp, jacr, jacobian)
    unit_solution = physics.unit_solution
    mj_solve_m(model_address, data_address, unit_solution.ctypes.data, physics.unit_dofs.ctypes.data, 7)
    inertia = np.empty(7)
    arm_inertia(unit_solution, inertia)
    safe_step_sq_m2 = update_posture(
        jacobian,
        inertia,
        views.qpos[:7].copy(),
        views.qvel[:7].copy(),
        controller.posture_rad,
        controller.speed_limits_rad_s,
        constants.posture,
        controller.posture_torque,
        controller.brake_gain,
        controller.rate_map,
    )
    for joint in range(7):
        physics.ctrl[physics.posture_actuators[joint]] = controller.posture_torque[joint]
    update_joint_limit_map(jacobian, joint_limits.joint_index, joint_limits.force_per_torque)
    return safe_step_sq_m2


@jitable_inline
def feedback_wrench(
    views: ReadoutArrays,
    joint_limits: JointLimitArrays,
    workspace_push_world_m: Vec3,
    desired_position_world_m: Vec3,
    desired_quat_world: Quat,
    guidance_force_world_n: Vec3,
    inhibited: bool,
    force_heat: float,
    torque_heat: float,
    constants: TickConstants,
) -> tuple[tuple[float, float, float, float, float, float], float, float, bool]:
    """The wrench rendered on the handle from the state the last physics step left.

    Returns the wrench (master frame [N, N m]), the new force and torque heat, and whether it
    saturated (see :func:`~glovebox_env.haptics.force_rendering.render_wrench`).
    """
    contact = tared_wrist_wrench(
        views.ft_rotation_flat,
        views.ft_reading,
        views.gripper_com,
        views.ft_position,
        constants.gripper_support_n,
    )
    _, joint_force = joint_limit_force(
        views.qpos,
        joint_limits.joint_index,
        joint_limits.free_lower_rad,
        joint_limits.free_upper_rad,
        joint_limits.force_per_torque,
        constants.joint_limit_stiffness_nm_per_rad,
    )
    tcp = views.tcp_position
    tcp_q = views.tcp_quat
    return render_wrench(
        contact,
        workspace_push_world_m,
        desired_position_world_m,
        desired_quat_world,
        (tcp[0], tcp[1], tcp[2]),
        (tcp_q[0], tcp_q[1], tcp_q[2], tcp_q[3]),
        joint_force,
        guidance_force_world_n,
        inhibited,
        force_heat,
        torque_heat,
        constants.render,
    )


@jitable_inline
def blend_assist(
    step: StepInput,
    weight: float,
    assist_position_world_m: Vec3,
    assist_quat_world: Quat,
    operator_position_world_m: Vec3,
    operator_quat_world: Quat,
    operator_gripper: float,
    constants: TickConstants,
) -> tuple[Vec3, Quat, Vec3, Quat, float]:
    """One tick of an engaged assist (``weight`` > 0) blended with the operator's target.

    The assist's own target moves by its twist, or is its pose target (what the command leaves
    out follows the operator), or is the operator's (gripper only), clamped to the workspace.
    Returns the assist's target, the blended desired pose and the blended gripper closure.
    """
    if step.assist_kind == ASSIST_TWIST:
        dt = constants.tick_s
        vx, vy, vz, wx, wy, wz = step.assist_twist_world
        px, py, pz = assist_position_world_m
        assist_position_world_m = (px + vx * dt, py + vy * dt, pz + vz * dt)
        assist_quat_world = rotate_world(assist_quat_world, (wx * dt, wy * dt, wz * dt))
    elif step.assist_kind == ASSIST_POSE:
        given_position = step.assist_position_given
        assist_position_world_m = step.assist_position_world_m if given_position else operator_position_world_m
        assist_quat_world = step.assist_quat_world if step.assist_quat_given else operator_quat_world
    else:
        assist_position_world_m, assist_quat_world = operator_position_world_m, operator_quat_world
    assist_position_world_m = clamp_to_workspace(assist_position_world_m, constants.workspace)
    ox, oy, oz = operator_position_world_m
    ax, ay, az = assist_position_world_m
    desired_position = (ox + weight * (ax - ox), oy + weight * (ay - oy), oz + weight * (az - oz))
    desired_quat = quat_slerp(operator_quat_world, assist_quat_world, weight)
    gripper = operator_gripper
    if step.assist_gripper_given:
        gripper = gripper + weight * (step.assist_gripper - gripper)
    return assist_position_world_m, assist_quat_world, desired_position, desired_quat, gripper


@jitable_inline
def drive_slave(
    commanded_position_world_m: Vec3,
    commanded_quat_world: Quat,
    desired_position_world_m: Vec3,
    desired_quat_world: Quat,
    gripper: float,
    commanded_gripper: float,
    braking: bool,
    safe_step_sq_m2: float,
    constants: TickConstants,
    physics: PhysicsArrays,
    controller: ControllerArrays,
) -> tuple[Vec3, Quat, float, bool]:
    """The slave's rate-limited target, its joint-speed brake and the gripper, written to MjData.

    Returns the new commanded pose, gripper closure and braking flag.
    """
    commanded_position_world_m, commanded_quat_world = step_commanded_pose(
        commanded_position_world_m,
        commanded_quat_world,
        desired_position_world_m,
        desired_quat_world,
        controller.rate_map,
        safe_step_sq_m2,
        constants.controller,
    )
    mocap_position = physics.mocap_position
    mocap_position[0], mocap_position[1], mocap_position[2] = commanded_position_world_m
    mocap_quat = physics.mocap_quat
    mocap_quat[0], mocap_quat[1], mocap_quat[2], mocap_quat[3] = commanded_quat_world
    written, braking = overspeed_brake_torque(
        physics.readout.qvel,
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
    return commanded_position_world_m, commanded_quat_world, commanded_gripper, braking


# nogil: the physics of a whole env step runs without Python's lock, so a thread beside the loop
# (the UDP bridge answering a haptic master) is not held up for its duration.
@numba.njit(cache=True, nogil=True)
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
    # The state's groups (see TickState), unpacked by constant slices.
    hand_position, hand_quat, deflection, handle_position, handle_quat = state[0:5]
    offset_position, offset_quat, master_position, master_quat, excess, clamped = state[5:11]
    wrench, saturated, force_heat, torque_heat = state[11:15]
    delay_head, desired_position, desired_quat, operator_position = state[15:19]
    assist_position, assist_quat, assist_weight, guidance = state[19:23]
    commanded_position, commanded_quat, commanded_gripper, braking, safe_step_sq_m2 = state[23:28]
    safe_step_sq_m2 = begin_step(model_address, data_address, constants, physics, controller, joint_limits)
    braking = False
    for _ in range(n_ticks):
        # Feedback from the state the last physics step left.
        guiding = assist_weight > 0.0 or guidance != ZERO3
        if guiding:
            guidance = slew_guidance(guidance, assist_weight, assist_position, operator_position, constants)
        wrench, force_heat, torque_heat, saturated = feedback_wrench(
            physics.readout,
            joint_limits,
            excess if clamped else ZERO3,
            desired_position,
            desired_quat,
            guidance if guiding else ZERO3,
            step.inhibited,
            force_heat,
            torque_heat,
            constants,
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
        weight = step.assist_weight if step.assist_set else 0.0
        if not step.assist_set and assist_weight == 0.0:
            desired_position, desired_quat = target_position, target_quat
        elif weight == 0.0:
            operator_position = target_position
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
            operator_position = target_position
            if assist_weight == 0.0:
                assist_position, assist_quat = commanded_position, commanded_quat
            assist_weight = weight
            assist_position, assist_quat, desired_position, desired_quat, gripper = blend_assist(
                step, weight, assist_position, assist_quat, target_position, target_quat, gripper, constants
            )
        commanded_position, commanded_quat, commanded_gripper, braking = drive_slave(
            commanded_position,
            commanded_quat,
            desired_position,
            desired_quat,
            gripper,
            commanded_gripper,
            braking,
            safe_step_sq_m2,
            constants,
            physics,
            controller,
        )
        for _ in range(constants.physics_steps_per_tick):
            mj_step(model_address, data_address)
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
        mujoco_c,
        physics_module,
        slave_controller,
        spatial,
        tick_state,
        workspace,
    ],
)


def bind_run_ticks(*args: Any) -> Callable[..., TickState]:
    """:func:`run_ticks` compiled (or loaded) for the types of ``args``, as a direct call (see :func:`~glovebox_env.sim.compiled.bind`).

    The dispatcher's type resolution walks every tuple argument and costs more than the ticks
    themselves.
    """
    return bind(run_ticks, *args)

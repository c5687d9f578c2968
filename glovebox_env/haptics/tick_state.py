"""The haptic loop's state, inputs and constants as the compiled ticks see them.

:class:`~glovebox_env.haptics.teleop.TeleopLoop` packs its components' state into these
named tuples for :func:`~glovebox_env.haptics.haptic_kernel.run_ticks` and unpacks the result.
"""

from __future__ import annotations

from typing import NamedTuple

from glovebox_env.haptics.force_rendering import IntArray, RenderConstants
from glovebox_env.haptics.master_handle import Deflection, HandleConstants
from glovebox_env.haptics.slave_controller import ControllerConstants, PostureConstants
from glovebox_env.haptics.workspace import WorkspaceBounds
from glovebox_env.sim.physics import ReadoutArrays
from glovebox_env.sim.spatial import FloatArray, Quat, Vec3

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
    #: The operator's gripper closure, 0 open to 1 closed.
    operator_gripper: float
    #: Whether an assist command is set, and its fields (see AssistCommand): blend weight [0, 1],
    #: kind (ASSIST_*), twist world frame [m/s, rad/s], pose target world frame [m], gripper
    #: closure [0, 1].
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
    """The haptic loop's state that the ticks change, grouped by the component that owns it.

    One flat named tuple: the compiled loop returns it every env step, and numba builds each
    named tuple it returns through its Python class (a nested one would cost that per group).
    The groups are, in order: the hand and handle (master frame [m]); the master's mapping; the
    rendered feedback (wrench, master frame [N, N m], saturation, heating estimates [N^2],
    [(N m)^2]); the delay line's head and the desired target; the assist's target, applied weight
    and guidance force [N]; the slave's commanded target and gripper closure (0 open to 1).
    """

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

    #: TCP Jacobian (6, 7); posture target [rad] (7,); joint speed limits [rad/s] (7,).
    jacobian: FloatArray
    posture_rad: FloatArray
    speed_limits_rad_s: FloatArray
    #: Joint rate per unit TCP twist as a fraction of each joint's limit (7, 6); the brake's
    #: torque per joint rate [N m s/rad] (7,); posture and brake torques [N m] (7,).
    rate_map: FloatArray
    brake_gain: FloatArray
    posture_torque: FloatArray
    brake_torque: FloatArray


class JointLimitArrays(NamedTuple):
    """The joint-limit resistance's arrays (see :class:`~glovebox_env.haptics.force_rendering.JointLimitResistance`)."""

    #: The limited joints (n,), where their free range ends [rad] (n,), and the TCP force per
    #: unit resisting torque at each [N / N m] (n, 3).
    joint_index: IntArray
    free_lower_rad: FloatArray
    free_upper_rad: FloatArray
    force_per_torque: FloatArray

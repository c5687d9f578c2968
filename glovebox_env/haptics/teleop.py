"""The haptic loop: operator hand -> master -> (delay) -> blend with assist -> slave -> physics.

One :meth:`TeleopLoop.run` call is one env step: the buttons in Python, then the compiled
:func:`~glovebox_env.haptics.haptic_kernel.run_ticks`: the once-per-step updates (Jacobian, posture
torque, joint-limit map) and ``clocks.haptic_ticks_per_control_step`` haptic ticks, each
rendering feedback from the current state, moving the handle, mapping it through the master,
commanding the slave and stepping the physics ``clocks.physics_steps_per_haptic_tick`` times. The
components (handle, master, renderer, controller) hold the loop's state between steps, as
their own attributes, and run the same tick arithmetic when called on their own.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from glovebox_env.clocks import Clocks
from glovebox_env.errors import ConfigurationError
from glovebox_env.haptics.assist_channel import AssistCommand
from glovebox_env.haptics.delay_line import CommandDelay
from glovebox_env.haptics.force_rendering import FeedbackGains, FeedbackRenderer, JointLimitResistance
from glovebox_env.haptics.haptic_kernel import bind_run_ticks
from glovebox_env.haptics.master_device import MasterDevice, MasterState
from glovebox_env.haptics.master_handle import HandParams, MasterHandle
from glovebox_env.haptics.master_params import MasterParams
from glovebox_env.haptics.slave_controller import SlaveController, SlaveControllerParams
from glovebox_env.haptics.tick_state import (
    ASSIST_GRIPPER_ONLY,
    ASSIST_POSE,
    ASSIST_TWIST,
    ControllerArrays,
    JointLimitArrays,
    PhysicsArrays,
    StepInput,
    TickConstants,
    TickState,
)
from glovebox_env.haptics.workspace import SlaveWorkspace
from glovebox_env.sim.physics import GRIPPER_OPENING_MAX_M, GloveboxPhysics
from glovebox_env.sim.spatial import IDENTITY_QUAT, ZERO3, Quat, Vec3, quat, vec3


class OperatorInput(NamedTuple):
    """The operator's input for one env step, in physical units.

    Attributes:
        velocity_m_s: hand velocity, master frame [m/s], (3,).
        rate_rad_s: hand angular velocity, master frame [rad/s], (3,).
        clutch_pressed: the indexing button is held.
        gripper_closure: gripper trigger, 0 open to 1 closed.
        deadman_engaged: the hand is on the handle (dead-man switch closed).
    """

    velocity_m_s: Vec3
    rate_rad_s: Vec3
    clutch_pressed: bool
    gripper_closure: float
    deadman_engaged: bool


class TeleopLoop:
    """Master device, operator hand, force renderer and slave controller around one physics."""

    def __init__(
        self,
        *,
        physics: GloveboxPhysics,
        clocks: Clocks,
        workspace: SlaveWorkspace,
        master_params: MasterParams,
        hand_params: HandParams,
        feedback_gains: FeedbackGains,
        controller_params: SlaveControllerParams,
    ) -> None:
        self.physics = physics
        self.clocks = clocks
        self.haptic_dt_s = clocks.haptic_dt_s
        delay_ticks = master_params.command_delay_s / self.haptic_dt_s
        if abs(delay_ticks - round(delay_ticks)) > 1e-6:
            raise ConfigurationError(
                f"command_delay_s={master_params.command_delay_s} is not a whole number of haptic "
                f"periods ({self.haptic_dt_s} s)"
            )
        self.handle = MasterHandle(master_params=master_params, hand_params=hand_params, tick_s=self.haptic_dt_s)
        self.master = MasterDevice(params=master_params, workspace=workspace)
        self.renderer = FeedbackRenderer(params=master_params, gains=feedback_gains, haptic_dt_s=self.haptic_dt_s)
        self.controller = SlaveController(physics=physics, params=controller_params, haptic_dt_s=self.haptic_dt_s)
        self._delay = CommandDelay(delay_ticks=round(delay_ticks))
        self.joint_limits = JointLimitResistance(
            gains=feedback_gains,
            lower_rad=physics.arm_lower_rad,
            upper_rad=physics.arm_upper_rad,
            limited=physics.arm_joint_limited,
        )
        self.assist: AssistCommand | None = None
        #: The assist's share of the desired target at the last tick (0: the operator's alone).
        self.assist_weight = 0.0
        #: The guidance force rendered this tick, world frame [N].
        self.guidance_force_world_n: Vec3 = ZERO3
        self._operator_position: Vec3 = ZERO3
        self._assist_position: Vec3 = ZERO3
        self._assist_quat: Quat = IDENTITY_QUAT
        self._gripper_closure = 0.0
        #: The target the slave is driven towards, after the blend with the assist [m].
        self.desired_position_world_m: Vec3 = ZERO3
        self.desired_quat_world: Quat = IDENTITY_QUAT
        self._constants = TickConstants(
            render=self.renderer.constants,
            handle=self.handle.constants,
            controller=self.controller.constants,
            workspace=workspace.bounds,
            motion_scale=float(master_params.motion_scale),
            tick_s=float(self.haptic_dt_s),
            physics_steps_per_tick=int(clocks.physics_steps_per_haptic_tick),
            delay_ticks=int(self._delay.delay_ticks),
            guidance_gain_n_per_m=float(feedback_gains.guidance_stiffness_n_per_m),
            guidance_cap_n=float(feedback_gains.guidance_max_force_n),
            guidance_step_n=feedback_gains.guidance_slew_n_per_s * self.haptic_dt_s,
            joint_limit_stiffness_nm_per_rad=self.joint_limits.stiffness_nm_per_rad,
            gripper_support_n=physics.gripper_support_n,
            gripper_actuator=int(physics.gripper_actuator_index),
            tcp_site=int(physics.tcp_site),
            posture=self.controller.posture_constants,
        )
        # Bound on the first step, once the argument types are known (see bind_run_ticks).
        self._run_ticks: Callable[..., TickState] | None = None
        # The state the compiled ticks last returned, which the components were then given; it
        # goes back in unchanged on the next step unless a method here changes the components
        # in between (reset, re-anchoring, a button change), which sets it to None.
        self._last_tick_state: TickState | None = None
        data = physics.data
        mocap = physics.tcp_target_mocap
        self._physics_arrays = PhysicsArrays(
            mocap_position=data.mocap_pos[mocap],
            mocap_quat=data.mocap_quat[mocap],
            ctrl=data.ctrl,
            posture_actuators=physics.posture_actuator_index.astype(np.int64),
            jacp=physics.jacp_scratch,
            jacr=physics.jacr_scratch,
            unit_dofs=physics.unit_dofs,
            unit_solution=physics.unit_solution_scratch,
            readout=physics.readout_arrays,
        )
        # The controller re-assigns posture_rad at each reset; these bundles are rebuilt there.
        self._controller_arrays = self._bundle_controller_arrays()
        joint_limits = self.joint_limits
        self._joint_limit_arrays = JointLimitArrays(
            joint_index=joint_limits.joint_index,
            free_lower_rad=joint_limits.free_lower_rad,
            free_upper_rad=joint_limits.free_upper_rad,
            force_per_torque=joint_limits.force_per_torque,
        )

    def _bundle_controller_arrays(self) -> ControllerArrays:
        controller = self.controller
        return ControllerArrays(
            jacobian=controller.jacobian,
            posture_rad=controller.posture_rad,
            speed_limits_rad_s=controller.speed_limits_rad_s,
            rate_map=controller.rate_map,
            brake_gain=controller.brake_gain_nms_per_rad,
            posture_torque=controller.posture_torque_nm,
            brake_torque=controller.brake_torque_nm,
        )

    def reset(self) -> None:
        """Couple the centred handle to the TCP's current pose; call after a forward pass."""
        physics = self.physics
        tcp_position = physics.tcp_position_view.tolist()
        tcp_quat = physics.tcp_quat_view.tolist()
        self.handle.reset()
        self.master.reset(
            handle_position_m=self.handle.handle_position_m,
            handle_quat=self.handle.handle_quat,
            target_position_world_m=tcp_position,
            target_quat_world=tcp_quat,
        )
        target = (self.master.target_position_world_m, self.master.target_quat_world)
        self.controller.reset(position_world_m=target[0], quat_world=target[1])
        self._controller_arrays = self._bundle_controller_arrays()
        self.joint_limits.update_mapping(self.controller.jacobian)
        self._delay.reset(*target)
        self.renderer.reset()
        self.assist = None
        self.assist_weight = 0.0
        self.guidance_force_world_n = ZERO3
        opening = float(physics.data.ctrl[physics.gripper_actuator_index])
        self._gripper_closure = 1.0 - opening / GRIPPER_OPENING_MAX_M
        self.desired_position_world_m, self.desired_quat_world = target
        self._last_tick_state = None

    def set_assist(self, command: AssistCommand | None) -> None:
        """Set (or clear, with None) the assist command; it holds until changed."""
        if command is not None and not isinstance(command, AssistCommand):
            raise TypeError(f"expected an AssistCommand or None, got {type(command).__name__}")
        self.assist = command

    def run(self, operator: OperatorInput) -> None:
        """One env step of haptic ticks; the buttons hold their state for the whole step."""
        master = self.master
        controller = self.controller
        previous_state = master.state
        # A clutch press or a let-go dead-man stops the slave at its commanded pose.
        master.set_buttons(
            clutch_pressed=operator.clutch_pressed,
            deadman_engaged=operator.deadman_engaged,
            hold_position_world_m=controller.commanded_position_world_m,
            hold_quat_world=controller.commanded_quat_world,
        )
        if master.state is not previous_state:
            self._last_tick_state = None  # the master re-anchored or froze
            if master.state is not MasterState.COUPLED:
                # The hold reaches the slave at once: nothing still in flight may move it on.
                self._delay.reset(master.target_position_world_m, master.target_quat_world)
        if master.state is not MasterState.RELEASED:
            # With the hand off the handle the gripper keeps its last command.
            self._gripper_closure = operator.gripper_closure
        self.handle.begin_step(velocity_m_s=operator.velocity_m_s, rate_rad_s=operator.rate_rad_s)
        arguments = self._kernel_arguments()
        if self._run_ticks is None:
            self._run_ticks = bind_run_ticks(*arguments)
        self._last_tick_state = self._run_ticks(*arguments)
        self._take_tick_state(self._last_tick_state)

    def _kernel_arguments(self) -> tuple[Any, ...]:
        """The arguments of :func:`~glovebox_env.haptics.haptic_kernel.run_ticks` for this step, once the buttons and hand are set."""
        return (
            self.physics.model._address,
            self.physics.data._address,
            self.clocks.haptic_ticks_per_control_step,
            self._tick_state() if self._last_tick_state is None else self._last_tick_state,
            self._step_input(),
            self._constants,
            self._physics_arrays,
            self._controller_arrays,
            self._joint_limit_arrays,
            self._delay.buffer,
        )

    def _step_input(self) -> StepInput:
        handle = self.handle
        master = self.master
        follow_translation, follow_rotation = master.following
        command = self.assist
        kind, twist = ASSIST_GRIPPER_ONLY, (0.0,) * 6
        position, quat_target, gripper = ZERO3, IDENTITY_QUAT, 0.0
        if command is not None:
            if command.twist_world is not None:
                kind = ASSIST_TWIST
                vx, vy, vz, wx, wy, wz = command.twist_world.tolist()
                twist = (vx, vy, vz, wx, wy, wz)
            elif command.target_position_world_m is not None or command.target_quat_world is not None:
                kind = ASSIST_POSE
            if command.target_position_world_m is not None:
                position = vec3(command.target_position_world_m)
            if command.target_quat_world is not None:
                quat_target = quat(command.target_quat_world)
            if command.gripper_closure is not None:
                gripper = float(command.gripper_closure)
        return StepInput(
            displacement_m=handle.step_displacement_m,
            turn_quat=handle.step_turn_quat,
            turning=handle.step_turning,
            follow_translation=follow_translation,
            follow_rotation=follow_rotation,
            inhibited=master.feedback_inhibited,
            operator_gripper=float(self._gripper_closure),
            assist_set=command is not None,
            assist_weight=0.0 if command is None else float(command.blend_weight),
            assist_kind=kind,
            assist_twist_world=twist,
            assist_position_given=command is not None and command.target_position_world_m is not None,
            assist_position_world_m=position,
            assist_quat_given=command is not None and command.target_quat_world is not None,
            assist_quat_world=quat_target,
            assist_gripper_given=command is not None and command.gripper_closure is not None,
            assist_gripper=gripper,
        )

    def _tick_state(self) -> TickState:
        handle = self.handle
        master = self.master
        controller = self.controller
        offset_position, offset_quat = master.offsets
        force_heat, torque_heat = self.renderer.heat
        return TickState(
            hand_position_m=handle.hand_position_m,
            hand_quat=handle.hand_quat,
            deflection=handle.deflection,
            handle_position_m=handle.handle_position_m,
            handle_quat=handle.handle_quat,
            offset_position_world_m=offset_position,
            offset_quat_world=offset_quat,
            master_position_world_m=master.target_position_world_m,
            master_quat_world=master.target_quat_world,
            workspace_excess_world_m=master.workspace_excess_world_m,
            workspace_clamped=master.workspace_clamped,
            wrench_master=self.renderer.wrench_master,
            saturated=self.renderer.saturated,
            force_heat=force_heat,
            torque_heat=torque_heat,
            delay_head=self._delay.head,
            desired_position_world_m=self.desired_position_world_m,
            desired_quat_world=self.desired_quat_world,
            operator_position_world_m=self._operator_position,
            assist_position_world_m=self._assist_position,
            assist_quat_world=self._assist_quat,
            applied_assist_weight=float(self.assist_weight),
            guidance_force_world_n=self.guidance_force_world_n,
            commanded_position_world_m=controller.commanded_position_world_m,
            commanded_quat_world=controller.commanded_quat_world,
            commanded_gripper=float(controller.gripper_closure),
            braking=controller.braking,
            safe_step_sq_m2=float(controller.safe_step_sq_m2),
        )

    def _take_tick_state(self, state: TickState) -> None:
        handle = self.handle
        handle.hand_position_m = state.hand_position_m
        handle.hand_quat = state.hand_quat
        handle.deflection = state.deflection
        handle.handle_position_m = state.handle_position_m
        handle.handle_quat = state.handle_quat
        self.master.set_pose(
            handle_position_m=state.handle_position_m,
            handle_quat=state.handle_quat,
            offset_position_world_m=state.offset_position_world_m,
            offset_quat_world=state.offset_quat_world,
            target_position_world_m=state.master_position_world_m,
            target_quat_world=state.master_quat_world,
            workspace_excess_world_m=state.workspace_excess_world_m,
            workspace_clamped=state.workspace_clamped,
        )
        renderer = self.renderer
        renderer.wrench_master = state.wrench_master
        renderer.saturated = state.saturated
        renderer.heat = (state.force_heat, state.torque_heat)
        self._delay.head = state.delay_head
        self.desired_position_world_m = state.desired_position_world_m
        self.desired_quat_world = state.desired_quat_world
        self._operator_position = state.operator_position_world_m
        self._assist_position = state.assist_position_world_m
        self._assist_quat = state.assist_quat_world
        self.assist_weight = state.applied_assist_weight
        self.guidance_force_world_n = state.guidance_force_world_n
        controller = self.controller
        controller.commanded_position_world_m = state.commanded_position_world_m
        controller.commanded_quat_world = state.commanded_quat_world
        controller.gripper_closure = state.commanded_gripper
        controller.braking = state.braking
        controller.safe_step_sq_m2 = state.safe_step_sq_m2

    def reanchor_operator(self) -> tuple[Vec3, Quat]:
        """Re-anchor the operator's mapping at the current desired target; the new operator target.

        Call when an assist starts handing back with a falling weight: the operator then takes
        over from where the target is, so the blend never drags the arm back to where the
        operator's target was left.
        """
        self._last_tick_state = None
        self.master.reanchor(
            target_position_world_m=self.desired_position_world_m, target_quat_world=self.desired_quat_world
        )
        anchored = (self.master.target_position_world_m, self.master.target_quat_world)
        self._delay.reset(*anchored)
        return anchored

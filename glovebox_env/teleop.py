"""The haptic loop: operator hand -> master -> (delay) -> blend with assist -> slave -> physics.

One :meth:`TeleopLoop.run` call is one env step: ``clocks.haptic_ticks_per_control_step``
haptic ticks, each rendering feedback from the current state, moving the handle, updating the
master's state machine, commanding the slave and stepping the physics
``clocks.physics_steps_per_haptic_tick`` times.
"""

from __future__ import annotations

from typing import NamedTuple

from glovebox_env.assist import AssistCommand
from glovebox_env.clocks import Clocks
from glovebox_env.delay_line import DelayLine
from glovebox_env.errors import ConfigurationError
from glovebox_env.force_rendering import FeedbackGains, FeedbackRenderer, JointLimitResistance
from glovebox_env.master_device import MasterDevice, MasterState
from glovebox_env.master_handle import HandParams, MasterHandle
from glovebox_env.master_params import MasterParams
from glovebox_env.physics import GRIPPER_OPENING_MAX_M, GloveboxPhysics
from glovebox_env.slave_controller import SlaveController, SlaveControllerParams
from glovebox_env.spatial import (
    IDENTITY_QUAT,
    ZERO3,
    Quat,
    Vec3,
    clamp_norm,
    quat,
    quat_slerp,
    rotate_world,
    vec3,
)
from glovebox_env.workspace import SlaveWorkspace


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
        self._delay: DelayLine[tuple[Vec3, Quat]] = DelayLine(
            delay_ticks=round(delay_ticks), initial=(ZERO3, IDENTITY_QUAT)
        )
        self.joint_limits = JointLimitResistance(
            gains=feedback_gains,
            lower_rad=physics.arm_lower_rad,
            upper_rad=physics.arm_upper_rad,
            limited=physics.arm_joint_limited,
        )
        self.assist: AssistCommand | None = None
        self.assist_weight = 0.0
        self._guidance_gain = feedback_gains.guidance_stiffness_n_per_m
        self._guidance_cap_n = feedback_gains.guidance_max_force_n
        self._guidance_step_n = feedback_gains.guidance_slew_n_per_s * self.haptic_dt_s
        #: The guidance force rendered this tick, world frame [N].
        self.guidance_force_world_n: Vec3 = ZERO3
        self._operator_position: Vec3 = ZERO3
        self._assist_position: Vec3 = ZERO3
        self._assist_quat: Quat = IDENTITY_QUAT
        self._gripper_closure = 0.0
        self.desired_position_world_m: Vec3 = ZERO3
        self.desired_quat_world: Quat = IDENTITY_QUAT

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
        self.joint_limits.update_mapping(self.controller.jacobian)
        self._delay.reset(target)
        self.renderer.reset()
        self.assist = None
        self.assist_weight = 0.0
        self.guidance_force_world_n = ZERO3
        opening = float(physics.data.ctrl[physics.gripper_actuator_index])
        self._gripper_closure = 1.0 - opening / GRIPPER_OPENING_MAX_M
        self.desired_position_world_m, self.desired_quat_world = target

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
        if master.state is not previous_state and master.state is not MasterState.COUPLED:
            # The hold reaches the slave at once: nothing still in flight may move it on.
            self._delay.reset((master.target_position_world_m, master.target_quat_world))
        if master.state is not MasterState.RELEASED:
            # With the hand off the handle the gripper keeps its last command.
            self._gripper_closure = operator.gripper_closure
        self.handle.begin_step(velocity_m_s=operator.velocity_m_s, rate_rad_s=operator.rate_rad_s)
        controller.begin_step()
        self.joint_limits.update_mapping(self.controller.jacobian)
        physics = self.physics
        n_physics = self.clocks.physics_steps_per_haptic_tick
        for _ in range(self.clocks.haptic_ticks_per_control_step):
            self._tick()
            physics.step(n_physics)

    def _update_guidance(self) -> Vec3 | None:
        """Slew the guidance force towards the spring on (assist - operator target) x weight."""
        goal = ZERO3
        if self.assist_weight > 0.0:
            ax, ay, az = self._assist_position
            ox, oy, oz = self._operator_position
            k = self._guidance_gain * self.assist_weight
            goal = clamp_norm((k * (ax - ox), k * (ay - oy), k * (az - oz)), self._guidance_cap_n)
        gx, gy, gz = self.guidance_force_world_n
        dx, dy, dz = clamp_norm((goal[0] - gx, goal[1] - gy, goal[2] - gz), self._guidance_step_n)
        self.guidance_force_world_n = (gx + dx, gy + dy, gz + dz)
        return self.guidance_force_world_n

    def _tick(self) -> None:
        physics = self.physics
        master = self.master
        controller = self.controller
        guiding = self.assist_weight > 0.0 or self.guidance_force_world_n != ZERO3
        feedback = self.renderer.render(
            contact_wrench_world=physics.wrist_wrench_world_tuple(),
            workspace_excess_world_m=master.workspace_excess_world_m if master.workspace_clamped else None,
            target_position_world_m=self.desired_position_world_m,
            target_quat_world=self.desired_quat_world,
            tcp_position_world_m=physics.tcp_position_view.tolist(),
            tcp_quat_world=physics.tcp_quat_view.tolist(),
            joint_limit_force_world_n=self.joint_limits.force_world(physics.qpos_view[:7].tolist()),
            inhibited=master.feedback_inhibited,
            guidance_force_world_n=self._update_guidance() if guiding else None,
        )
        handle = self.handle
        handle.tick(feedback)
        master.follow(handle_position_m=handle.handle_position_m, handle_quat=handle.handle_quat)
        target = (master.target_position_world_m, master.target_quat_world)
        if self._delay.delay_ticks:
            target = self._delay.push(target)
        if self.assist is None and self.assist_weight == 0.0:
            self.desired_position_world_m, self.desired_quat_world = target
            gripper = self._gripper_closure
        else:
            self._operator_position = target[0]
            gripper = self._blend(target[0], target[1], self._gripper_closure)
        controller.command(
            desired_position_world_m=self.desired_position_world_m,
            desired_quat_world=self.desired_quat_world,
            gripper_closure=gripper,
        )

    def reanchor_operator(self) -> tuple[Vec3, Quat]:
        """Re-anchor the operator's mapping at the current desired target; the new operator target.

        Call when an assist starts handing back with a falling weight: the operator then takes
        over from where the target is, so the blend never drags the arm back to where the
        operator's target was left.
        """
        self.master.reanchor(
            target_position_world_m=self.desired_position_world_m, target_quat_world=self.desired_quat_world
        )
        anchored = (self.master.target_position_world_m, self.master.target_quat_world)
        self._delay.reset(anchored)
        return anchored

    def _blend(self, operator_position: Vec3, operator_quat: Quat, operator_gripper: float) -> float:
        """Set the desired target from operator and assist; returns the gripper closure."""
        command = self.assist
        weight = 0.0 if command is None else command.blend_weight
        if weight == 0.0:
            if self.assist_weight > 0.0:
                # The assist let go: re-anchor the operator's mapping where the target is now.
                operator_position, operator_quat = self.reanchor_operator()
            self.assist_weight = 0.0
            self.desired_position_world_m = operator_position
            self.desired_quat_world = operator_quat
            return operator_gripper
        assert command is not None
        if self.assist_weight == 0.0:
            self._assist_position = self.controller.commanded_position_world_m
            self._assist_quat = self.controller.commanded_quat_world
        self.assist_weight = weight
        if command.twist_world is not None:
            dt = self.haptic_dt_s
            vx, vy, vz, wx, wy, wz = command.twist_world.tolist()
            px, py, pz = self._assist_position
            self._assist_position = (px + vx * dt, py + vy * dt, pz + vz * dt)
            self._assist_quat = rotate_world(self._assist_quat, (wx * dt, wy * dt, wz * dt))
        elif command.target_position_world_m is not None or command.target_quat_world is not None:
            # A pose target: what it leaves out follows the operator.
            self._assist_position = (
                operator_position if command.target_position_world_m is None else vec3(command.target_position_world_m)
            )
            self._assist_quat = operator_quat if command.target_quat_world is None else quat(command.target_quat_world)
        else:
            # Gripper only: the arm stays the operator's.
            self._assist_position = operator_position
            self._assist_quat = operator_quat
        self._assist_position = self.master.workspace.clamp(self._assist_position)
        ox, oy, oz = operator_position
        ax, ay, az = self._assist_position
        self.desired_position_world_m = (ox + weight * (ax - ox), oy + weight * (ay - oy), oz + weight * (az - oz))
        self.desired_quat_world = quat_slerp(operator_quat, self._assist_quat, weight)
        if command.gripper_closure is None:
            return operator_gripper
        return operator_gripper + weight * (command.gripper_closure - operator_gripper)

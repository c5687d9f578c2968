"""The autocompleter: plans the rest of a task from the scene and drives it on the assist channel.

Per env step :meth:`TaskCompleter.command` gives the :class:`~glovebox_env.haptics.assist_channel.AssistCommand`
for the next step: the pose on the current leg's minimum-jerk profile and the waypoint's gripper
state, at the blend weight the arbiter chose. The profile's clock runs at the blend weight, so
while the weight ramps up the assist's target does not run ahead of the blended arm, and while
it ramps down on a release the target slows with it instead of stopping dead (a sudden stop
would jolt a carried load and the force the operator feels). A leg ends
once its time is up and the TCP is within the waypoint's tolerance (waiting for the arm when it
lags), then the waypoint's dwell is held. The contact guard stops the completer when a contact
with the glovebox (walls, panel, glove ports) exceeds ``contact_force_cap_n``: the arm then
holds still and the arbiter hands back to the operator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agents.autocomplete.completion_plans import plan_rest
from agents.autocomplete.kinematics import ArmKinematics
from agents.autocomplete.scene_state import SceneState
from agents.autocomplete.trajectory import Leg, TrajectoryLimits, TrajectoryPlanner
from glovebox_env.env import GloveboxEnv
from glovebox_env.haptics.assist_channel import AssistCommand
from glovebox_env.sim.spatial import Quat, Vec3, quat, vec3
from glovebox_env.tasks.plans import Waypoint

#: Contacts with the glovebox above this stop the assist [N].
DEFAULT_CONTACT_FORCE_CAP_N = 20.0
#: Longest wait for a lagging arm at the end of a leg before the completer gives up [s].
ARRIVAL_TIMEOUT_S = 3.0


@dataclass(frozen=True)
class CompleterParams:
    """How a :class:`TaskCompleter` plans and guards.

    Attributes:
        limits: trajectory limits (speed, acceleration, rate, joint speeds).
        contact_force_cap_n: glovebox contact force that stops the assist [N].
        arrival_timeout_s: longest wait at a leg's end for the TCP to arrive [s].
    """

    limits: TrajectoryLimits = field(default_factory=TrajectoryLimits)
    contact_force_cap_n: float = DEFAULT_CONTACT_FORCE_CAP_N
    arrival_timeout_s: float = ARRIVAL_TIMEOUT_S


class TaskCompleter:
    """Finishes one task from wherever it stands.

    Args:
        kinematics: the Pinocchio arm model (shared across completers).
        params: planning limits and the contact guard.
    """

    def __init__(self, kinematics: ArmKinematics, *, params: CompleterParams | None = None) -> None:
        self.params = params or CompleterParams()
        self.planner = TrajectoryPlanner(kinematics, limits=self.params.limits)
        self.task: str | None = None
        self.legs: list[Leg] = []
        self.leg_index = 0
        self._elapsed_s = 0.0
        self._dwell_s = 0.0
        self._waited_s = 0.0
        #: Why the completer stopped early ("contact", "arrival timeout"), else None.
        self.failure: str | None = None

    @property
    def active(self) -> bool:
        """A plan is loaded and not yet finished or stopped."""
        return self.task is not None and self.failure is None and self.leg_index < len(self.legs)

    @property
    def finished(self) -> bool:
        """The whole plan has been driven."""
        return self.task is not None and self.failure is None and self.leg_index >= len(self.legs)

    def start(self, env: GloveboxEnv, task: str, *, from_pose: tuple[Vec3, Quat] | None = None) -> None:
        """Plan the rest of ``task`` from the scene now; legs start at ``from_pose``.

        ``from_pose`` defaults to the slave's commanded target, where the assist's blend starts,
        so the first leg begins exactly where the arm is being driven (no jump at engage).
        """
        self.start_plan(env, task, plan_rest(task, SceneState.from_env(env)), from_pose=from_pose)

    def start_plan(
        self, env: GloveboxEnv, task: str, waypoints: list[Waypoint], *, from_pose: tuple[Vec3, Quat] | None = None
    ) -> None:
        """Drive ``waypoints`` (a plan or part of one, labelled ``task``); legs start as for :meth:`start`."""
        controller = env.teleop.controller
        if from_pose is None:
            from_pose = (controller.commanded_position_world_m, controller.commanded_quat_world)
        self.legs = self.planner.plan(
            waypoints,
            start_position_world_m=vec3(from_pose[0]),
            start_quat_world=quat(from_pose[1]),
            joint_position_rad=env.physics.arm_qpos(),
        )
        self.task = task
        self.leg_index = 0
        self._elapsed_s = 0.0
        self._dwell_s = 0.0
        self._waited_s = 0.0
        self.failure = None

    def stop(self) -> None:
        """Drop the plan (the arbiter released)."""
        self.task = None
        self.legs = []
        self.leg_index = 0

    def target(self) -> tuple[Vec3, Quat, float]:
        """The current target pose and gripper closure (the last waypoint's once finished)."""
        leg = self.legs[min(self.leg_index, len(self.legs) - 1)]
        if self.leg_index >= len(self.legs):
            waypoint = leg.waypoint
            return waypoint.position_world_m, waypoint.quat_world, waypoint.gripper_closure
        position, orientation = leg.pose_at(self._elapsed_s)
        return position, orientation, leg.waypoint.gripper_closure

    def heading_world_m(self, env: GloveboxEnv) -> np.ndarray:
        """From the TCP to the waypoint the assist is driving to [m], (3,); zeros when idle."""
        if not self.active:
            return np.zeros(3)
        return np.asarray(self.legs[self.leg_index].waypoint.position_world_m) - env.physics.tcp_position_view

    def command(
        self,
        env: GloveboxEnv,
        *,
        blend_weight: float,
        contact_force_n: float,
        target_offset_m: np.ndarray | None = None,
    ) -> AssistCommand:
        """The command to set before the next ``env.step``, advancing the plan by one step.

        Args:
            env: the unwrapped env (its TCP tells whether the arm has arrived).
            blend_weight: the arbiter's weight for this step, 0 to 1.
            contact_force_n: the largest glovebox contact force of the last step [N].
            target_offset_m: a correction added to the planned target, world frame [m], (3,);
                arrival at a waypoint is then judged against the corrected point.
        """
        if not self.legs:
            raise RuntimeError("TaskCompleter.command before start()")
        if contact_force_n > self.params.contact_force_cap_n and self.failure is None:
            self.failure = f"contact {contact_force_n:.0f} N > cap {self.params.contact_force_cap_n:.0f} N"
        if self.active:
            self._advance(env, env.dt * blend_weight, target_offset_m)
        position, orientation, gripper = self.target()
        if target_offset_m is not None:
            position = vec3(np.asarray(position) + target_offset_m)
        if self.failure is not None:
            # Hold the arm where it is driven now: nothing more is commanded.
            controller = env.teleop.controller
            position, orientation = controller.commanded_position_world_m, controller.commanded_quat_world
        return AssistCommand(
            blend_weight=blend_weight,
            target_position_world_m=np.asarray(position),
            target_quat_world=np.asarray(orientation),
            gripper_closure=gripper,
        )

    def _advance(self, env: GloveboxEnv, dt_s: float, target_offset_m: np.ndarray | None) -> None:
        leg = self.legs[self.leg_index]
        if self._elapsed_s < leg.duration_s:
            self._elapsed_s = min(leg.duration_s, self._elapsed_s + dt_s)
            return
        waypoint = leg.waypoint
        goal = waypoint.position_world_m
        if target_offset_m is not None:
            goal = vec3(np.asarray(goal) + target_offset_m)
        tcp = env.physics.tcp_position_view
        if math.dist(goal, (float(tcp[0]), float(tcp[1]), float(tcp[2]))) > waypoint.tolerance_m:
            self._waited_s += dt_s
            if self._waited_s > self.params.arrival_timeout_s:
                self.failure = f"arrival timeout at waypoint {self.leg_index}"
            return
        self._dwell_s += dt_s
        if self._dwell_s >= waypoint.dwell_s:
            self.leg_index += 1
            self._elapsed_s = self._dwell_s = self._waited_s = 0.0

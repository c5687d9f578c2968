"""Belief-space assist: help with what the probable tasks share before the recogniser is sure.

The rule (:class:`~agents.autocomplete.rule_assist.RuleAssist`) waits until one task is
certain. Yet tasks whose starts look alike also start alike: from home, ``post_in``,
``grasp_sensor`` and ``post_out`` all turn the tool down at the same point clear of the walls
first, and ``radiation_survey`` and ``return_sensor`` both carry the probe out to the front via.
In hindsight optimisation (Javdani, Srinivasa & Bagnell, RSS 2015) the assist minimises the
expected cost-to-go under its belief over goals; where the probable goals' plans begin with the
same motion, that motion lowers every one of their costs, so it is the expected-cost minimiser
whatever the goal turns out to be. This assist drives exactly that shared motion, a
*shared-prefix plan*:

* each decision it plans every probable task (probability at least ``probable_p``) from the
  scene (:func:`~agents.autocomplete.completion_plans.plan_rest`, the completer's plans) and
  groups them with the most probable one by their common first keyframes, within the travel
  layer (``min_height_m`` up, the gripper unchanged: never a grasp, a set-down or a descent);
  a group of one task is no shared motion: a single task is the rule's to commit to;
* once the group's posterior mass has stayed at ``on_mass`` or more for ``consecutive``
  decisions it drives the common prefix through the completer and ``set_assist``; the blend
  weight rises at the rule's ramp rate times the mass's concentration between ``off_mass`` and
  ``on_mass`` (Dragan & Srinivasa's policy blending: more confidence, more assistance), and it
  shows the operator the group, so a person whose task is in it rests;
* it lets go, at once (the haptic loop re-anchors the operator's mapping), when the prefix is
  done, when the group's mass falls below ``off_mass`` while the operator's hand moves, or when
  the operator opposes its heading (the rule's override), after which that group is blocked
  until the probable tasks change;
* the rule runs beside it, on its own thresholds: when one task wins, the rule commits fully, as
  it does alone, and takes over from the shared motion without a jump (the operator's mapping is
  re-anchored at the blended target first).

A shared engagement counts as a wrong takeover when the operator's own task does not begin with
the prefix it drives: the motion then goes somewhere the operator's task does not go.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from agents.autocomplete.arbiter import Arbiter, ArbiterParams, hand_velocity_world
from agents.autocomplete.completer import TaskCompleter
from agents.autocomplete.completion_plans import plan_rest
from agents.autocomplete.kinematics import ArmKinematics
from agents.autocomplete.rule_assist import RuleAssist
from agents.autocomplete.scene_state import SceneState
from agents.autocomplete.trajectory import UnreachablePlanError
from glovebox_env.env import GloveboxEnv
from glovebox_env.errors import ConfigurationError
from glovebox_env.haptics.assist_channel import AssistCommand
from glovebox_env.sim.spatial import norm_sq, quat_error_world
from glovebox_env.tasks.plans import Waypoint


@dataclass(frozen=True)
class BeliefParams:
    """When and how the :class:`BeliefAssist` drives the motion the probable tasks share.

    Attributes:
        on_mass: posterior mass of the group needed to start its shared motion.
        off_mass: group mass below which it lets go (while the operator's hand moves).
        consecutive: decisions in a row the group must hold ``on_mass``.
        probable_p: tasks less probable than this are left out of the belief.
        min_height_m: the shared motion stays at or above this TCP height (the travel layer) [m].
        share_tolerance_m: keyframes of two plans this close (and with the tool within
            ``share_tolerance_rad``) count as the same [m, rad].
        share_tolerance_rad: see ``share_tolerance_m``.
    """

    on_mass: float = 0.8
    off_mass: float = 0.5
    consecutive: int = 5
    probable_p: float = 0.05
    min_height_m: float = 0.35
    share_tolerance_m: float = 0.01
    share_tolerance_rad: float = 0.05

    def __post_init__(self) -> None:
        if not 0.0 < self.off_mass < self.on_mass <= 1.0:
            raise ConfigurationError(f"BeliefParams needs 0 < off_mass < on_mass <= 1, got {self}")
        if not (self.consecutive >= 1 and 0.0 <= self.probable_p < 1.0):
            raise ConfigurationError(f"BeliefParams needs consecutive >= 1 and 0 <= probable_p < 1, got {self}")
        if not (self.share_tolerance_m > 0.0 and self.share_tolerance_rad > 0.0):
            raise ConfigurationError(f"BeliefParams' share tolerances must be positive, got {self}")


def same_keyframe(a: Waypoint, b: Waypoint, params: BeliefParams) -> bool:
    """Whether two plans' keyframes are one: position, tool orientation and gripper agree."""
    return (
        math.dist(a.position_world_m, b.position_world_m) <= params.share_tolerance_m
        and norm_sq(quat_error_world(a.quat_world, b.quat_world)) <= params.share_tolerance_rad**2
        and (a.gripper_closure >= 0.5) == (b.gripper_closure >= 0.5)
    )


def shared_prefix(plans: list[list[Waypoint]], params: BeliefParams, *, gripper_closure: float) -> list[Waypoint]:
    """The keyframes every plan of ``plans`` begins with, within the travel layer.

    The prefix ends before the first keyframe on which the plans differ, that lies below
    ``params.min_height_m`` or that changes the gripper from ``gripper_closure`` (the gripper's
    state now); each keyframe is the first plan's.
    """
    if not plans or any(not plan for plan in plans):
        return []
    holding = gripper_closure >= 0.5
    prefix: list[Waypoint] = []
    for index, keyframe in enumerate(plans[0]):
        if keyframe.position_world_m[2] < params.min_height_m or (keyframe.gripper_closure >= 0.5) != holding:
            break
        if any(index >= len(plan) or not same_keyframe(plan[index], keyframe, params) for plan in plans[1:]):
            break
        prefix.append(keyframe)
    return prefix


def begins_with(plan: list[Waypoint], prefix: list[Waypoint], params: BeliefParams) -> bool:
    """Whether ``plan`` starts with the keyframes of ``prefix``."""
    return len(plan) >= len(prefix) and all(same_keyframe(a, b, params) for a, b in zip(plan, prefix, strict=False))


@dataclass(frozen=True)
class SharedMotion:
    """What the probable tasks share now: the group, its posterior mass and the common prefix."""

    tasks: tuple[str, ...]
    mass: float
    prefix: list[Waypoint]


class BeliefAssist:
    """The rule beside a shared-prefix assist under the recogniser's belief (see the module docstring).

    Args:
        task_names: the recogniser's class names, (K,).
        kinematics: the Pinocchio arm model.
        arbiter_params: the rule's thresholds and rates (the override and ramps serve both).
        dt_s: env step [s].
        belief_params: when the shared motion starts and stops.
    """

    def __init__(
        self,
        *,
        task_names: tuple[str, ...],
        kinematics: ArmKinematics,
        arbiter_params: ArbiterParams,
        dt_s: float,
        belief_params: BeliefParams | None = None,
    ) -> None:
        self.task_names = task_names
        self.params = belief_params or BeliefParams()
        self.arbiter_params = arbiter_params
        self.dt_s = dt_s
        self.rule = RuleAssist(task_names=task_names, kinematics=kinematics, arbiter_params=arbiter_params, dt_s=dt_s)
        self.completer = TaskCompleter(kinematics)
        # The rule's override test, on the shared motion's heading.
        self._override = Arbiter(task_names=task_names, params=arbiter_params, dt_s=dt_s)
        self.reset(true_task=None)

    def reset(self, *, true_task: str | None) -> None:
        """A new episode; ``true_task`` (the operator's) scores engagements as right or wrong."""
        self.rule.reset(true_task=true_task)
        self.completer.stop()
        self._override.reset()
        self.true_task = true_task
        #: The shared motion being driven (None: none).
        self.shared: SharedMotion | None = None
        self.weight = 0.0
        self._streak = 0
        self._streak_key: tuple[str, ...] = ()
        self._blocked: frozenset[str] | None = None
        self.shared_engagements = self.shared_wrong = self.shared_overrides = 0
        self._shared_latency_s = math.nan

    # --- the study's counters: the rule's and the shared motion's together ------------------

    @property
    def assist_task(self) -> str | None:
        """The one task the assist shows the operator (the rule's commitment), else None."""
        return self.rule.assist_task

    @property
    def shared_tasks(self) -> tuple[str, ...]:
        """The tasks whose shared motion the assist shows it drives (empty: none)."""
        return () if self.shared is None or self.weight <= 0.0 else self.shared.tasks

    @property
    def engagements(self) -> int:
        return self.rule.engagements + self.shared_engagements

    @property
    def wrong_takeovers(self) -> int:
        return self.rule.wrong_takeovers + self.shared_wrong

    @property
    def overrides(self) -> int:
        return self.rule.overrides + self.shared_overrides

    @property
    def takeover_latency_s(self) -> float:
        """Time of the first engagement that drives the operator's own motion [s]; NaN: none."""
        times = [t for t in (self._shared_latency_s, self.rule.takeover_latency_s) if not math.isnan(t)]
        return min(times) if times else math.nan

    # --- one decision --------------------------------------------------------------------------

    def command(
        self,
        env: GloveboxEnv,
        *,
        probabilities: NDArray[np.floating],
        operator_action: NDArray[np.floating],
        contact_force_n: float,
        time_s: float,
    ) -> AssistCommand | None:
        """The assist command for the next env step (None: the operator alone); arguments as for the rule."""
        rule_command = self.rule.command(
            env,
            probabilities=probabilities,
            operator_action=operator_action,
            contact_force_n=contact_force_n,
            time_s=time_s,
        )
        if self.rule.arbiter.engaged or self.rule.arbiter.weight > 0.0:
            if self.shared is not None:
                # The rule commits: from the blended target, so its ramp starts without a jump.
                env.reanchor_operator()
                self._end_shared()
            return rule_command
        probabilities = np.asarray(probabilities, dtype=float)
        if self.shared is not None:
            return self._drive_shared(env, probabilities, operator_action, contact_force_n)
        self._maybe_engage(env, probabilities, time_s)
        return None

    def belief(self, env: GloveboxEnv, probabilities: NDArray[np.floating]) -> SharedMotion:
        """The most probable task's group and what its plans share from the scene now."""
        params = self.params
        state = SceneState.from_env(env)
        plans: dict[str, list[Waypoint]] = {}
        for index in np.argsort(probabilities)[::-1]:
            if probabilities[index] < params.probable_p and plans:
                break
            name = self.task_names[int(index)]
            try:
                plans[name] = plan_rest(name, state)
            except ConfigurationError:  # a task that cannot be planned from this scene shares nothing
                plans[name] = []
        (top, top_plan), *others = plans.items()
        gripper = float(env.teleop.controller.gripper_closure)
        first = shared_prefix([top_plan], params, gripper_closure=gripper)[:1]
        tasks = [top] + [name for name, plan in others if first and plan and same_keyframe(plan[0], first[0], params)]
        prefix = shared_prefix([plans[name] for name in tasks], params, gripper_closure=gripper) if first else []
        mass = float(sum(probabilities[self.task_names.index(name)] for name in tasks))
        return SharedMotion(tasks=tuple(sorted(tasks)), mass=mass, prefix=prefix)

    def _maybe_engage(self, env: GloveboxEnv, probabilities: NDArray[np.floating], time_s: float) -> None:
        motion = self.belief(env, probabilities)
        group = frozenset(motion.tasks)
        if self._blocked is not None and group != self._blocked:
            self._blocked = None
        ready = len(group) >= 2 and motion.prefix and motion.mass >= self.params.on_mass and group != self._blocked
        if not ready:
            self._streak, self._streak_key = 0, ()
            return
        self._streak = self._streak + 1 if motion.tasks == self._streak_key else 1
        self._streak_key = motion.tasks
        if self._streak < self.params.consecutive:
            return
        try:
            self.completer.start_plan(env, "+".join(motion.tasks), motion.prefix)
        except UnreachablePlanError:
            self._streak = 0
            return
        self.shared = motion
        self.weight = 0.0
        self._override.reset()
        self.shared_engagements += 1
        if self.true_task is not None:
            if not begins_with(plan_rest(self.true_task, SceneState.from_env(env)), motion.prefix, self.params):
                self.shared_wrong += 1
            elif math.isnan(self._shared_latency_s):
                self._shared_latency_s = time_s

    def _drive_shared(
        self,
        env: GloveboxEnv,
        probabilities: NDArray[np.floating],
        operator_action: NDArray[np.floating],
        contact_force_n: float,
    ) -> AssistCommand | None:
        assert self.shared is not None
        params, rates = self.params, self.arbiter_params
        master = env.master_params
        hand = hand_velocity_world(
            operator_action, max_handle_speed_m_s=master.max_handle_speed_m_s, motion_scale=master.motion_scale
        )
        if self._override.opposes(hand, self.completer.heading_world_m(env)):
            # Refused: let go at once (the haptic loop re-anchors the operator's mapping).
            self.shared_overrides += 1
            self._blocked = frozenset(self.shared.tasks)
            self._end_shared()
            return None
        mass = float(sum(probabilities[self.task_names.index(name)] for name in self.shared.tasks))
        moving = float(np.linalg.norm(hand)) > rates.active_speed_m_s
        done = self.completer.finished or self.completer.failure is not None
        if done or (mass < params.off_mass and moving):
            # Let go (weight 0 at once: the haptic loop re-anchors the operator's mapping).
            self._end_shared()
            return None
        concentration = min(1.0, max(0.0, (mass - params.off_mass) / (params.on_mass - params.off_mass)))
        self.weight = min(1.0, self.weight + rates.ramp_up_per_s * concentration * self.dt_s)
        if self.weight <= 0.0:
            return None
        return self.completer.command(env, blend_weight=self.weight, contact_force_n=contact_force_n)

    def _end_shared(self) -> None:
        self.shared = None
        self.weight = 0.0
        self.completer.stop()
        self._streak, self._streak_key = 0, ()

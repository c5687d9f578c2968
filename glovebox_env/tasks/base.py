"""The task interface (dm_control's Task role): start state, reward terms, episode end."""

from __future__ import annotations

import abc
import math
from typing import NamedTuple

import numpy as np

from glovebox_env.radiation.field import PointSource
from glovebox_env.sim.contacts import ContactReport
from glovebox_env.sim.physics import GloveboxPhysics
from glovebox_env.sim.spatial import Vec3
from glovebox_env.tasks.plan_scene import PlanScene, TaskDisplay
from glovebox_env.tasks.plan_style import NOMINAL_STYLE, PlanStyle
from glovebox_env.tasks.plans import Waypoint
from glovebox_env.tasks.scene import FLOOR_PLACE_XY_M, SceneFacts


class TaskStep(NamedTuple):
    """What a task says about one env step.

    Attributes:
        reward_terms: named reward terms; the env's reward is their sum.
        terminated: the episode ended (success or failure).
        info: task-specific entries merged into the env's ``info``.
    """

    reward_terms: dict[str, float]
    terminated: bool
    info: dict[str, object]


class Task(abc.ABC):
    """One glovebox task. Tasks read the physics; they never step it (but at set-up)."""

    name: str = "task"
    #: The paper's class label (1 to 7); 0 for tasks outside the paper's set.
    label: int = 0

    @abc.abstractmethod
    def initialize_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:
        """Set the start state (arm pose, objects) in ``physics``."""

    @abc.abstractmethod
    def evaluate(self, physics: GloveboxPhysics, contacts: ContactReport, held: str | None) -> TaskStep:
        """Score the state after an env step; ``held`` is the payload in the gripper, if any."""

    def continue_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:  # noqa: B027
        """Take over the scene as a previous task left it (in a sequence); nothing is moved."""

    @property
    def active_name(self) -> str:
        """The task being done now: the name, or a sequence's current task."""
        return self.name

    def nominal_plan(self, physics: GloveboxPhysics, style: PlanStyle = NOMINAL_STYLE) -> list[Waypoint]:
        """Task-space keyframes with gripper states that complete the task from its start."""
        return []

    def radiation_sources(self) -> list[PointSource]:
        """Fixed sources this episode adds to the field (the canister's own source is the env's)."""
        return []

    def record_reading(self, detector_position_world_m: Vec3, rate_cps: float) -> None:  # noqa: B027
        """A completed probe reading [counts/s] at the detector's position [m]; default: ignored."""


class GloveboxTask(Task):
    """A task with phases, a success test, the shared dense reward and one plan.

    Reward terms: ``reward_distance`` = -|TCP - the current phase's goal point| [m],
    ``reward_success`` = +10 on success, ``reward_unsafe_contact`` = -1 on every step with an
    unsafe contact. The episode terminates on success.

    Plan: :meth:`plan` draws the task's waypoints from a :class:`PlanScene` in a
    :class:`~glovebox_env.tasks.plan_style.PlanStyle`; the nominal plan is it in
    :data:`~glovebox_env.tasks.plan_style.NOMINAL_STYLE`, the completer's in ``COMPLETER_STYLE``.
    """

    SUCCESS_REWARD = 10.0
    #: The payload the task starts with in the gripper (None: it starts empty-handed).
    start_held: str | None = None

    def continue_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:
        self.scene = SceneFacts.from_model(physics.model)

    @staticmethod
    @abc.abstractmethod
    def plan(scene: PlanScene, style: PlanStyle) -> list[Waypoint]:
        """The task's one planner: tool-down keyframes with gripper states that finish the task."""

    def display(self) -> TaskDisplay:
        """What the task shows the operator: the floor place point, and the survey grid if any."""
        return TaskDisplay(place_xy_m=FLOOR_PLACE_XY_M)

    def nominal_plan(self, physics: GloveboxPhysics, style: PlanStyle = NOMINAL_STYLE) -> list[Waypoint]:
        """:meth:`plan` in the nominal style on the scene in ``physics`` (the whole task, as from its start).

        ``style``: the nominal style with a person's own choices in it (the survey's ring order),
        as a varied operator plans (:mod:`glovebox_env.operators.strategy`).
        """
        scene = PlanScene.from_physics(physics, held=self.start_held, facts=self.scene, display=self.display())
        return self.plan(scene, style)

    @abc.abstractmethod
    def phase(self, physics: GloveboxPhysics, held: str | None) -> tuple[str, Vec3]:
        """The current phase's name and its goal point for the TCP, world frame [m]."""

    @abc.abstractmethod
    def succeeded(self, physics: GloveboxPhysics, held: str | None) -> bool:
        """Whether the task is done in this state."""

    def observe(self, physics: GloveboxPhysics, held: str | None) -> None:
        """Accumulate per-episode state (survey coverage) before scoring; default: nothing."""

    def extra_info(self) -> dict[str, object]:
        """Task-specific ``info`` entries (coverage, hotspot error); default: none."""
        return {}

    def evaluate(self, physics: GloveboxPhysics, contacts: ContactReport, held: str | None) -> TaskStep:
        self.observe(physics, held)
        phase, goal = self.phase(physics, held)
        distance = math.dist(goal, physics.tcp_position_view.tolist())
        success = self.succeeded(physics, held)
        terms = {
            "reward_distance": -distance,
            "reward_success": self.SUCCESS_REWARD if success else 0.0,
            "reward_unsafe_contact": -1.0 if contacts.count else 0.0,
        }
        info: dict[str, object] = {"success": success, "phase": phase, **self.extra_info()}
        return TaskStep(reward_terms=terms, terminated=success, info=info)

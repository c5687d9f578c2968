"""Tasks 1 to 6 in succession, each starting where the last ended (the paper's data 2)."""

from __future__ import annotations

import numpy as np

from glovebox_env.sim.contacts import ContactReport
from glovebox_env.sim.physics import GloveboxPhysics
from glovebox_env.sim.spatial import Vec3
from glovebox_env.tasks.base import Task, TaskStep
from glovebox_env.tasks.manipulation import GraspSensorTask, PlaceFloorTask, PostInTask, PostOutTask, ReturnSensorTask
from glovebox_env.tasks.plan_style import NOMINAL_STYLE, PlanStyle
from glovebox_env.tasks.plans import Waypoint
from glovebox_env.tasks.surveys import RadiationSurveyTask


class SequenceTask(Task):
    """post_in, place_floor, grasp_sensor, radiation_survey, return_sensor, post_out in turn.

    The first starts as on its own; each next one takes the scene as the previous left it.
    ``info["task"]`` names the task being done now (the recorded label), ``info["sequence_index"]``
    its position (0 to 5), ``info["task_success"]`` that task's success; ``info["success"]``
    and termination come when the sixth succeeds. Rewards are the current task's terms.
    """

    name = "sequence"

    def __init__(self) -> None:
        self.tasks: list[Task] = [
            PostInTask(),
            PlaceFloorTask(),
            GraspSensorTask(),
            RadiationSurveyTask(),
            ReturnSensorTask(),
            PostOutTask(),
        ]
        self.index = 0
        self._rng = np.random.default_rng()

    @property
    def current(self) -> Task:
        """The task being done now."""
        return self.tasks[min(self.index, len(self.tasks) - 1)]

    @property
    def active_name(self) -> str:
        return self.current.name

    def initialize_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:
        self._rng = rng
        self.index = 0
        self.tasks[0].initialize_episode(physics, rng)

    def evaluate(self, physics: GloveboxPhysics, contacts: ContactReport, held: str | None) -> TaskStep:
        task = self.current
        index = self.index
        outcome = task.evaluate(physics, contacts, held)
        done = False
        if outcome.terminated and self.index < len(self.tasks):
            self.index += 1
            done = self.index == len(self.tasks)
            if not done:
                self.current.continue_episode(physics, self._rng)
        info = {
            **outcome.info,
            "task": task.name,
            "sequence_index": index,
            "task_success": bool(outcome.terminated),
            "success": done,
        }
        return TaskStep(reward_terms=outcome.reward_terms, terminated=done, info=info)

    def nominal_plan(self, physics: GloveboxPhysics, style: PlanStyle = NOMINAL_STYLE) -> list[Waypoint]:
        return self.current.nominal_plan(physics, style)

    def record_reading(self, detector_position_world_m: Vec3, rate_cps: float) -> None:
        self.current.record_reading(detector_position_world_m, rate_cps)

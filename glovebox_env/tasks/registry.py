"""Task names: the paper's seven, in its order, tasks 1-6 in sequence, and free teleoperation."""

from __future__ import annotations

from collections.abc import Callable

from glovebox_env.errors import ConfigurationError
from glovebox_env.tasks.base import GloveboxTask, Task
from glovebox_env.tasks.free_teleop import FreeTeleopTask
from glovebox_env.tasks.manipulation import (
    GraspSensorTask,
    PlaceFloorTask,
    PostInTask,
    PostOutTask,
    ReturnSensorTask,
)
from glovebox_env.tasks.plan_scene import PlanScene
from glovebox_env.tasks.plan_style import PlanStyle
from glovebox_env.tasks.plans import Waypoint
from glovebox_env.tasks.sequence import SequenceTask
from glovebox_env.tasks.surveys import GridSurveyTask, RadiationSurveyTask

#: A task's one planner: the scene and a style in, the waypoints that finish the task out.
TaskPlanner = Callable[[PlanScene, PlanStyle], list[Waypoint]]

TASK_CLASSES: dict[str, type[Task]] = {
    "post_in": PostInTask,
    "place_floor": PlaceFloorTask,
    "grasp_sensor": GraspSensorTask,
    "radiation_survey": RadiationSurveyTask,
    "return_sensor": ReturnSensorTask,
    "post_out": PostOutTask,
    "grid_survey": GridSurveyTask,
    "sequence": SequenceTask,
    "free": FreeTeleopTask,
}

#: The paper's seven tasks, in its order (labels 1-7).
PAPER_TASKS: tuple[str, ...] = (
    "post_in",
    "place_floor",
    "grasp_sensor",
    "radiation_survey",
    "return_sensor",
    "post_out",
    "grid_survey",
)


_PAPER_TASK_CLASSES: tuple[type[GloveboxTask], ...] = (
    PostInTask,
    PlaceFloorTask,
    GraspSensorTask,
    RadiationSurveyTask,
    ReturnSensorTask,
    PostOutTask,
    GridSurveyTask,
)
#: The one planner of each of the paper's seven tasks, by name (``GloveboxTask.plan``).
TASK_PLANNERS: dict[str, TaskPlanner] = {task.name: task.plan for task in _PAPER_TASK_CLASSES}


#: Tasks 1-6, the order the paper recorded them in succession (``"sequence"``; data 2).
SEQUENCE_TASKS: tuple[str, ...] = PAPER_TASKS[:6]


def make_task(name: str) -> Task:
    """A fresh task object by name; an unknown name lists the valid ones."""
    if name not in TASK_CLASSES:
        raise ConfigurationError(f"unknown task {name!r}; valid tasks: {sorted(TASK_CLASSES)}")
    return TASK_CLASSES[name]()

"""Task names: the paper's seven, in its order, tasks 1-6 in sequence, and free teleoperation."""

from __future__ import annotations

from glovebox_env.errors import ConfigurationError
from glovebox_env.tasks.base import Task
from glovebox_env.tasks.free_teleop import FreeTeleopTask
from glovebox_env.tasks.manipulation import (
    GraspSensorTask,
    PlaceFloorTask,
    PostInTask,
    PostOutTask,
    ReturnSensorTask,
)
from glovebox_env.tasks.sequence import SequenceTask
from glovebox_env.tasks.surveys import GridSurveyTask, RadiationSurveyTask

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


def make_task(name: str) -> Task:
    """A fresh task object by name; an unknown name lists the valid ones."""
    if name not in TASK_CLASSES:
        raise ConfigurationError(f"unknown task {name!r}; valid tasks: {sorted(TASK_CLASSES)}")
    return TASK_CLASSES[name]()

"""Tasks: what the operator is asked to do in the glovebox (start state, reward, success)."""

from glovebox_env.tasks.base import Task, TaskStep
from glovebox_env.tasks.free_teleop import FreeTeleopTask

__all__ = ["FreeTeleopTask", "Task", "TaskStep"]

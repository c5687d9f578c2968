"""Tasks: what the operator is asked to do in the glovebox (start state, reward, success, plan)."""

from glovebox_env.tasks.base import GloveboxTask, Task, TaskStep
from glovebox_env.tasks.free_teleop import FreeTeleopTask
from glovebox_env.tasks.registry import TASK_CLASSES, make_task

__all__ = ["TASK_CLASSES", "FreeTeleopTask", "GloveboxTask", "Task", "TaskStep", "make_task"]

"""The completer's plans: each task's one planner, on the scene the assist sees, in the completer's style.

The planners belong to the tasks (:meth:`glovebox_env.tasks.base.GloveboxTask.plan`; the task's
nominal plan is the same planner in the nominal style). In
:data:`~glovebox_env.tasks.plan_style.COMPLETER_STYLE` a planner looks at what is already done
(is the object held? is the tool down? is the TCP already above the grasp?) and plans only the
rest, through the scene's safe heights and vias. A plan is a list of
:class:`~glovebox_env.tasks.plans.Waypoint`; :mod:`agents.autocomplete.trajectory` times it.
"""

from __future__ import annotations

from glovebox_env.errors import ConfigurationError
from glovebox_env.tasks.plan_scene import PlanScene
from glovebox_env.tasks.plan_style import COMPLETER_STYLE
from glovebox_env.tasks.plans import Waypoint
from glovebox_env.tasks.registry import TASK_PLANNERS


def plan_rest(task: str, state: PlanScene) -> list[Waypoint]:
    """Waypoints that finish ``task`` from ``state``; an unknown task lists the valid ones."""
    if task not in TASK_PLANNERS:
        raise ConfigurationError(f"no completer for task {task!r}; completers exist for {sorted(TASK_PLANNERS)}")
    return TASK_PLANNERS[task](state, COMPLETER_STYLE)

"""What the assist may see of the glovebox: the scene as a camera and the arm's sensors show it.

The completers plan from this and nothing else: poses of the arm, the canister and the probe,
what the gripper holds, the task's published goal (the place point an operator is shown) and
the survey display (cells and patches already covered). Never the simulated operator's plan.
"""

from __future__ import annotations

from dataclasses import dataclass

from glovebox_env.env import GloveboxEnv
from glovebox_env.tasks.base import GloveboxTask, Task
from glovebox_env.tasks.plan_scene import PlanScene, TaskDisplay
from glovebox_env.tasks.scene import FLOOR_PLACE_XY_M, SceneFacts
from glovebox_env.tasks.sequence import SequenceTask


def _current_task(task: Task) -> Task:
    return task.current if isinstance(task, SequenceTask) else task


@dataclass(frozen=True)
class SceneState(PlanScene):
    """A snapshot of the scene, world frame, read off the env (the fields of :class:`PlanScene`)."""

    @classmethod
    def from_env(cls, env: GloveboxEnv) -> SceneState:
        """Read the state of ``env`` (the unwrapped Glovebox-v0) as it is now."""
        physics = env.physics
        task = _current_task(env.task)
        held = env.grasp.held_body(physics.data)
        if isinstance(task, GloveboxTask):
            return cls.from_physics(physics, held=held, facts=task.scene, display=task.display())
        facts = SceneFacts.from_model(physics.model)
        return cls.from_physics(physics, held=held, facts=facts, display=TaskDisplay(place_xy_m=FLOOR_PLACE_XY_M))

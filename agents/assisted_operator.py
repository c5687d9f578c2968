"""A simulated operator beside an assist: lets a correct assist drive, takes over from a wrong one.

The assist's task is shown to the operator (as a shared-control display does). When it is the
operator's own task, the operator, after its reaction delay, rests its hand on the handle (no
motion, no clutching, the gripper trigger where it was) and feels the guidance force. When the
assist works on another task, the operator simply goes on with its own, which moves the handle
against the assist's heading: the arbiter's override. When the assist lets go, the operator
looks at the scene afresh and finishes the task from where it stands (the same procedure an
operator is trained in, :func:`agents.completion_plans.plan_rest`).
"""

from __future__ import annotations

import numpy as np

from agents.completion_plans import plan_rest
from agents.scene_state import SceneState
from glovebox_env.env import GloveboxEnv
from glovebox_env.operators import HumanOperator
from glovebox_env.operators.human_operator import ACTION_CLUTCH, ACTION_DEADMAN, ACTION_GRIPPER
from glovebox_env.operators.persona import Persona


class AssistedOperator:
    """One persona doing ``task`` in ``env`` (the unwrapped Glovebox-v0) beside an assist.

    Args:
        persona: how this person moves.
        env: the env, reset to the episode's start.
        task: the task this person is doing.
        rng: the person's randomness.
    """

    def __init__(self, *, persona: Persona, env: GloveboxEnv, task: str, rng: np.random.Generator) -> None:
        self.persona = persona
        self.env = env
        self.task = task
        self.rng = rng
        self.person = HumanOperator.for_env(env, persona=persona, rng=rng)
        self.resting = False
        self._noticed_s = 0.0
        self._trigger = -1.0

    def act(self, observation: dict[str, np.ndarray], *, assist_task: str | None) -> np.ndarray:
        """The action for this step, given the task the assist shows (None: not assisting)."""
        if assist_task == self.task:
            self._noticed_s += self.env.dt
            if self._noticed_s >= self.persona.reaction_delay_s:
                self.resting = True
                action = np.zeros(9)
                action[ACTION_CLUTCH] = -1.0
                action[ACTION_DEADMAN] = 1.0
                action[ACTION_GRIPPER] = self._trigger
                return action
        else:
            self._noticed_s = 0.0
            if self.resting:
                # The assist let go: plan the rest from the scene as it is now.
                self.resting = False
                self.person = HumanOperator.for_env(
                    self.env,
                    persona=self.persona,
                    rng=self.rng,
                    waypoints=plan_rest(self.task, SceneState.from_env(self.env)),
                )
        action = self.person.act(observation)
        self._trigger = float(action[ACTION_GRIPPER])
        return action

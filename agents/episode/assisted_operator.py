"""A simulated operator beside an assist: lets a correct assist drive, takes over from a wrong one.

The assist's task is shown to the operator (as a shared-control display does). When it is the
operator's own task, the operator, after its reaction delay, rests its hand on the handle (no
motion, no clutching, the gripper trigger where it was) and feels the guidance force. When the
assist works on another task, the operator simply goes on with its own, which moves the handle
against the assist's heading: the arbiter's override. When the assist lets go, the operator
looks at the scene afresh and finishes the task from where it stands (the same procedure an
operator is trained in, :func:`agents.autocomplete.completion_plans.plan_rest`). An assist that shows the
operator's task but leaves the arm standing (within 1 cm for 3 s) loses the operator's trust:
the operator takes over as from an assist that let go, and rests again only after the display
has changed.
"""

from __future__ import annotations

import math

import numpy as np

from agents.autocomplete.completion_plans import plan_rest
from agents.autocomplete.scene_state import SceneState
from glovebox_env.action_layout import ACTION_GRIPPER, resting_action
from glovebox_env.env import GloveboxEnv
from glovebox_env.operators import HumanOperator
from glovebox_env.operators.persona import Persona
from glovebox_env.operators.variability import TrialHabits

#: How long a resting operator watches an arm that does not move before taking over [s].
STALL_PATIENCE_S = 3.0
#: TCP travel below which the arm counts as standing [m].
STALL_DISTANCE_M = 0.01


class AssistedOperator:
    """One persona doing ``task`` in ``env`` (the unwrapped Glovebox-v0) beside an assist.

    Args:
        persona: how this person moves.
        env: the env, reset to the episode's start.
        task: the task this person is doing.
        rng: the person's randomness.
        habits: how this person varies in this episode (None: the regular operator), with
            ``habit_rng`` their own randomness and ``start_pause_s`` the pause before the first
            move (see :class:`~glovebox_env.operators.HumanOperator`).
    """

    def __init__(
        self,
        *,
        persona: Persona,
        env: GloveboxEnv,
        task: str,
        rng: np.random.Generator,
        habits: TrialHabits | None = None,
        habit_rng: np.random.Generator | None = None,
        start_pause_s: float = 0.0,
    ) -> None:
        self.persona = persona
        self.env = env
        self.task = task
        self.rng = rng
        self.habits = habits
        self.habit_rng = habit_rng
        self.person = HumanOperator.for_env(
            env, persona=persona, rng=rng, habits=habits, habit_rng=habit_rng, start_pause_s=start_pause_s
        )
        self.resting = False
        #: The operator took over from a standing assist and waits for the display to change.
        self.distrusting = False
        self._noticed_s = 0.0
        self._trigger = -1.0
        self._stall_anchor_m = np.zeros(3)
        self._stall_s = 0.0

    def act(
        self, observation: dict[str, np.ndarray], *, assist_task: str | None, shared_tasks: tuple[str, ...] = ()
    ) -> np.ndarray:
        """The action for this step, given the task the assist shows (None: not assisting).

        ``shared_tasks``: the tasks whose common motion the assist shows it drives (a belief
        assist before it commits); the operator rests on it too when its own task is one of them.
        """
        shown = assist_task == self.task or self.task in shared_tasks
        if shown and not self.distrusting:
            self._noticed_s += self.env.dt
            if self._noticed_s >= self.persona.reaction_delay_s and not self._stalled(observation):
                self.resting = True
                return resting_action(gripper_entry=self._trigger)
        else:
            self._noticed_s = 0.0
            self.distrusting = self.distrusting and shown
            if self.resting:
                # The assist let go: plan the rest from the scene as it is now.
                self.resting = False
                self._replan()
        if self.resting:
            # Lost patience with a standing assist: take over as from one that let go.
            self.resting = False
            self.distrusting = True
            self._replan()
        action = self.person.act(observation)
        self._trigger = float(action[ACTION_GRIPPER])
        return action

    def _stalled(self, observation: dict[str, np.ndarray]) -> bool:
        """Whether the arm has stood within STALL_DISTANCE_M for STALL_PATIENCE_S while resting."""
        tcp = observation["ee_pose"][:3]
        if not self.resting or math.dist(tcp, self._stall_anchor_m) > STALL_DISTANCE_M:
            self._stall_anchor_m = np.array(tcp, dtype=float)
            self._stall_s = 0.0
            return False
        self._stall_s += self.env.dt
        return self._stall_s >= STALL_PATIENCE_S

    def _replan(self) -> None:
        self.person = HumanOperator.for_env(
            self.env,
            persona=self.persona,
            rng=self.rng,
            waypoints=plan_rest(self.task, SceneState.from_env(self.env)),
            habits=self.habits,
            habit_rng=self.habit_rng,
        )

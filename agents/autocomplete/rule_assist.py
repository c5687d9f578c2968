"""The rule-based assist: the arbiter engages the Pinocchio completer on the recognised task.

One decision per env step, from the recogniser's probabilities and the operator's last action.
The effort study runs it as its ``intent`` and ``oracle`` conditions; the residual learned
assist (:mod:`agents.learned.assist_env`) corrects its commands.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from agents.autocomplete.arbiter import Arbiter, ArbiterEvent, ArbiterParams, hand_velocity_world
from agents.autocomplete.completer import TaskCompleter
from agents.autocomplete.kinematics import ArmKinematics
from agents.autocomplete.trajectory import UnreachablePlanError
from glovebox_env.env import GloveboxEnv
from glovebox_env.haptics.assist_channel import AssistCommand


class RuleAssist:
    """Arbiter + completer, with the study's counters.

    Args:
        task_names: the recogniser's class names, (K,).
        kinematics: the Pinocchio arm model.
        arbiter_params: thresholds and rates.
        dt_s: env step [s].
    """

    def __init__(
        self, *, task_names: tuple[str, ...], kinematics: ArmKinematics, arbiter_params: ArbiterParams, dt_s: float
    ) -> None:
        self.task_names = task_names
        self.arbiter = Arbiter(task_names=task_names, params=arbiter_params, dt_s=dt_s)
        self.completer = TaskCompleter(kinematics)
        self.reset(true_task=None)

    def reset(self, *, true_task: str | None) -> None:
        """A new episode; ``true_task`` (the operator's) scores engagements as right or wrong."""
        self.arbiter.reset()
        self.completer.stop()
        self.true_task = true_task
        #: The task the assist shows the operator (None: not assisting).
        self.assist_task: str | None = None
        #: Tasks whose shared motion the assist shows (the rule drives none; see BeliefAssist).
        self.shared_tasks: tuple[str, ...] = ()
        self.engagements = self.wrong_takeovers = self.overrides = 0
        #: Time of the first engagement on the right task [s]; NaN: none yet.
        self.takeover_latency_s = math.nan

    def command(
        self,
        env: GloveboxEnv,
        *,
        probabilities: NDArray[np.floating],
        operator_action: NDArray[np.floating],
        contact_force_n: float,
        time_s: float,
        target_offset_m: NDArray[np.floating] | None = None,
    ) -> AssistCommand | None:
        """The assist command for the next env step (None: the operator alone).

        Args:
            env: the unwrapped env.
            probabilities: the recogniser's class probabilities after the last step, (K,).
            operator_action: the operator's action of the last step, (9,).
            contact_force_n: the largest glovebox contact force of the last step [N].
            time_s: the env's time [s].
            target_offset_m: a correction of the completer's target, world frame [m], (3,).
        """
        params = env.master_params
        completer = self.completer
        decision = self.arbiter.update(
            probabilities,
            operator_velocity_world_m_s=hand_velocity_world(
                operator_action, max_handle_speed_m_s=params.max_handle_speed_m_s, motion_scale=params.motion_scale
            ),
            assist_heading_world_m=completer.heading_world_m(env),
            assist_done=completer.finished or completer.failure is not None,
        )
        if decision.event is ArbiterEvent.ENGAGE:
            self.engagements += 1
            if self.true_task is not None and decision.task != self.true_task:
                self.wrong_takeovers += 1
            elif math.isnan(self.takeover_latency_s):
                self.takeover_latency_s = time_s
            try:
                completer.start(env, str(decision.task))
            except UnreachablePlanError:
                completer.failure = "unreachable plan"
        elif decision.event is ArbiterEvent.OVERRIDE:
            self.overrides += 1
        elif decision.event is ArbiterEvent.RELEASE:
            env.reanchor_operator()
        self.assist_task = decision.task if self.arbiter.engaged else None
        if decision.blend_weight > 0.0 and completer.legs:
            return completer.command(
                env,
                blend_weight=decision.blend_weight,
                contact_force_n=contact_force_n,
                target_offset_m=None if target_offset_m is None else np.asarray(target_offset_m, dtype=float),
            )
        return None

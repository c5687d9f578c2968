"""Autonomous completion from the states where an operator hands over.

A simulated operator does the task for ``handover_s`` seconds; then its hand rests and the
completer, engaged at full weight, finishes the task alone. Used by the tests and by
``benchmarks/handover_success.py`` (success per task across operators and handover times).
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

import glovebox_env  # noqa: F401  (registers Glovebox-v0)
from agents.autocomplete.completer import TaskCompleter
from agents.autocomplete.kinematics import ArmKinematics
from agents.autocomplete.trajectory import UnreachablePlanError
from glovebox_env.action_layout import resting_action
from glovebox_env.env import GloveboxEnv
from glovebox_env.episode import Episode, EpisodeHook
from glovebox_env.fidelity import fidelity_named
from glovebox_env.operators import HumanOperator
from glovebox_env.operators.persona import Persona

#: The operator's action while the assist drives: hand still on the handle, no clutch.
RESTING_ACTION = resting_action()
#: Longest episode [s].
HANDOVER_LIMIT_S = 60.0


@dataclass(frozen=True)
class HandoverResult:
    """How one handover ended.

    Attributes:
        success: the task succeeded.
        failure: why the completer stopped early (contact cap, arrival timeout, unreachable),
            or None.
        handed_over: the operator had not finished the task before the handover time.
        peak_contact_force_n: largest glovebox contact force after the handover [N].
        completion_time_s: episode time at the end [s].
    """

    success: bool
    failure: str | None
    handed_over: bool
    peak_contact_force_n: float
    completion_time_s: float


class _Handover(EpisodeHook):
    """From ``handover_step`` on, the completer drives at full weight; stops when it fails."""

    def __init__(self, completer: TaskCompleter, task: str, handover_step: int) -> None:
        self.completer = completer
        self.task = task
        self.handover_step = handover_step
        self.handed_over = False
        self.peak_contact_force_n = 0.0

    def before_step(self, episode: Episode) -> None:
        if episode.steps < self.handover_step:
            return
        core = episode.core
        if episode.steps == self.handover_step:
            self.handed_over = True
            try:
                self.completer.start(core, self.task)
            except UnreachablePlanError as error:
                self.completer.failure = f"unreachable plan: {error}"
                episode.stop(self.completer.failure)
                return
        force_n = float(episode.info["max_unsafe_contact_force_n"])
        core.set_assist(self.completer.command(core, blend_weight=1.0, contact_force_n=force_n))

    def after_step(self, episode: Episode) -> None:
        if self.handed_over:
            self.peak_contact_force_n = max(
                self.peak_contact_force_n, float(episode.info["max_unsafe_contact_force_n"])
            )
            if self.completer.failure:
                episode.stop(self.completer.failure)


def run_handover(
    *,
    task: str,
    persona: Persona,
    handover_s: float,
    seed: int,
    kinematics: ArmKinematics | None = None,
    fidelity: str = "reference",
) -> HandoverResult:
    """One episode: the operator until ``handover_s``, the completer after (see the module).

    ``fidelity`` names the simulation's fidelity (:data:`~glovebox_env.fidelity.FIDELITIES`).
    """
    env = gym.make("Glovebox-v0", task=task, **fidelity_named(fidelity).env_kwargs())
    core = env.unwrapped
    assert isinstance(core, GloveboxEnv)
    observation, info = env.reset(seed=seed)
    operator = HumanOperator.for_env(core, persona=persona, rng=np.random.default_rng(seed))
    handover = _Handover(TaskCompleter(kinematics or ArmKinematics(core.physics)), task, round(handover_s / core.dt))

    def act(observation: dict[str, np.ndarray]) -> np.ndarray:
        return RESTING_ACTION if handover.handed_over else operator.act(observation)

    episode = Episode(env, observation=observation, info=info, driver=act, hooks=[handover])
    info = episode.run(round(HANDOVER_LIMIT_S / core.dt)).info
    env.close()
    return HandoverResult(
        success=bool(info["success"]),
        failure=handover.completer.failure,
        handed_over=handover.handed_over,
        peak_contact_force_n=handover.peak_contact_force_n,
        completion_time_s=float(info["time_s"]),
    )

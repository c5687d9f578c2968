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
from glovebox_env.env import GloveboxEnv
from glovebox_env.fidelity import fidelity_named
from glovebox_env.operators import HumanOperator
from glovebox_env.operators.persona import Persona

#: The operator's action while the assist drives: hand still on the handle, no clutch.
RESTING_ACTION = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, -1.0, 1.0])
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
    completer = TaskCompleter(kinematics or ArmKinematics(core.physics))
    handover_step = round(handover_s / core.dt)
    peak_contact = 0.0
    handed_over = False
    for step in range(round(HANDOVER_LIMIT_S / core.dt)):
        if step < handover_step:
            action = operator.act(observation)
        else:
            if step == handover_step:
                handed_over = True
                try:
                    completer.start(core, task)
                except UnreachablePlanError as error:
                    completer.failure = f"unreachable plan: {error}"
                    break
            command = completer.command(
                core, blend_weight=1.0, contact_force_n=float(info["max_unsafe_contact_force_n"])
            )
            core.set_assist(command)
            action = RESTING_ACTION
        observation, _, terminated, truncated, info = env.step(action)
        if handed_over:
            peak_contact = max(peak_contact, float(info["max_unsafe_contact_force_n"]))
        if terminated or truncated or completer.failure:
            break
    env.close()
    return HandoverResult(
        success=bool(info["success"]),
        failure=completer.failure,
        handed_over=handed_over,
        peak_contact_force_n=peak_contact,
        completion_time_s=float(info["time_s"]),
    )

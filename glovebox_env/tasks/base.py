"""The task interface (dm_control's Task role): start state, reward terms, episode end."""

from __future__ import annotations

import abc
from typing import NamedTuple

import numpy as np

from glovebox_env.contacts import ContactReport
from glovebox_env.physics import GloveboxPhysics


class TaskStep(NamedTuple):
    """What a task says about one env step.

    Attributes:
        reward_terms: named reward terms; the env's reward is their sum.
        terminated: the episode ended (success or failure).
        info: task-specific entries merged into the env's ``info``.
    """

    reward_terms: dict[str, float]
    terminated: bool
    info: dict[str, object]


class Task(abc.ABC):
    """One glovebox task. Tasks read the physics; they never step it."""

    name: str = "task"

    @abc.abstractmethod
    def initialize_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:
        """Set the start state (arm pose, objects) in ``physics``; no forward pass needed."""

    @abc.abstractmethod
    def evaluate(self, physics: GloveboxPhysics, contacts: ContactReport) -> TaskStep:
        """Score the state after an env step."""

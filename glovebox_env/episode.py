"""The one episode loop: a driver acts on ``Glovebox-v0`` through the master, step by step.

Every part of the package that lets an operator drive the env runs this loop: dataset
generation, the effort study's episodes, ``GloveboxAssist-v0``, handover and threshold tuning.
What differs between them is a hook: an assist that sets the env's assist channel, a
recogniser that reads the joint signals, a recorder, an effort meter, a camera.

One :meth:`Episode.step`, in this order:

1. each hook's :meth:`EpisodeHook.before_step` (an assist commands the assist channel from the
   last step's state; a camera renders);
2. the driver's action from the last observation (:attr:`Episode.action` keeps it);
3. ``env.step(action)``;
4. each hook's :meth:`EpisodeHook.after_step` (a recogniser updates, a meter and a recorder
   read the step).

The episode is over when the env terminates or truncates, or when a hook calls
:meth:`Episode.stop` (before the step, the env is not stepped); :meth:`Episode.run` also ends
it after ``max_steps``. The caller resets the env (its seed, its options) and builds the
driver from the scene it starts in; :class:`Episode` takes it from there.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from glovebox_env.action_layout import ACTION_SIZE

#: The driver: the action (9,) for the observation the operator sees (see :mod:`glovebox_env.action_layout`).
Driver = Callable[[dict[str, np.ndarray]], np.ndarray]
#: Episode length when the env's registration gives none [env steps] (Glovebox-v0's: 120 s).
DEFAULT_MAX_STEPS = 12000


class EpisodeHook:
    """What a part adds to the episode loop; every method does nothing unless overridden."""

    def on_start(self, episode: Episode) -> None:
        """Called once, when the episode is built (the env has been reset)."""

    def before_step(self, episode: Episode) -> None:
        """Called before the driver acts; may call :meth:`Episode.stop` to end before stepping."""

    def after_step(self, episode: Episode) -> None:
        """Called after ``env.step``; :attr:`Episode.observation` and ``info`` are the new ones."""


class Episode:
    """A driver, its hooks and the env's state between steps (see the module docstring).

    Attributes:
        env: the env as made (wrapped or not); ``core`` is ``env.unwrapped``.
        driver: the action source; may be replaced between steps (a new task of a sequence).
        hooks: called in their order.
        observation, info: the env's latest.
        action: the driver's last action, (9,); zeros before the first step.
        steps: env steps taken.
        terminated, truncated: the env's flags of the last step.
        stop_reason: why a hook stopped the episode, or None.
    """

    def __init__(
        self,
        env: gym.Env,
        *,
        observation: dict[str, np.ndarray],
        info: dict[str, Any],
        driver: Driver,
        hooks: Sequence[EpisodeHook] = (),
    ) -> None:
        self.env = env
        self.core: Any = env.unwrapped
        self.driver = driver
        self.hooks = tuple(hooks)
        self.observation = observation
        self.info = info
        self.action = np.zeros(ACTION_SIZE)
        self.steps = 0
        self.terminated = False
        self.truncated = False
        self.stop_reason: str | None = None
        for hook in self.hooks:
            hook.on_start(self)

    @property
    def done(self) -> bool:
        """The env terminated or truncated, or a hook stopped the episode."""
        return self.terminated or self.truncated or self.stop_reason is not None

    def stop(self, reason: str) -> None:
        """End the episode after this call's step phase (from ``before_step``: without stepping)."""
        self.stop_reason = reason

    def step(self) -> bool:
        """One env step with its hooks; returns :attr:`done`."""
        if self.done:
            raise RuntimeError(f"the episode is over ({self._end()}); build a new one after env.reset()")
        for hook in self.hooks:
            hook.before_step(self)
            if self.stop_reason is not None:
                return True  # the later hooks do not act on a step that will not be taken
        self.action = self.driver(self.observation)
        self.observation, _, terminated, truncated, self.info = self.env.step(self.action)
        self.terminated, self.truncated = bool(terminated), bool(truncated)
        self.steps += 1
        for hook in self.hooks:
            hook.after_step(self)
        return self.done

    def run(self, max_steps: int | None = None) -> Episode:
        """Step until done or until :attr:`steps` reaches ``max_steps`` (default: the env's limit, or 12000).

        ``max_steps`` counts from the episode's start, not from this call.
        """
        limit = self.max_steps(self.env) if max_steps is None else max_steps
        while self.steps < limit and not self.done:
            self.step()
        return self

    @staticmethod
    def max_steps(env: gym.Env) -> int:
        """The env's registered episode length [steps], or :data:`DEFAULT_MAX_STEPS`."""
        spec = env.spec
        return spec.max_episode_steps if spec is not None and spec.max_episode_steps else DEFAULT_MAX_STEPS

    def _end(self) -> str:
        if self.stop_reason is not None:
            return f"stopped: {self.stop_reason}"
        return "terminated" if self.terminated else "truncated"

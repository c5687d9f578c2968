"""What the assisted episodes add to the episode loop (:mod:`glovebox_env.episode`).

The recogniser (or the oracle) reads the joint signals after every step; the assist commands
the env's assist channel before every step from those probabilities and the operator's last
action; the effort meter reads every step; a camera keeps frames. The effort study's episodes
and ``GloveboxAssist-v0`` run the same hooks, so both see an episode the same way.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from agents.episode.effort_meter import EffortMeter, StepEffort
from glovebox_env.env import GloveboxEnv
from glovebox_env.episode import Episode, EpisodeHook
from glovebox_env.errors import ConfigurationError
from glovebox_env.haptics.assist_channel import AssistCommand
from intent.online import OnlineRecognizer


class IntentSource(Protocol):
    """Class probabilities, one update per env step."""

    task_names: tuple[str, ...]

    def reset(self) -> None:
        """A new episode: forget every frame seen."""

    def update(self, joint_state: NDArray[np.floating]) -> NDArray[np.floating]:
        """The class probabilities (K,), in ``task_names`` order, after one frame of the 24 joint channels (24,)."""


class RecognizerSource:
    """The online recogniser on the arm's 24 joint signals."""

    def __init__(self, recognizer: OnlineRecognizer) -> None:
        self.recognizer = recognizer
        self.task_names = tuple(recognizer.model.label_map.names)

    def reset(self) -> None:
        self.recognizer.reset()

    def update(self, joint_state: NDArray[np.floating]) -> NDArray[np.floating]:
        return self.recognizer.update(joint_state).probabilities


class OracleSource:
    """Certainty about the true task from the first step."""

    def __init__(self, *, task_names: tuple[str, ...], task: str) -> None:
        if task not in task_names:
            raise ConfigurationError(f"task {task!r} is not one of {task_names}")
        self.task_names = task_names
        self._probabilities = np.array([1.0 if name == task else 0.0 for name in task_names])

    def reset(self) -> None:
        pass

    def update(self, joint_state: NDArray[np.floating]) -> NDArray[np.floating]:
        return self._probabilities


class RecognizerHook(EpisodeHook):
    """Feeds the joint signals to an intent source; :attr:`probabilities` is its latest output, (K,).

    Args:
        source: the recogniser or the oracle.
        include_start: the start state's frame is the first the source sees (the assisted
            episodes); without it the first frame is the first step's (the threshold tuning's
            recorded streams).
        keep: keep every step's probabilities in :attr:`history`.
    """

    def __init__(self, source: IntentSource, *, include_start: bool = True, keep: bool = False) -> None:
        self.source = source
        self.include_start = include_start
        self.keep = keep
        self.probabilities: NDArray[np.floating] | None = None
        self.history: list[NDArray[np.floating]] = []

    def on_start(self, episode: Episode) -> None:
        self.source.reset()
        self.history = []
        self.probabilities = None
        if self.include_start:
            self.probabilities = self.source.update(episode.observation["joint_state"])

    def after_step(self, episode: Episode) -> None:
        self.probabilities = self.source.update(episode.observation["joint_state"])
        if self.keep:
            self.history.append(self.probabilities)


class AssistPolicy(Protocol):
    """An assist on the env's assist channel, deciding once per env step."""

    @property
    def assist_task(self) -> str | None:
        """The task the assist shows the operator (None: not assisting)."""

    def command(
        self,
        env: GloveboxEnv,
        *,
        probabilities: NDArray[np.floating],
        operator_action: NDArray[np.floating],
        contact_force_n: float,
        time_s: float,
    ) -> AssistCommand | None:
        """The command for the next env step (None: the operator alone).

        ``probabilities`` (K,) after the last step, ``operator_action`` the last step's (9,), the
        largest glovebox contact force of the last step [N] and the env's time [s].
        """


class AssistHook(EpisodeHook):
    """Before each step the assist decides on the recogniser's latest probabilities."""

    def __init__(self, assist: AssistPolicy, recognizer: RecognizerHook) -> None:
        self.assist = assist
        self.recognizer = recognizer

    def before_step(self, episode: Episode) -> None:
        probabilities = self.recognizer.probabilities
        if probabilities is None:
            raise RuntimeError("AssistHook needs a RecognizerHook that sees the start state (include_start=True)")
        info = episode.info
        episode.core.set_assist(
            self.assist.command(
                episode.core,
                probabilities=probabilities,
                operator_action=episode.action,
                contact_force_n=float(info["max_unsafe_contact_force_n"]),
                time_s=float(info["time_s"]),
            )
        )


class MeterHook(EpisodeHook):
    """The operator's effort over the episode (:attr:`meter`) and of the last step (:attr:`last`)."""

    def __init__(self) -> None:
        self.meter: EffortMeter | None = None
        self.last: StepEffort | None = None

    def on_start(self, episode: Episode) -> None:
        core = episode.core
        self.meter = EffortMeter(
            handle_pose=episode.observation["master_pose"],
            max_handle_speed_m_s=core.master_params.max_handle_speed_m_s,
            dt_s=core.dt,
        )

    def after_step(self, episode: Episode) -> None:
        assert self.meter is not None
        self.last = self.meter.update(episode.action, episode.observation, episode.info)


class FrameHook(EpisodeHook):
    """Appends the env's rendered frame to ``frames`` every ``every`` steps, before the step."""

    def __init__(self, frames: list[np.ndarray], *, every: int) -> None:
        self.frames = frames
        self.every = every

    def before_step(self, episode: Episode) -> None:
        if episode.steps % self.every == 0:
            self.frames.append(np.asarray(episode.env.render()))

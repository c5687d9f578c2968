"""The live teleop session: a person's device drives Glovebox-v0, the recogniser and the assist run live.

One :class:`TeleopSession` owns the env, the intent source (the shipped recogniser by default),
the assist (none, the rule's arbiter and completer, or the belief assist) and the trial's
recorder. Each env step (100 Hz) it polls the device at the trial's clock, turns the sample
into the master action (:func:`~glovebox_env.devices.protocol.sample_action`), steps the one
episode loop (:class:`~glovebox_env.episode.Episode`) with the effort study's hooks in the
study's order (recogniser, assist, effort meter), and hands the rendered wrench back to the
device. Inside the step the env runs its own haptic loop at the master's rate; the session
paces whole env steps to the wall clock (:class:`RealTimePacer`), so the simulated time keeps
up with the person's, and a slow tick is counted, never skipped.

The same stream of device samples gives the same episode as the effort study's
(:func:`agents.episode.effort_episode.run_episode`) for the same task, seed, fidelity and
assist: the session adds no state of its own to the loop.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import glovebox_env  # noqa: F401  (registers Glovebox-v0)
from agents.autocomplete.belief_assist import BeliefAssist
from agents.autocomplete.kinematics import ArmKinematics
from agents.autocomplete.rule_assist import RuleAssist
from agents.autocomplete.shipped import SHIPPED_MODEL_PATH, arbiter_params
from agents.episode.hooks import AssistHook, MeterHook, RecognizerHook, RecognizerSource
from glovebox_env.action_layout import resting_action
from glovebox_env.devices.protocol import InputDevice, MasterSample, sample_action
from glovebox_env.env import GloveboxEnv
from glovebox_env.episode import Episode, EpisodeHook
from glovebox_env.errors import ConfigurationError
from glovebox_env.fidelity import fidelity_named
from glovebox_env.tasks import TASK_CLASSES
from intent.model import IntentModel
from intent.online import OnlineRecognizer

#: The assists a person can work with: none (the recogniser still runs, for the display), the
#: rule's arbiter and completer (``intent``), and the belief assist.
ASSISTS = ("none", "intent", "belief")
#: Why a trial ended, and whether it is kept as partial (cut off before its end).
END_REASONS = {
    "terminated": False,  # the task's own end (success)
    "time limit": False,
    "stream ended": False,  # a replayed stream ran out (the hand stays still for a second first)
    "reset": True,  # the person restarted the task
    "interrupted": True,  # the window closed, or Ctrl-C
}
#: How long a replayed stream's last sample holds before the trial ends [s].
STREAM_TAIL_S = 1.0


def tasks_a_person_can_do() -> tuple[str, ...]:
    """The seven tasks (the sequence and free teleoperation are not trials of one task)."""
    return tuple(name for name, task in TASK_CLASSES.items() if task.label >= 1)


@dataclass(frozen=True)
class TeleopConfig:
    """What a teleop session runs.

    Attributes:
        task: one of the seven tasks.
        assist: one of :data:`ASSISTS`.
        seed: the first trial's env seed (the start state); trial n uses ``seed + n - 1``.
        fidelity: the simulation's (:data:`~glovebox_env.fidelity.FIDELITIES`); the effort
            study's is ``reference``.
        model_path: the intent model (.pt); None: the shipped one.
        arbiter_path: the arbiter's parameters (JSON); None: the shipped ones.
    """

    task: str
    assist: str = "intent"
    seed: int = 0
    fidelity: str = "reference"
    model_path: Path | None = None
    arbiter_path: Path | None = None

    def __post_init__(self) -> None:
        tasks = tasks_a_person_can_do()
        if self.task not in tasks:
            raise ConfigurationError(f"unknown task {self.task!r}; a teleop trial is one of {list(tasks)}")
        if self.assist not in ASSISTS:
            raise ConfigurationError(f"unknown assist {self.assist!r}; choose one of {list(ASSISTS)}")
        fidelity_named(self.fidelity)


@dataclass
class TickTiming:
    """Wall-clock accounting of the paced loop.

    Attributes:
        compute_s: wall time each tick's work took (poll, step, hooks, feedback) [s].
        late_ticks: ticks that started more than one env step after their deadline.
    """

    compute_s: list[float] = field(default_factory=list)
    late_ticks: int = 0

    def real_time_factor(self, dt_s: float) -> float:
        """Simulated time over compute time: how many times faster than real time the loop could run."""
        total = float(np.sum(self.compute_s))
        return math.inf if total == 0.0 else len(self.compute_s) * dt_s / total


class RealTimePacer:
    """Holds tick k to start no earlier than ``start + k * dt_s`` on the wall clock.

    A late tick is run at once (the simulation catches up), never dropped; one later than a
    whole step is counted in :attr:`TickTiming.late_ticks`.
    """

    def __init__(
        self,
        dt_s: float,
        *,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.dt_s = dt_s
        self.clock = clock
        self.sleep = sleep
        self.timing = TickTiming()
        self._start = clock()
        self._ticks = 0

    def restart(self) -> None:
        """Pace from now (a new trial, or after a pause)."""
        self._start = self.clock()
        self._ticks = 0

    def wait(self) -> None:
        """Sleep until the next tick's deadline."""
        deadline = self._start + self._ticks * self.dt_s
        now = self.clock()
        if now < deadline:
            self.sleep(deadline - now)
        elif now - deadline > self.dt_s:
            self.timing.late_ticks += 1
        self._ticks += 1


@dataclass(frozen=True)
class TrialResult:
    """How a trial ended.

    Attributes:
        trial: its number in the session (from 1).
        seed: its env seed.
        reason: a key of :data:`END_REASONS`.
        success: the task succeeded.
        duration_s: simulated time [s].
        clutch_count: clutch presses.
        master_path_m: the handle's path [m] (the effort study's measure).
        partial: cut off before its end (see :data:`END_REASONS`).
        file: the recording written, or None.
    """

    trial: int
    seed: int
    reason: str
    success: bool
    duration_s: float
    clutch_count: int
    master_path_m: float
    partial: bool
    file: str | None = None


class TrialSink:
    """Where a finished trial goes (a recording folder, a Minari dataset)."""

    def wrap(self, env: gym.Env) -> gym.Env:
        """The env the session steps (a data collector wraps it); default: as it is."""
        return env

    def start(self, session: TeleopSession) -> None:
        """A trial begins (the env has been reset)."""

    def after_step(self, session: TeleopSession) -> None:
        """The session stepped the env."""

    def finish(self, session: TeleopSession, result: TrialResult) -> str | None:
        """The trial is over; returns the file written (or None)."""
        return None

    def close(self) -> None:
        """The session ends."""


class _SinkHook(EpisodeHook):
    def __init__(self, session: TeleopSession) -> None:
        self.session = session

    def after_step(self, episode: Episode) -> None:
        for sink in self.session.sinks:
            sink.after_step(self.session)


class _SwitchedAssist(EpisodeHook):
    """The assist hook behind the person's on/off key: off, the operator drives alone."""

    def __init__(self, hook: AssistHook) -> None:
        self.hook = hook
        self.enabled = True

    def before_step(self, episode: Episode) -> None:
        if self.enabled:
            self.hook.before_step(episode)
        else:
            episode.core.set_assist(None)


class TeleopSession:
    """A person's session at the glovebox: trials of one task through one device.

    Call :meth:`start_trial`, then :meth:`step` until it returns True, then
    :meth:`finish_trial`; :meth:`run_trial` does all three, paced or not. :meth:`close` at the
    end (or use the session as a context manager).

    Args:
        config: what to run.
        device: the person's input device.
        sinks: where each finished trial goes (:mod:`agents.teleop.recording`).
    """

    def __init__(self, config: TeleopConfig, device: InputDevice, *, sinks: tuple[TrialSink, ...] = ()) -> None:
        self.config = config
        self.device = device
        self.sinks = sinks
        env: gym.Env = gym.make(
            "Glovebox-v0", task=config.task, disable_env_checker=True, **fidelity_named(config.fidelity).env_kwargs()
        )
        # The first step loads the compiled haptic kernel (about a second): taken here, before
        # any sink sees the env and before the pacing starts, or the first trial's first second
        # would run late. Each trial's reset re-seeds the env, so this step leaves no trace.
        env.reset(seed=config.seed)
        env.step(resting_action())
        for sink in sinks:
            env = sink.wrap(env)
        self.env = env
        core = env.unwrapped
        assert isinstance(core, GloveboxEnv)
        self.core = core
        self.dt_s = core.dt
        model = IntentModel.load(config.model_path or SHIPPED_MODEL_PATH)
        recogniser = OnlineRecognizer(model)
        self.confidence = recogniser.confidence
        self.recognizer = RecognizerHook(RecognizerSource(recogniser))
        self.task_names: tuple[str, ...] = self.recognizer.source.task_names
        self.assist: RuleAssist | BeliefAssist | None = None
        self._switch: _SwitchedAssist | None = None
        if config.assist != "none":
            arbiter = arbiter_params(config.arbiter_path)
            arm = ArmKinematics(core.physics)
            if config.assist == "belief":
                self.assist = BeliefAssist(
                    task_names=self.task_names, kinematics=arm, arbiter_params=arbiter, dt_s=core.dt
                )
            else:
                self.assist = RuleAssist(
                    task_names=self.task_names, kinematics=arm, arbiter_params=arbiter, dt_s=core.dt
                )
            self._switch = _SwitchedAssist(AssistHook(self.assist, self.recognizer))
        self.meter = MeterHook()
        self.trial = 0
        #: The last trial's result (also of one ended by an error; None before the first).
        self.last_result: TrialResult | None = None
        self.episode: Episode | None = None
        self.sample: MasterSample | None = None
        self.samples: list[MasterSample] = []
        self._reset_requested = False
        self._assist_wanted = self._switch is not None
        self._stream_tail_steps = 0

    # -- the person's keys (called from the viewer's thread: they only leave a request, which
    # the loop's thread applies at its next step) ------------------------------------------ -------------------------------------------------------------------

    @property
    def assist_enabled(self) -> bool:
        """The assist is on, or asked to be from the next step (False: none configured, or switched off)."""
        return self._assist_wanted

    def toggle_assist(self) -> None:
        """Switch the assist off (the operator alone) or back on (the arbiter starts afresh), from the next step."""
        if self._switch is not None:
            self._assist_wanted = not self._assist_wanted

    def _apply_assist_switch(self) -> None:
        if self._switch is None or self.assist is None or self._switch.enabled == self._assist_wanted:
            return
        self._switch.enabled = self._assist_wanted
        if self._assist_wanted:
            self.assist.reset(true_task=self.config.task)

    def request_reset(self) -> None:
        """End the trial at the next step (kept as partial) so that a new one can start."""
        self._reset_requested = True

    # -- one trial ---------------------------------------------------------------------------

    def start_trial(self) -> None:
        """Reset the env for the next trial (seed ``config.seed + trial - 1``) and build its episode."""
        self.trial += 1
        observation, info = self.env.reset(seed=self.seed)
        if self.assist is not None:
            self.assist.reset(true_task=self.config.task)
        hooks: list[EpisodeHook] = [self.recognizer]
        if self._switch is not None:
            hooks.append(self._switch)
        hooks += [self.meter, _SinkHook(self)]
        self.samples = []
        self.sample = None
        self._reset_requested = False
        self._stream_tail_steps = 0
        self.episode = Episode(self.env, observation=observation, info=info, driver=self._act, hooks=hooks)
        for sink in self.sinks:
            sink.start(self)

    @property
    def seed(self) -> int:
        """The current trial's env seed."""
        return self.config.seed + max(self.trial, 1) - 1

    @property
    def trial_time_s(self) -> float:
        """Simulated time since the trial's start [s]."""
        return 0.0 if self.episode is None else self.episode.steps * self.dt_s

    def _act(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        sample = self.device.poll(self.trial_time_s)
        self.sample = sample
        self.samples.append(sample)
        return sample_action(
            sample,
            master_pose=observation["master_pose"],
            max_handle_speed_m_s=self.core.master_params.max_handle_speed_m_s,
            max_handle_rate_rad_s=self.core.master_params.max_handle_rate_rad_s,
            dt_s=self.dt_s,
        )

    def step(self) -> str | None:
        """One env step; the reason the trial is over (a key of :data:`END_REASONS`), or None."""
        episode = self._episode()
        if self._reset_requested:
            return "reset"
        self._apply_assist_switch()
        episode.step()
        self.device.feedback(episode.observation["feedback_wrench"])
        if episode.terminated:
            return "terminated"
        if episode.truncated or episode.steps >= Episode.max_steps(self.env):
            return "time limit"
        if getattr(self.device, "finished", False):  # a replayed stream ran out
            self._stream_tail_steps += 1
            if self._stream_tail_steps * self.dt_s >= STREAM_TAIL_S:
                return "stream ended"
        return None

    def finish_trial(self, reason: str) -> TrialResult:
        """Close the trial: every sink keeps it (partial where the reason says so)."""
        if reason not in END_REASONS:
            raise ConfigurationError(f"unknown end reason {reason!r}; one of {list(END_REASONS)}")
        episode = self._episode()
        info = episode.info
        assert self.meter.meter is not None
        result = TrialResult(
            trial=self.trial,
            seed=self.seed,
            reason=reason,
            success=bool(info["success"]),
            duration_s=round(self.trial_time_s, 6),
            clutch_count=int(info["clutch_count"]),
            master_path_m=self.meter.meter.path_m,
            partial=END_REASONS[reason],
        )
        self.episode = None
        if episode.steps == 0:  # ended before its first step (F10 twice): nothing to keep
            return result
        files: list[str | None] = []
        failure: Exception | None = None
        for sink in self.sinks:
            try:
                files.append(sink.finish(self, result))
            except Exception as error:  # the other sinks still keep the trial
                failure = failure or error
        if failure is not None:
            raise failure
        written = next((name for name in files if name), None)
        return TrialResult(**{**result.__dict__, "file": written})

    def run_trial(
        self, *, pacer: RealTimePacer | None = None, between: Callable[[], bool] | None = None
    ) -> TrialResult:
        """Run one trial to its end; paced to the wall clock with a ``pacer``.

        ``between`` runs after each step (the viewer's frame, a deadline); returning False ends
        the trial as interrupted (the window closed). Ctrl-C, or any error (a device that fails,
        a full disk), ends it so too, and is raised again after the trial is kept.
        """
        self.start_trial()
        if pacer is not None:
            pacer.restart()
        reason: str | None = None
        try:
            while reason is None:
                if pacer is not None:
                    pacer.wait()
                tick = time.perf_counter()
                reason = self.step()
                if pacer is not None:
                    pacer.timing.compute_s.append(time.perf_counter() - tick)
                if reason is None and between is not None and not between():
                    reason = "interrupted"
        except BaseException:
            if self.episode is not None:
                with contextlib.suppress(Exception):  # the error that ended the trial is the one to report
                    self.last_result = self.finish_trial("interrupted")
            raise
        self.last_result = self.finish_trial(reason)
        return self.last_result

    def _episode(self) -> Episode:
        if self.episode is None:
            raise RuntimeError("no trial is running: call start_trial() first")
        return self.episode

    # -- what the person sees ----------------------------------------------------------------

    def display_state(self) -> DisplayState:
        """What the overlay shows after the last step."""
        episode = self._episode()
        info: dict[str, Any] = episode.info
        probabilities = self.recognizer.probabilities
        if probabilities is None:
            probabilities = np.full(len(self.task_names), 1.0 / len(self.task_names))
        sample = self.sample
        return DisplayState(
            task=self.config.task,
            trial=self.trial,
            time_s=self.trial_time_s,
            task_names=self.task_names,
            probabilities=np.asarray(probabilities, dtype=float),
            confidence=self.confidence,
            assist=self.config.assist,
            assist_enabled=self.assist_enabled,
            assist_weight=float(info.get("assist_weight", 0.0)),
            assist_task=None if self.assist is None else self.assist.assist_task,
            shared_tasks=tuple(getattr(self.assist, "shared_tasks", ()) or ()),
            clutch=bool(sample.clutch) if sample is not None else False,
            deadman=bool(episode.observation["deadman"][0]),
            master_state=str(info.get("master_state", "")),
            indexing_mode=str(self.core.master_params.indexing_mode.value),
            feedback_wrench=np.asarray(episode.observation["feedback_wrench"], dtype=float),
            tcp_position_world_m=np.asarray(episode.observation["ee_pose"][:3], dtype=float),
            success=bool(info.get("success", False)),
        )

    # -- the session's end -------------------------------------------------------------------

    def close(self) -> None:
        """Close the sinks (a Minari dataset is written here), the device and the env; each even if one fails."""
        errors: list[BaseException] = []
        for close in (*(sink.close for sink in self.sinks), self.device.close, self.env.close):
            try:
                close()
            except Exception as error:
                errors.append(error)
        if errors:
            raise errors[0]

    def __enter__(self) -> TeleopSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class DisplayState:
    """What the person sees on screen (see :mod:`agents.teleop.overlay`).

    Attributes:
        task, trial, time_s: the trial and its simulated time [s].
        task_names, probabilities: the recogniser's classes and its probabilities, (K,).
        confidence: the top probability at which the recogniser names a task (below: not sure).
        assist, assist_enabled: the configured assist and whether it is on.
        assist_weight: the arbiter's blend weight, 0 .. 1.
        assist_task: the task the assist works on (None: not engaged).
        shared_tasks: the belief assist's probable tasks whose shared motion it drives.
        clutch, deadman: the person's buttons (deadman: the master is not released).
        master_state: ``coupled``, ``indexing`` or ``released``.
        indexing_mode: how the clutch re-indexes (``MasterParams.indexing_mode``).
        feedback_wrench: the rendered wrench on the handle, master frame = world axes [N, N m], (6,).
        tcp_position_world_m: where the arrow starts, (3,).
        success: the task is done.
    """

    task: str
    trial: int
    time_s: float
    task_names: tuple[str, ...]
    probabilities: np.ndarray
    confidence: float
    assist: str
    assist_enabled: bool
    assist_weight: float
    assist_task: str | None
    shared_tasks: tuple[str, ...]
    clutch: bool
    deadman: bool
    master_state: str
    indexing_mode: str
    feedback_wrench: np.ndarray
    tcp_position_world_m: np.ndarray
    success: bool

    @property
    def sure(self) -> bool:
        """The recogniser names a task (its top probability reaches :attr:`confidence`)."""
        return float(np.max(self.probabilities)) >= self.confidence

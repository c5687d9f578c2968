"""``GloveboxAssist-v0``: the copilot's view of Glovebox-v0, for learning assist policies.

A simulated operator (a persona drawn per episode, by default from the training personas) does
one task (fixed, or drawn per episode from ``tasks``) through the haptic master, exactly as in
the effort study's episodes
(:class:`~agents.episode.assisted_operator.AssistedOperator`: it rests on the handle while the assist
shows its task, takes over from an assist that works on something else or leaves the arm
standing). The agent's action is Glovebox-v0's assist channel, in one of three modes
(:mod:`agents.learned.action`): ``direct``, ``residual`` on top of the rule-based assist, or
``arbitration`` (the policy sets the arbiter's weight and its task; the completers move). The
online recogniser runs on the arm's joint signals all along.

**Action** ``Box(-1, 1, (5,))`` (direct), ``Box(-1, 1, (4,))`` (residual) or
``Box(-1, 1, (1 + K,))`` (arbitration), float32, held for ``decision_period_steps`` control
steps (default 10: a decision every 0.1 s).

**Observation** ``Box(-inf, inf, (63 + K,), float32)``, K the recogniser's classes (7 for the
shipped model): :mod:`agents.learned.observation`. In the arbitration mode the entries that
come from the operator's task (its goal point and its survey coverage) are zero: the policy
chooses the task from the recogniser and the scene, as the rule does.

**Reward**: :mod:`agents.learned.reward`; each term in ``info`` as ``reward_<name>``.

**Rendering**: ``render_mode="rgb_array"`` gives Glovebox-v0's front camera at 320 x 240.

**Episode end**: terminated on the task's success; truncated at ``limit_s`` (default 60 s; the
operators take 5-40 s unassisted).

**Info**: ``reward_*``; ``success``; ``time_s``; ``persona``; ``assist_weight``;
``assist_task`` (what the operator is shown); ``clutch_count``; ``operator_resting``;
``is_success`` (the same as ``success``, for SB3's evaluation).

**Arguments** (keyword-only, all plain values so settings can be saved as JSON):

| argument | default | meaning |
|---|---|---|
| task | "grid_survey" | the operator's task (one of the seven) |
| tasks | None | tasks drawn from per episode (``reset(options={"task": name})`` picks one); None: ``task`` only |
| mode | "residual" | "direct", "residual" or "arbitration" |
| variability | "low" | the operators' level (:mod:`glovebox_env.operators.variability`); an episode's habits depend on its persona and seed, as in the study |
| personas | the training personas | persona names drawn from per episode (``reset(options={"persona": name})`` picks one) |
| model_path | the shipped intent model | the recogniser's model (.pt) |
| arbiter_path | the shipped thresholds | arbiter parameters (JSON from ``glovebox tune-arbiter``) |
| decision_period_steps | 10 | control steps (10 ms each) per decision |
| limit_s | 60.0 | episode limit [s] |
| fidelity | "reference" | Glovebox-v0's fidelity, a key of :data:`~glovebox_env.fidelity.FIDELITIES` ("fast": 2 ms physics and resting objects asleep, more env steps per second) |
| reward_weights | defaults | dict of :class:`~agents.learned.reward.AssistRewardWeights` fields |
| render_mode | None | None or "rgb_array" (the front camera, 320 x 240) |
| episode_cycle | None | [[persona, seed], ...] or [[persona, seed, task], ...]: episodes reset without a seed go through these in turn (fixed evaluation episodes; :meth:`restart_cycle`) |
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from agents.autocomplete.arbiter import ArbiterParams
from agents.autocomplete.kinematics import ArmKinematics
from agents.autocomplete.rule_assist import RuleAssist
from agents.episode.assisted_operator import AssistedOperator
from agents.episode.effort_episode import EpisodeMetrics, episode_metrics
from agents.episode.hooks import AssistHook, MeterHook, RecognizerHook, RecognizerSource
from agents.learned.action import (
    ASSIST_MODES,
    ArbitrationAssist,
    AssistActionLimits,
    DirectAssist,
    ResidualAssist,
    action_size,
)
from agents.learned.observation import assist_observation, observation_size
from agents.learned.reward import (
    REWARD_TERMS,
    AssistRewardWeights,
    PhaseProgress,
    correction_cost,
    step_reward_terms,
)
from glovebox_env.env import GloveboxEnv
from glovebox_env.episode import Episode
from glovebox_env.errors import ConfigurationError, InvalidActionError
from glovebox_env.fidelity import fidelity_named
from glovebox_env.operators import NAMED_PERSONAS, TRAINING_PERSONAS
from glovebox_env.operators.variability import trial_habits, variability_level
from glovebox_env.tasks.base import GloveboxTask
from glovebox_env.tasks.registry import PAPER_TASKS
from glovebox_env.validation import action_array
from intent.model import IntentModel
from intent.online import OnlineRecognizer

DEFAULT_DECISION_PERIOD_STEPS = 10
DEFAULT_LIMIT_S = 60.0


class GloveboxAssistEnv(gym.Env[np.ndarray, np.ndarray]):
    """A simulated operator at the master; the agent is the assist (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012 (Gymnasium's convention)

    def __init__(
        self,
        *,
        task: str = "grid_survey",
        tasks: tuple[str, ...] | list[str] | None = None,
        mode: str = "residual",
        variability: str = "low",
        personas: tuple[str, ...] | list[str] = TRAINING_PERSONAS,
        model_path: str | None = None,
        arbiter_path: str | None = None,
        decision_period_steps: int = DEFAULT_DECISION_PERIOD_STEPS,
        limit_s: float = DEFAULT_LIMIT_S,
        fidelity: str = "reference",
        reward_weights: dict[str, float] | None = None,
        episode_cycle: list[tuple[str, int]] | list[list[Any]] | None = None,
        render_mode: str | None = None,
    ) -> None:
        from agents.autocomplete.arbiter import load_arbiter_params
        from agents.autocomplete.shipped import SHIPPED_ARBITER_PATH, SHIPPED_MODEL_PATH

        if mode not in ASSIST_MODES:
            raise ConfigurationError(f"unknown assist mode {mode!r}; modes: {ASSIST_MODES}")
        if isinstance(personas, str):
            raise ConfigurationError(f"personas must be a list of persona names, got the string {personas!r}")
        unknown = [name for name in personas if name not in NAMED_PERSONAS]
        if unknown or not personas:
            raise ConfigurationError(f"personas must be named personas {sorted(NAMED_PERSONAS)}, got {list(personas)}")
        if isinstance(decision_period_steps, bool) or not (
            isinstance(decision_period_steps, (int, np.integer)) and decision_period_steps >= 1
        ):
            raise ConfigurationError(f"decision_period_steps must be a positive int, got {decision_period_steps!r}")
        decision_period_steps = int(decision_period_steps)
        if not (isinstance(limit_s, (int, float)) and math.isfinite(limit_s) and limit_s > 0.0):
            raise ConfigurationError(f"limit_s must be a positive number of seconds, got {limit_s!r}")
        if isinstance(tasks, str):
            raise ConfigurationError(f"tasks must be a list of task names, got the string {tasks!r}")
        self.tasks = (task,) if tasks is None else tuple(tasks)
        bad_tasks = [name for name in self.tasks if name not in PAPER_TASKS]
        if bad_tasks or not self.tasks:
            raise ConfigurationError(
                f"GloveboxAssist-v0 needs tasks among the seven tasks {PAPER_TASKS}, got {list(self.tasks)}"
            )
        if mode == "direct" and len(self.tasks) > 1:
            raise ConfigurationError(f"the direct mode drives one task; got tasks {list(self.tasks)}")
        variability_level(variability)  # an unknown level is named here
        self.variability = variability
        cycle = [_cycle_entry(entry, default_task=self.tasks[0]) for entry in (episode_cycle or [])]
        bad = [persona for persona, _, _ in cycle if persona not in NAMED_PERSONAS]
        if bad:
            raise ConfigurationError(f"episode_cycle names unknown personas {bad}")
        self.episode_cycle = cycle
        self._cycle_index = 0
        self.mode = mode
        self.personas = tuple(personas)
        self.decision_period_steps = decision_period_steps
        self.limit_s = float(limit_s)
        self.reward_weights = AssistRewardWeights.from_dict(reward_weights or {})
        if render_mode not in (None, "rgb_array"):
            raise ConfigurationError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.fidelity = fidelity
        self._env_kwargs = {
            **fidelity_named(fidelity).env_kwargs(),
            "render_mode": render_mode,
            "width": 320,
            "height": 240,
        }
        model = IntentModel.load(Path(model_path) if model_path else SHIPPED_MODEL_PATH)
        unknown_tasks = [name for name in self.tasks if name not in model.label_map.names]
        if unknown_tasks:
            raise ConfigurationError(
                f"the intent model knows no tasks {unknown_tasks}; its classes: {model.label_map.names}"
            )
        self.intent = RecognizerSource(OnlineRecognizer(model))
        arbiter_file = Path(arbiter_path) if arbiter_path else SHIPPED_ARBITER_PATH
        self._arbiter = load_arbiter_params(arbiter_file) if arbiter_file.exists() else ArbiterParams()
        #: Glovebox-v0 and the assist of each task met so far (built on first use).
        self._worlds: dict[str, tuple[GloveboxEnv, DirectAssist | ResidualAssist | ArbitrationAssist]] = {}
        self._select_task(self.tasks[0])
        size = action_size(mode, len(self.intent.task_names))
        self.action_space = spaces.Box(-1.0, 1.0, shape=(size,), dtype=np.float32)
        size = observation_size(len(self.intent.task_names))
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float32)
        self.persona_name = self.personas[0]
        self.episode: Episode | None = None
        self._recognizer = RecognizerHook(self.intent)
        self._meter = MeterHook()
        self._seed = 0

    # ------------------------------------------------------------------ Gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        persona = options.get("persona")
        task = options.get("task")
        if seed is None and persona is None and self.episode_cycle:
            persona, seed, task = self.episode_cycle[self._cycle_index % len(self.episode_cycle)]
            self._cycle_index += 1
        if task is None:
            task = self.tasks[int(self.np_random.integers(len(self.tasks)))] if len(self.tasks) > 1 else self.tasks[0]
        elif task not in self.tasks:
            raise ConfigurationError(f"task {task!r} is not one of this env's tasks {list(self.tasks)}")
        self._select_task(str(task))
        if persona is None:
            persona = self.personas[int(self.np_random.integers(len(self.personas)))]
        elif persona not in NAMED_PERSONAS:
            raise ConfigurationError(f"unknown persona {persona!r}; named personas: {sorted(NAMED_PERSONAS)}")
        self.persona_name = str(persona)
        # With a seed the episode is the effort study's episode of that seed.
        self._seed = int(seed) if seed is not None else int(self.np_random.integers(2**31 - 1))
        core = self.glovebox
        observation, info = core.reset(seed=self._seed)
        # The person's first trial of the task, as in the study's episodes.
        habits, habit_rng = trial_habits(self.variability, persona=self.persona_name, seed=self._seed, trial=1)
        self.operator = AssistedOperator(
            persona=NAMED_PERSONAS[self.persona_name],
            env=core,
            task=self.task_name,
            rng=np.random.default_rng(self._seed),
            habits=habits,
            habit_rng=habit_rng,
            start_pause_s=0.0 if habits is None else habits.onset_s,
        )
        self.assist.reset(true_task=self.task_name)
        # The hooks start afresh in Episode's on_start (the recogniser reset, a new meter).
        self.episode = Episode(
            core,
            observation=observation,
            info=info,
            driver=self._operator_act,
            hooks=(self._recognizer, AssistHook(self.assist, self._recognizer), self._meter),
        )
        self._progress = self._phase_progress(info)
        self._takeovers = 0
        return self._assist_observation(), self._step_info({name: 0.0 for name in REWARD_TERMS})

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.episode is None:
            raise RuntimeError("GloveboxAssist-v0: step() before reset()")
        array = action_array(action, shape=self.action_space.shape or ())
        if not np.all(np.isfinite(array)):
            raise InvalidActionError(f"action contains NaN or inf: {array.tolist()}")
        self.assist.set_action(array)
        episode = self.episode
        terms = dict.fromkeys(REWARD_TERMS, 0.0)
        if isinstance(self.assist, (ResidualAssist, ArbitrationAssist)):
            terms["correction"] = correction_cost(self.reward_weights, self.assist.correction)
        terminated = truncated = False
        for _ in range(self.decision_period_steps):
            episode.step()
            info = episode.info
            terminated = episode.terminated
            assert self._meter.last is not None
            progress = self._phase_progress(info)
            step_terms = step_reward_terms(
                self.reward_weights,
                effort=self._meter.last,
                previous=self._progress,
                current=progress,
                success=bool(info["success"]),
                assist_weight=float(info["assist_weight"]),
                operator_resting=self.operator.resting,
                dt_s=self.glovebox.dt,
            )
            self._progress = progress
            for name, value in step_terms.items():
                terms[name] += value
            truncated = float(info["time_s"]) >= self.limit_s - 1e-9
            if terminated or truncated:
                break
        return (
            self._assist_observation(),
            float(sum(terms.values())),
            bool(terminated),
            bool(truncated and not terminated),
            self._step_info(terms),
        )

    def _operator_act(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """The operator's action beside the assist, counting takeovers from a standing assist."""
        distrusting = self.operator.distrusting
        action = self.operator.act(observation, assist_task=self.assist.assist_task)
        self._takeovers += int(self.operator.distrusting and not distrusting)
        return action

    def render(self) -> np.ndarray | None:
        """The front camera, 320 x 240 RGB, with ``render_mode="rgb_array"``; else None."""
        return self.glovebox.render()

    def close(self) -> None:
        for glovebox, _ in self._worlds.values():
            glovebox.close()

    def restart_cycle(self) -> None:
        """The next reset without a seed starts ``episode_cycle`` from its first episode."""
        self._cycle_index = 0

    # ------------------------------------------------------------------ the study's view
    def episode_metrics(self, *, condition: str = "learned") -> EpisodeMetrics:
        """The effort study's metrics of the episode so far (call when it has ended)."""
        if self.episode is None or self._meter.meter is None:
            raise RuntimeError("GloveboxAssist-v0: episode_metrics() before reset()")
        metrics = episode_metrics(
            task=self.task_name,
            persona=self.persona_name,
            condition=condition,
            seed=self._seed,
            info=self.episode.info,
            meter=self._meter.meter,
            assist=self.assist,
        )
        # Taking over from an assist that left the arm standing is an override too.
        return replace(metrics, overrides=metrics.overrides + self._takeovers)

    # ------------------------------------------------------------------ plumbing
    def _select_task(self, task: str) -> None:
        """Make ``task``'s Glovebox-v0 and assist the current ones (building them on first use)."""
        if task not in self._worlds:
            glovebox = GloveboxEnv(task=task, **self._env_kwargs)
            if not isinstance(glovebox.task, GloveboxTask):
                raise ConfigurationError(f"GloveboxAssist-v0 needs one of the seven tasks, got {task!r}")
            dt = glovebox.dt
            limits = AssistActionLimits()
            assist: DirectAssist | ResidualAssist | ArbitrationAssist
            if self.mode == "direct":
                assist = DirectAssist(task=task, limits=limits, dt_s=dt)
            else:
                rule = RuleAssist(
                    task_names=self.intent.task_names,
                    kinematics=ArmKinematics(glovebox.physics),
                    arbiter_params=self._arbiter,
                    dt_s=dt,
                )
                channel = ResidualAssist if self.mode == "residual" else ArbitrationAssist
                assist = channel(rule=rule, limits=limits, dt_s=dt)
            self._worlds[task] = (glovebox, assist)
        self.task_name = task
        self.glovebox, self.assist = self._worlds[task]

    def _phase_progress(self, info: dict[str, Any]) -> PhaseProgress:
        coverage = info.get("survey_coverage", 0.0)
        return PhaseProgress(
            phase=str(info["phase"]),
            distance_m=-float(info["reward_distance"]),
            coverage=0.0 if coverage is None or math.isnan(float(coverage)) else float(coverage),
        )

    def _goal_minus_tcp_m(self) -> NDArray[np.float64]:
        core = self.glovebox
        task = core.task
        assert isinstance(task, GloveboxTask)
        _, goal = task.phase(core.physics, self._episode().info["held_object"])
        return np.asarray(goal, dtype=float) - core.physics.tcp_position_view

    def _assist_observation(self) -> np.ndarray:
        core = self.glovebox
        completer_offset = np.zeros(3)
        rule_weight = 0.0
        active = False
        if isinstance(self.assist, (ResidualAssist, ArbitrationAssist)):
            completer = self.assist.rule.completer
            active = completer.active
            if active:
                target, _, _ = completer.target()
                completer_offset = np.asarray(target, dtype=float) - core.physics.tcp_position_view
            rule_weight = self.assist.rule_weight
        episode = self._episode()
        probabilities = self._recognizer.probabilities
        assert probabilities is not None
        # The arbitration policy must find the task as the rule does: not from the task's own goal.
        task_blind = self.mode == "arbitration"
        return assist_observation(
            glovebox_observation=episode.observation,
            operator_action=episode.action,
            probabilities=probabilities,
            assist_weight=float(episode.info["assist_weight"]),
            held=episode.info["held_object"],
            goal_minus_tcp_m=np.zeros(3) if task_blind else self._goal_minus_tcp_m(),
            coverage=0.0 if task_blind else self._progress.coverage,
            elapsed_s=float(episode.info["time_s"]),
            completer_target_minus_tcp_m=completer_offset,
            rule_weight=rule_weight,
            completer_active=active,
        )

    def _episode(self) -> Episode:
        if self.episode is None:
            raise RuntimeError("GloveboxAssist-v0: used before reset()")
        return self.episode

    def _step_info(self, terms: dict[str, float]) -> dict[str, Any]:
        info = self._episode().info
        return {
            **{f"reward_{name}": value for name, value in terms.items()},
            "success": bool(info["success"]),
            "time_s": float(info["time_s"]),
            "persona": self.persona_name,
            "task": self.task_name,
            "assist_weight": float(info["assist_weight"]),
            "assist_task": self.assist.assist_task,
            "clutch_count": int(info["clutch_count"]),
            "operator_resting": self.operator.resting,
            # SB3's evaluation reads this as the success rate.
            "is_success": bool(info["success"]),
        }


def _cycle_entry(entry: Any, *, default_task: str) -> tuple[str, int, str]:
    """One ``episode_cycle`` entry as (persona, seed, task); a bad entry is named."""
    values = list(entry)
    if len(values) not in (2, 3):
        raise ConfigurationError(f"episode_cycle entries are [persona, seed] or [persona, seed, task], got {entry!r}")
    task = str(values[2]) if len(values) == 3 else default_task
    return str(values[0]), int(values[1]), task
